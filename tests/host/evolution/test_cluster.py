"""Bounded Dask connects: an address where no Dask scheduler answers (nothing listening,
nothing answering, an HTTP server, another protocol) is one line naming the address and
what answered, within the handshake timeout, with nothing created; a scheduler without
workers says so while it waits.  Only loopback addresses are used."""

import http.server
import socket
import sys
import threading
import time

import pytest
from importlib.util import find_spec

from host.commands.cli import main as cbm
from host.evolution import cluster
from host.evolution.cluster import DaskError, DaskEvaluator, parse_tcp_address, probe_scheduler

SMALL = ["--generations", "1", "--population", "4", "--max-samples", "30", "--no-progress"]


class _Server:
    """A loopback TCP server whose ``answer(conn)`` handles each connection."""

    def __init__(self, answer):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.answer = answer
        self.conns = []
        threading.Thread(target=self._loop, daemon=True).start()

    def _loop(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            try:
                self.answer(conn)
            except OSError:
                pass

    def close(self):
        self.sock.close()
        for c in self.conns:
            c.close()


class _Quiet(http.server.BaseHTTPRequestHandler):
    def do_GET(self):
        self.send_response(200)
        self.end_headers()
        self.wfile.write(b"a dashboard")

    def log_message(self, *args):
        pass


class _QuietServer(http.server.ThreadingHTTPServer):
    def handle_error(self, request, client_address):
        pass                                   # the probe hangs up once it has seen the answer


@pytest.fixture
def http_server():
    srv = _QuietServer(("127.0.0.1", 0), _Quiet)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield srv.server_address[1]
    srv.shutdown()
    srv.server_close()


def _evolve_error(tmp_path, capsys, address, *more):
    out = tmp_path / "run"
    t0 = time.monotonic()
    rc = cbm(["evolve", *SMALL, "--out", str(out), "--dask", address, "--dask-timeout", "1", *more])
    took = time.monotonic() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert address in err[0] and "Traceback" not in err[0]
    assert not out.exists()                    # nothing created before the connection works
    assert took < 8
    return err[0]


def test_an_http_server_is_named(tmp_path, capsys, http_server):
    msg = _evolve_error(tmp_path, capsys, f"tcp://127.0.0.1:{http_server}")
    assert "is not a Dask scheduler: an HTTP server answered" in msg


def test_an_http_responder_that_speaks_first_is_named(tmp_path, capsys):
    srv = _Server(lambda c: c.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n"))
    try:
        msg = _evolve_error(tmp_path, capsys, f"tcp://127.0.0.1:{srv.port}")
        assert "an HTTP server answered" in msg and "MemoryError" not in msg
    finally:
        srv.close()


def test_garbage_is_not_read_as_a_length(tmp_path, capsys):
    srv = _Server(lambda c: c.sendall(b"\xff\xfe\xfd\xfc garbage, not Dask \x00\x01" * 4))
    try:
        msg = _evolve_error(tmp_path, capsys, f"127.0.0.1:{srv.port}")
        assert "is not a Dask scheduler" in msg and "not the Dask protocol" in msg
    finally:
        srv.close()


def test_a_silent_server_times_out(tmp_path, capsys):
    srv = _Server(lambda c: None)              # accepts, never answers
    try:
        msg = _evolve_error(tmp_path, capsys, f"tcp://127.0.0.1:{srv.port}")
        assert "nothing answered within 1 s" in msg
    finally:
        srv.close()


def test_nothing_listening(tmp_path, capsys):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    msg = _evolve_error(tmp_path, capsys, f"tcp://127.0.0.1:{port}")
    assert "nothing is listening" in msg


def test_a_bad_timeout_or_address_is_refused_first(tmp_path, capsys):
    out = tmp_path / "run"
    assert cbm(["evolve", *SMALL, "--out", str(out), "--dask", "tcp://127.0.0.1:1",
                "--dask-timeout", "0"]) == 2
    assert "--dask-timeout must be a number" in capsys.readouterr().err
    with pytest.raises(DaskError, match="not an address"):
        parse_tcp_address("tcp://127.0.0.1:port")
    assert parse_tcp_address("127.0.0.1") == ("127.0.0.1", 8786)
    assert parse_tcp_address("tcp://[::1]:9000") == ("::1", 9000)
    assert parse_tcp_address("tls://127.0.0.1:9000") is None
    assert not out.exists()


def _double(x):
    return 2 * x


def test_a_scheduler_without_workers_says_so_while_waiting():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        probe_scheduler(cluster.scheduler_address, 5)          # a real scheduler passes the probe
        notes, box = [], {}

        def connect():
            box["ev"] = DaskEvaluator(cluster.scheduler_address, timeout=5, note_every=0.3,
                                      notify=notes.append)
        t = threading.Thread(target=connect, daemon=True)
        t.start()
        deadline = time.monotonic() + 20
        while not notes and time.monotonic() < deadline:
            time.sleep(0.05)
        assert notes and notes[0].startswith(f"no workers at the Dask scheduler "
                                             f"{cluster.scheduler_address} for 0.3 s")
        cluster.scale(1)
        t.join(30)
        ev = box["ev"]
        try:
            assert ev.n_workers >= 1
            assert dict(ev.map(_double, [(1,), (5,)])) == {0: 2, 1: 10}
        finally:
            ev.close()


def test_a_missing_distributed_is_named_before_anything_else(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cluster.importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else find_spec(name, *a))
    out = tmp_path / "run"
    rc = cbm(["evolve", *SMALL, "--out", str(out), "--dask", "tcp://127.0.0.1:1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == ["cbm evolve: error: --dask needs the 'distributed' package: "
                               "pip install distributed"]
    assert not out.exists()


def test_a_distributed_that_does_not_import_says_why(tmp_path, capsys, monkeypatch):
    """An installed package whose import fails (here a stand-in raising what a broken shared
    library raises) is one line with the reason, not 'not installed' and not a traceback."""
    fake = tmp_path / "site" / "distributed"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(
        'raise ImportError("libzz.so: cannot open shared object file: No such file")\n')
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.delitem(sys.modules, "distributed", raising=False)
    monkeypatch.setattr(cluster, "probe_scheduler", lambda address, timeout: None)
    out = tmp_path / "run"
    rc = cbm(["evolve", *SMALL, "--out", str(out), "--dask", "tcp://127.0.0.1:1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == ["cbm evolve: error: --dask: the installed 'distributed' package "
                               "does not import: libzz.so: cannot open shared object file: "
                               "No such file"], err
    assert not out.exists()
