"""``cbm verilog`` and ``cbm simulate`` (host/commands/verilog.py, simulate.py)."""

import pytest

from machine import Chromosome, MachineConfig, random_chromosomes
from host.commands.cli import main
from hdl.verilog import PORTS
from host.toolchain.yosys import summarize


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_cbm_verilog_writes_checked_verilog(tmp_path, capsys):
    f = tmp_path / "m.v"
    rc, out, err = run(capsys, "verilog", "--size", "4x2x3", "--lanes", "2", "--preset", "codi-1bit",
                       "-o", str(f))
    assert rc == 0, err
    assert out.startswith(f"wrote {f}: module cbm_machine, 4x2x3 codi-1bit, 2 lanes")
    s = summarize(f.read_text())
    assert s["ports"] == PORTS and s["undefined"] == []


def test_cbm_verilog_custom_io(tmp_path, capsys):
    f = tmp_path / "m.v"
    rc, out, err = run(capsys, "verilog", "--size", "3x3x3", "--input", "0,0,0", "--input", "1,1,1",
                       "--channel", "2,2,2;0,1,2", "-o", str(f), "--name", "top3")
    assert rc == 0, err
    assert "2 inputs, 1 channels" in out
    assert "module top3(" in f.read_text()


@pytest.mark.parametrize("argv,msg", [
    (["--size", "6x4x4", "--lanes", "4"], "lanes (4) must divide the box's X size (6)"),
    (["--size", "0x4x4"], "size must be positive in every dimension, not 0x4x4"),
    (["--size", "4x4x4", "--preset", "nope"], "unknown preset 'nope'"),
    (["--size", "4x4x4", "--input", "4,0,0"], "input_cells[0] (4, 0, 0) is outside the 4x4x4 box"),
    (["--size", "4x4x4", "--input", "1;2"], "--input must look like X,Y,Z, not '1;2'"),
    (["--size", "4x4x4", "--lanes", "two"], "lanes must be an integer, not 'two'"),
    (["--size", "4x4x4", "--lanes", "0"], "lanes must be a positive integer, not 0"),
])
def test_cbm_verilog_refuses_bad_configurations(tmp_path, capsys, argv, msg):
    f = tmp_path / "m.v"
    rc, out, err = run(capsys, "verilog", *argv, "-o", str(f))
    assert rc == 2
    assert err.strip().count("\n") == 0 and err.startswith("cbm verilog: error: ")
    assert msg in err
    assert not f.exists()


@pytest.fixture
def chromosome(tmp_path):
    cfg = MachineConfig("4x4x2", "cho-song")
    segs = random_chromosomes(cfg, 1, 12, seed_probability=0.3)[0]
    path = tmp_path / "c.json"
    Chromosome(segs, (4, 4, 2), "cho-song").save(path)
    return path


def test_cbm_simulate(chromosome, capsys):
    rc, out, err = run(capsys, "simulate", str(chromosome), "--lanes", "2", "--steps", "5",
                       "--bursts", "2", "--drives", "3,0,1,2")
    assert rc == 0, err
    lines = out.splitlines()
    assert lines[0].endswith("4x4x2 cho-song; machine with 2 lanes, 4 inputs, 2 channels")
    assert lines[1].startswith("growth: ") and " ticks, " in lines[1]
    assert lines[2].startswith("burst 0: 5 steps, drives [3, 0, 1, 2]: left=")
    assert lines[-1] == "golden model: match (ticks, outputs, phenotype)"


def test_cbm_simulate_writes_a_vcd(chromosome, tmp_path, capsys):
    vcd = tmp_path / "run.vcd"
    rc, out, err = run(capsys, "simulate", str(chromosome), "--steps", "2", "--vcd", str(vcd))
    assert rc == 0, err
    text = vcd.read_text()
    assert "$timescale" in text and "$enddefinitions" in text
    for name in ("cmd__valid", "rsp__payload", "done"):
        assert name in text
    assert f"waveform: {vcd}" in out


@pytest.mark.parametrize("argv,msg", [
    (["--size", "4x4x4"], "chromosome is for a 4x4x2 box but the configuration size is 4x4x4"),
    (["--preset", "codi-1bit"], "chromosome is for preset 'cho-song' but the configuration preset is 'codi-1bit'"),
    (["--lanes", "3"], "lanes (3) must divide the box's X size (4)"),
    (["--drives", "1,2"], "drives must have shape (modules, inputs) = (1, 4), not (1, 2)"),
    (["--drives", "99"], "drives must lie in 0..drive_max (15); got 99"),
])
def test_cbm_simulate_refuses_bad_input(chromosome, capsys, argv, msg):
    rc, out, err = run(capsys, "simulate", str(chromosome), *argv)
    assert rc == 2
    assert err.startswith("cbm simulate: error: ") and err.strip().count("\n") == 0
    assert msg in err


def test_cbm_simulate_missing_file(tmp_path, capsys):
    rc, out, err = run(capsys, "simulate", str(tmp_path / "none.json"))
    assert rc == 2 and "does not exist" in err
