"""host.toolchain.board and ``cbm build``: PLL settings, bad input, and a real bitstream
build of a small machine for the iCEBreaker (about 20 s)."""

import json

import pytest

from hdl.board_top import Ecp5Pll, Ice40Pll
from host.commands.cli import main
from host.toolchain.board import BOARDS, find_board
from machine.errors import ConfigError


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("fin,fout", [(25e6, 100e6), (25e6, 50e6), (25e6, 75e6), (25e6, 120e6)])
def test_ecp5_pll_settings(fin, fout):
    p = Ecp5Pll.for_freq(fin, fout)
    assert p.out_hz == pytest.approx(fout, rel=0.01)
    assert 400e6 <= p.out_hz * p.op_div <= 800e6 and fin / p.in_div >= 3.125e6


@pytest.mark.parametrize("fin,fout", [(12e6, 24e6), (12e6, 48e6), (12e6, 30e6)])
def test_ice40_pll_settings(fin, fout):
    p = Ice40Pll.for_freq(fin, fout)
    assert p.out_hz == pytest.approx(fout, rel=0.02)
    pfd = fin / (p.divr + 1)
    assert 10e6 <= pfd <= 133e6 and 533e6 <= pfd * (p.divf + 1) <= 1066e6


def test_icepll_agrees_for_the_icebreaker():
    # icepll -i 12 -o 24: DIVR 0, DIVF 63, DIVQ 5, FILTER_RANGE 1
    p = Ice40Pll.for_freq(12e6, 24e6)
    assert (p.divr, p.divf, p.divq, p.filter_range) == (0, 63, 5, 1)


def test_boards_and_refusals(capsys, tmp_path):
    assert {"ulx3s-85f", "icebreaker"} <= set(BOARDS)
    with pytest.raises(ConfigError, match="unknown board 'de10'; boards: ulx3s-85f"):
        find_board("de10")
    rc, out, err = run(capsys, "build", "--board", "de10", "--out", str(tmp_path / "b"))
    assert rc == 2 and err.startswith("cbm build: error: unknown board 'de10'") and err.count("\n") == 1
    rc, out, err = run(capsys, "build", "--board", "icebreaker", "--size", "4x2x2",
                       "--baud", "9000000", "--out", str(tmp_path / "b"))
    assert rc == 2 and "baud 9000000 is too fast for a 24 MHz clock" in err
    rc, out, err = run(capsys, "build", "--board", "icebreaker", "--size", "6x2x2", "--lanes", "4",
                       "--out", str(tmp_path / "b"))
    assert rc == 2 and "lanes (4) must divide the box's X size (6)" in err
    for modules, words in (("0", "--modules must be an integer in 1..256, not 0"),
                           ("x", "--modules must be an integer, not 'x'")):
        rc, out, err = run(capsys, "build", "--board", "icebreaker", "--size", "4x2x2", "--modules",
                           modules, "--out", str(tmp_path / "b"))
        assert rc == 2 and err == f"cbm build: error: {words}\n"
    assert not (tmp_path / "b").exists()


def test_a_board_top_holds_the_array_asked_for():
    """``--modules`` / ``--resident`` reach the serial top: a machine, an array, a resident one."""
    from hdl.board_top import BoardTop
    from hdl.machine import Machine
    from hdl.modules import ModuleArray
    from machine import Design, MachineConfig
    design = Design(MachineConfig("2x2x1"), 1)
    plain = BoardTop(design, 24e6, 115200).serial
    assert isinstance(plain.machine, Machine) and (plain.modules, plain.resident) == (1, False)
    for K, res in ((3, False), (2, True), (1, True)):
        top = BoardTop(design, 24e6, 115200, None, K, res).serial
        assert isinstance(top.machine, ModuleArray)
        assert (top.modules, top.resident, top.machine.resident) == (K, res, res)


def build(capsys, out_dir, board, size, image_bytes):
    """``cbm build`` of a small machine: checks the bitstream's size; the build report and
    what was printed."""
    rc, out, err = run(capsys, "build", "--board", board, "--size", size, "--out", str(out_dir))
    assert rc == 0, err
    bit = out_dir / "cbm_board.bin"
    assert bit.is_file() and bit.stat().st_size > image_bytes
    return json.loads((out_dir / "build.json").read_text()), out


@pytest.mark.slow          # the slowest default test (minutes on a loaded 2-core machine): the
def test_cbm_build_icebreaker_bitstream(capsys, tmp_path):   # HX8K build below is the default run's
    doc, out = build(capsys, tmp_path / "ib", "icebreaker", "4x4x2", 100_000)   # UP5K: ~104 kB
    assert doc["board"] == "icebreaker" and doc["freq_mhz"] == 24.0 and doc["timing_met"]
    assert doc["utilisation"]["ICESTORM_PLL"][0] == 1
    assert doc["divisor"] == round(24e6 / 115200)
    assert "load it with: openFPGALoader" in out and "not tried on hardware" in out


def test_cbm_build_ice40_hx8k_bitstream_with_a_pll_fed_from_a_plain_pin(capsys, tmp_path):
    # the HX8K Breakout's 12 MHz pin is no PLL pad: SB_PLL40_PAD fails to pack there
    assert not find_board("ice40-hx8k-b-evn").pll_pad and find_board("icebreaker").pll_pad
    out_dir = tmp_path / "hx"
    doc, _ = build(capsys, out_dir, "ice40-hx8k-b-evn", "4x4x2", 130_000)      # HX8K: ~135 kB
    assert doc["board"] == "ice40-hx8k-b-evn" and doc["freq_mhz"] == 48.0 and doc["timing_met"]
    assert doc["utilisation"]["ICESTORM_PLL"][0] == 1
    assert "SB_PLL40_CORE" in (out_dir / "cbm_board.il").read_text()


@pytest.mark.slow          # about 80 s: the abc9 attempt, then the classic mapping
def test_cbm_build_ulx3s_resident_array_falls_back_from_abc9(capsys, tmp_path):
    """An ECP5 module array's default flow fails inside Yosys's abc9 mapping
    (docs/hardware.md); the build runs again with the classic ABC mapping, keeps the failed
    run's log and says so in build.json."""
    out_dir = tmp_path / "res"
    rc, out, err = run(capsys, "build", "--board", "ulx3s-85f", "--size", "4x4x2", "--modules", "2",
                       "--resident", "--out", str(out_dir))
    assert rc == 0, err
    doc = json.loads((out_dir / "build.json").read_text())
    assert (doc["modules"], doc["resident"], doc["timing_met"]) == (2, True, True)
    assert doc["flow"].endswith("(Yosys abc9 bug)") and (out_dir / "cbm_board-abc9-failed.rpt").is_file()
    assert (out_dir / "cbm_board.bit").stat().st_size > 100_000
    assert "a resident array of 2 machines, 4x4x2 cho-song" in out


# ---------------------------------------------------------------------------- atomic results
#
# With a stand-in platform (fake_board) whose build writes known files: every file reaches
# --out through machine.files' atomic writer, and build.json comes last, so a build killed
# at any moment leaves each file whole or absent and build.json only beside its bitstream.

import os                                                   # noqa: E402
import signal                                               # noqa: E402
import subprocess                                           # noqa: E402
import sys                                                  # noqa: E402

import fake_board                                           # noqa: E402
from machine.files import KILL_ENV, write_points            # noqa: E402
from repo_paths import REPO                                 # noqa: E402


def _files(folder):
    out = {}
    for base, _, names in os.walk(folder):
        for n in names:
            with open(os.path.join(base, n), "rb") as f:
                out[os.path.relpath(os.path.join(base, n), folder)] = f.read()
    return out


@pytest.fixture
def stand_in(monkeypatch):
    """Build with fake_board's platform in this process (undone after the test)."""
    from host.toolchain import board
    monkeypatch.setattr(fake_board, "install", lambda fail=False: (
        monkeypatch.setattr(board, "_platform", lambda b: fake_board.FakePlatform(fail)),
        monkeypatch.setattr(board, "find_tool", lambda name: name)))
    return fake_board.build


def test_a_board_build_writes_every_file_atomically_and_build_json_last(tmp_path, stand_in):
    out = tmp_path / "b"
    out.mkdir()
    (out / "build.json").write_text('{"an": "earlier build"}\n')
    write_points(reset=True)
    report = stand_in(out)
    files = _files(out)
    assert {k: v for k, v in files.items() if k != "build.json"} == fake_board.PRODUCTS
    # two write points for each file (machine.files.atomic_output), build.json's included
    assert write_points() == 2 * (len(fake_board.PRODUCTS) + 1)
    doc = json.loads(files["build.json"])
    assert doc == report.as_dict() and doc["bitstream"] == str(out / "cbm_board.bin")
    assert doc["board"] == "icebreaker" and doc["fmax_mhz"] == 31.5 and doc["timing_met"]


def test_a_failed_board_build_keeps_its_logs_whole_and_writes_no_build_json(tmp_path, stand_in):
    from host.toolchain.tools import SynthError
    out = tmp_path / "b"
    with pytest.raises(SynthError, match="the iCEBreaker \\(iCE40UP5K\\) build failed"):
        stand_in(out, fail=True)
    assert _files(out) == fake_board.FAILED


def test_a_board_build_killed_at_any_write_point_leaves_no_torn_file(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(REPO / "tests" / "support")]))
    total = 2 * (len(fake_board.PRODUCTS) + 1)
    for n in range(1, total + 1):
        out = tmp_path / f"k{n}"
        out.mkdir()
        (out / "build.json").write_text('{"an": "earlier build"}\n')
        r = subprocess.run([sys.executable, str(REPO / "tests" / "support" / "fake_board.py"), str(out)],
                           capture_output=True, text=True, timeout=120, cwd=REPO,
                           env=dict(env, **{KILL_ENV: str(n)}))
        assert r.returncode == -signal.SIGKILL and "built" not in r.stdout, (n, r.stderr[-500:])
        files = _files(out)
        # every file is one of the build's, whole (the temporaries are hidden dot-files and
        # the tools' private folder, which a later build in the folder does not read)
        kept = {k: v for k, v in files.items() if not os.path.basename(k).startswith(".")
                and not k.startswith(".cbm-build-")}
        assert "build.json" not in kept or kept.keys() == fake_board.PRODUCTS.keys() | {"build.json"}, n
        for k, v in kept.items():
            assert k == "build.json" or v == fake_board.PRODUCTS[k], (n, k)
        if "build.json" in kept:
            assert json.loads(kept["build.json"])["board"] == "icebreaker"
    r = subprocess.run([sys.executable, str(REPO / "tests" / "support" / "fake_board.py"), str(tmp_path / "whole")],
                       capture_output=True, text=True, timeout=120, cwd=REPO, env=env)
    assert r.returncode == 0 and "built" in r.stdout, r.stderr[-500:]
