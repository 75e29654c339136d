"""``--device serial:PORT`` with a port that holds no machine of the run's configuration:
``cbm evolve`` and ``cbm replay`` (the commands with ``--device`` and ``--out``) open the
port and check its machine before they create anything, so each bad port is exit status
2, one stderr line naming the port, and no ``--out`` folder (an existing one untouched).

The ports: a missing tty, a regular file, ``/dev/null``, a FIFO, a TCP port nobody listens
on, and ``socket://`` ports (``fake_serial.FakePort``) that say nothing, answer garbage,
hang up, or answer as a machine of another configuration or as no CBM machine.  Each
command runs in a thread with a time limit, so a command that waited for ever fails here
instead of hanging the test run."""

import contextlib
import io
import os
import socket
import threading

import numpy as np
import pytest

from fake_serial import FakePort
from snapshots import snapshot
from machine.protocol import info_words
from host.commands.cli import main as cbm
from host.device import serial as serial_dev
from host.robot.interface import BrainInterface
from machine import Chromosome, Design, MachineConfig

#: the kinds of bad port (``_port`` sets each up)
PORT_KINDS = ("missing tty", "regular file", "/dev/null", "fifo", "refused", "silent", "garbage",
              "hang-up", "another configuration", "no CBM machine")


def _closed_tcp_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return f"socket://127.0.0.1:{port}"


@contextlib.contextmanager
def _port(kind, tmp_path):
    """The port to give ``--device serial:`` for ``kind``."""
    if kind == "missing tty":
        yield str(tmp_path / "ttyCBM0")
    elif kind == "regular file":
        (tmp_path / "ttyfile").write_text("not a tty\n")
        yield str(tmp_path / "ttyfile")
    elif kind == "/dev/null":
        yield "/dev/null"
    elif kind == "fifo":
        os.mkfifo(tmp_path / "ttyfifo")
        yield str(tmp_path / "ttyfifo")
    elif kind == "refused":
        yield _closed_tcp_port()
    elif kind in ("silent", "garbage", "hang-up"):
        with FakePort({"hang-up": "close"}.get(kind, kind)) as p:
            yield p.url
    else:
        robot = BrainInterface().config                           # what the commands run
        other = Design.of(MachineConfig("4x4x4", "cho-song"))
        words = info_words(other) if kind == "another configuration" else \
            [0x12345678] + info_words(Design.of(robot))[1:]
        with FakePort("machine", words) as p:
            yield p.url


def _call(argv, cwd, seconds=60):
    """``(status, stderr)`` of ``cbm ARGV`` in ``cwd``, run in a thread that must end in time."""
    box = {}

    def run():
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            box["rc"] = cbm(argv)
        box["err"] = err.getvalue()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        t = threading.Thread(target=run, daemon=True)
        t.start()
        t.join(seconds)
    finally:
        os.chdir(old)
    assert not t.is_alive(), f"cbm {' '.join(argv)} did not end within {seconds} s"
    return box["rc"], box["err"]


@pytest.fixture(scope="module")
def chromosome(tmp_path_factory):
    cfg = BrainInterface().config
    path = tmp_path_factory.mktemp("chrom") / "best.json"
    segs = np.random.default_rng(3).integers(0, 128, cfg.n_cells).astype(np.uint16)
    Chromosome(segs, cfg.size, "cho-song").save(path)
    return path


COMMANDS = {
    "evolve": lambda port, out, chrom: ["evolve", "--device", f"serial:{port}", "--out", out,
                                        "--generations", "1", "--population", "4",
                                        "--max-samples", "5", "--workers", "1", "--no-progress"],
    "replay": lambda port, out, chrom: ["replay", str(chrom), "--device", f"serial:{port}@9600",
                                        "--out", out, "--samples", "5"],
}


@pytest.mark.parametrize("kind", PORT_KINDS)
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_bad_serial_port_creates_no_output(tmp_path, monkeypatch, chromosome, command, kind):
    monkeypatch.setattr(serial_dev, "RESET_WAIT_S", 1.0)     # (the default waits 5 s)
    work = tmp_path / "work"
    work.mkdir()
    existing = work / "existing"
    existing.mkdir()
    (existing / "keep.txt").write_text("an earlier result\n")
    with _port(kind, tmp_path) as port:
        for out in ("new-out", "existing"):
            before = snapshot(work)
            rc, err = _call(COMMANDS[command](port, out, chromosome), work)
            lines = err.strip().splitlines()
            assert rc == 2, (kind, err)
            assert len(lines) == 1 and "Traceback" not in err, lines
            assert lines[0].startswith(f"cbm {command}: error: ")
            assert port in lines[0], lines[0]
            assert not (work / "new-out").exists()
            assert snapshot(work) == before, "a file was created or changed"
