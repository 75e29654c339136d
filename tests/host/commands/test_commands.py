"""The ``cbm`` command line: one-line errors (argparse's included), validation before any side
effect, every written file through ``machine.files``' atomic writer, and the small things
(``--version``, the packaged worlds in ``--help``, the packaged vectors from anywhere, the
files ``cbm evolve`` names)."""

import json
import os
import re

import numpy as np
import pytest

from machine import Chromosome, random_chromosomes
from machine.files import write_points
from host.commands.cli import main as cbm
from host.robot.interface import BrainInterface
from host.robot.world import world_names

SMALL = ["--generations", "2", "--population", "4", "--max-samples", "40", "--seed", "2",
         "--workers", "1", "--no-progress"]


def run(capsys, *argv):
    rc = cbm(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(rc, err, *words):
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, lines
    for w in words:
        assert w in lines[0]
    return lines[0]


def snapshot(folder):
    out = {}
    for root, dirs, names in os.walk(folder):
        for d in dirs:
            out[os.path.relpath(os.path.join(root, d), folder) + "/"] = None
        for n in names:
            p = os.path.join(root, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, folder)] = f.read()
    return out


@pytest.fixture(scope="module")
def chromosome(tmp_path_factory):
    cfg = BrainInterface().config
    path = tmp_path_factory.mktemp("chrom") / "c.json"
    Chromosome(random_chromosomes(cfg, 1, 3)[0], cfg.size, "cho-song").save(path)
    return str(path)


# --- the small things -----------------------------------------------------------------------

def test_version(capsys):
    assert cbm(["--version"]) == 0
    assert re.fullmatch(r"cbm \(cam-brain-toolkit\) \S+\n", capsys.readouterr().out)


@pytest.mark.parametrize("command", ["evolve", "replay"])
def test_world_help_lists_the_packaged_worlds(capsys, command):
    assert cbm([command, "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert f"packaged world ({', '.join(world_names())})" in text
    assert len(world_names()) >= 2


def test_vectors_replay_finds_the_packaged_vectors_from_anywhere(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)                # no vectors here
    rc, out, err = run(capsys, "vectors", "--replay", "emulator")
    assert rc == 0, err
    lines = out.splitlines()
    assert len(lines) >= 8 and all(ln.endswith(": ok") for ln in lines)


def test_evolve_names_every_file_it_wrote(tmp_path, capsys):
    out = tmp_path / "run"
    rc, text, err = run(capsys, "evolve", *SMALL, "--out", str(out))
    assert rc == 0, err
    line = text.strip().splitlines()[-1]
    assert line.startswith(f"wrote in {out}: ")
    files = {os.path.relpath(os.path.join(r, n), out) for r, _, ns in os.walk(out) for n in ns}
    named = set(line.split(": ", 1)[1].replace(" (2 files)", "").split(", "))
    for sub in ("best", "champions"):            # two generations: both are check generations
        assert f"{sub}/gen_0000.json .. gen_0001.json" in named
        named.discard(f"{sub}/gen_0000.json .. gen_0001.json")
        named |= {f"{sub}/gen_0000.json", f"{sub}/gen_0001.json"}
    assert named == files


# --- one-line errors, before any side effect ---------------------------------------------------

def test_argparse_errors_are_one_line(tmp_path, capsys):
    one_line(*run(capsys, "evolve", "--seed", "x")[::2], "--seed", "invalid int value")
    one_line(*run(capsys, "demo", "--frobnicate")[::2], "--frobnicate")
    one_line(*run(capsys, "replay")[::2], "chromosome")


@pytest.mark.parametrize("command", [["evolve", *SMALL], ["demo"], ["verilog", "-o", "m.v"]])
def test_a_size_with_a_leading_minus_is_the_size_check_not_a_usage_block(tmp_path, capsys, command,
                                                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    rc, out, err = run(capsys, *command, "--size", "-8x8x8")
    one_line(rc, err, "size", "-8x8x8", "positive")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("size, why", [("1x1x1", "west face is 1x1 cells"),
                                       ("100000x1x1", "west face is 1x1 cells"),
                                       ("8x8x4", "8x4 cells")])
def test_sizes_the_interface_cannot_lay_out_are_named(tmp_path, capsys, size, why):
    out = tmp_path / "run"
    msg = one_line(*run(capsys, "evolve", *SMALL, "--size", size, "--out", str(out))[::2])
    assert f"size {size} is too small for the controller interface" in msg and why in msg
    assert "needs 6x6" in msg
    assert not out.exists()


@pytest.mark.parametrize("argv, words", [
    (["--seed", "-1"], ["--seed", "non-negative"]),
    (["--device", "fpga9000"], ["unknown device 'fpga9000'"]),
    (["--lanes", "3"], ["lanes (3) must divide"]),
    (["--lanes", "0"], ["lanes must be a positive integer"]),
    (["--samples", "0"], ["--samples"]),
])
def test_replay_checks_everything_before_creating_out(chromosome, tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    one_line(*run(capsys, "replay", chromosome, "--out", str(out), *argv)[::2], *words)
    assert not out.exists()


@pytest.mark.parametrize("argv, words", [
    (["--seed", "-1"], ["--seed", "non-negative"]),
    (["--png", "x.json"], ["--png x.json", "not an image file name"]),
    (["--png", "no/such/folder/m.png"], ["--png", "does not exist"]),
    (["--steps", "-2"], ["--steps"]),
])
def test_demo_refuses_cleanly(tmp_path, capsys, argv, words, monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line(*run(capsys, "demo", "--size", "4x4x4", *argv)[::2], *words)
    assert os.listdir(tmp_path) == []


def test_synth_refuses_an_empty_lane_before_any_synthesis(monkeypatch, capsys):
    from host.toolchain import synth, tools

    def boom(*a, **k):
        raise AssertionError("synthesis started")
    monkeypatch.setattr(synth, "synthesize", boom)
    monkeypatch.setattr(tools, "find_tool", boom)
    for lanes in ("1,,2", ",", "2,"):
        one_line(*run(capsys, "synth", "--size", "4x4x4", "--lanes", lanes)[::2], "--lanes", repr(lanes))


def test_synth_refuses_an_unwritable_json_before_any_synthesis(monkeypatch, tmp_path, capsys):
    from host.toolchain import synth, tools
    monkeypatch.setattr(synth, "synthesize", lambda *a, **k: pytest.fail("synthesis started"))
    monkeypatch.setattr(tools, "find_tool", lambda name: name)
    monkeypatch.setattr(tools, "tool_versions", lambda target: {"yosys": "Y", "nextpnr": "N"})
    one_line(*run(capsys, "synth", "--size", "4x4x4", "--json", str(tmp_path / "no" / "s.json"))[::2],
             "--json", "does not exist")


def test_verilog_refuses_a_missing_folder_before_converting(tmp_path, capsys, monkeypatch):
    import hdl.verilog
    monkeypatch.setattr(hdl.verilog, "convert", lambda *a, **k: pytest.fail("converted"))
    one_line(*run(capsys, "verilog", "--size", "4x4x4", "-o", str(tmp_path / "no" / "m.v"))[::2],
             "does not exist")
    one_line(*run(capsys, "verilog", "--size", "4x4x4", "-o", str(tmp_path))[::2], "is a folder")


def test_vectors_checks_lanes_and_folders_first(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    one_line(*run(capsys, "vectors", "--export", str(tmp_path / "e"), "--lanes", "0")[::2], "--lanes")
    one_line(*run(capsys, "vectors", "--export", str(f))[::2], "--export", "not a folder")
    one_line(*run(capsys, "vectors", "--out", str(f))[::2], "--out", "not a folder")
    one_line(*run(capsys, "vectors", "--replay", "emulator", "--out", str(tmp_path / "none"))[::2],
             "does not exist")
    assert sorted(os.listdir(tmp_path)) == ["file"]


# --- every file through the atomic writer ---------------------------------------------------

def _points_per_file(tmp_path, action):
    """Run ``action``; the files it created in ``tmp_path`` and the write points it passed."""
    before = set(snapshot(tmp_path))
    write_points(reset=True)
    action()
    n = write_points()
    made = [k for k in snapshot(tmp_path) if k not in before and not k.endswith("/")]
    assert not any(".tmp" in os.path.basename(k) for k in made), made
    return made, n


def test_figures_and_chromosomes_are_written_atomically(tmp_path):
    from host.plots.figures import plot_fitness
    rows = [{"generation": 0, "best": 0.5, "mean": 0.2}, {"generation": 1, "best": 0.7, "mean": 0.3}]
    made, n = _points_per_file(tmp_path, lambda: plot_fitness(rows, tmp_path / "f.png"))
    assert made == ["f.png"] and n == 2
    assert (tmp_path / "f.png").read_bytes().startswith(b"\x89PNG")
    made, n = _points_per_file(tmp_path, lambda: plot_fitness(rows, tmp_path / "f.svg"))
    assert made == ["f.svg"] and n == 2 and b"<svg" in (tmp_path / "f.svg").read_bytes()[:400]
    c = Chromosome(np.zeros(8, np.uint16), (2, 2, 2))
    made, n = _points_per_file(tmp_path, lambda: (c.save(tmp_path / "c.json"), c.save(tmp_path / "c.npz")))
    assert sorted(made) == ["c.json", "c.npz"] and n == 4


def test_replay_files_are_written_atomically(chromosome, tmp_path, capsys):
    made, n = _points_per_file(tmp_path, lambda: cbm(["replay", chromosome, "--samples", "20",
                                                      "--out", str(tmp_path / "o")]))
    from host.plots.record import FILES
    assert sorted(made) == sorted(f"o/{f}" for f in FILES) and "o/trace.json" in made
    assert n == 2 * len(made)


def test_verilog_is_written_atomically(tmp_path, capsys):
    made, n = _points_per_file(tmp_path, lambda: cbm(["verilog", "--size", "2x2x2", "-o",
                                                      str(tmp_path / "m.v")]))
    assert made == ["m.v"] and n == 2 and "module cbm_machine" in (tmp_path / "m.v").read_text()


def test_vectors_are_written_atomically(tmp_path, capsys):
    made, n = _points_per_file(tmp_path, lambda: cbm(["vectors", "--out", str(tmp_path / "v")]))
    assert len(made) == 33 and n == 2 * len(made)


def test_exports_are_written_atomically(tmp_path, capsys):
    from repo_paths import VECTORS
    import shutil
    vec = tmp_path / "vec"
    shutil.copytree(os.path.join(VECTORS, "cho-song-4x4x4"), vec / "cho-song-4x4x4")
    (vec / "index.json").write_text(json.dumps({"format": "cbm-vectors", "version": 1,
                                                "cases": ["cho-song-4x4x4"]}))
    made, n = _points_per_file(tmp_path, lambda: cbm(["vectors", "--out", str(vec), "--export",
                                                      str(tmp_path / "e")]))
    assert sorted(made) == [f"e/cho-song-4x4x4/{f}" for f in
                            ("cbm_machine.v", "cmd.hex", "expect.hex", "replay_tb.v")]
    assert n == 8


def test_synth_json_is_written_atomically(tmp_path, monkeypatch, capsys):
    from host.toolchain import reports, synth, tools

    def fake(design, *a, **k):
        cfg, lanes = design.config, design.lanes
        return reports.SynthReport(
            target="ice40", part="iCE40 HX8K", package="ct256", size="4x4x4", preset="cho-song",
            lanes=lanes, cells=cfg.n_cells, luts=100, ffs=100, brams=1, carries=1, lutram=0,
            logic_used=200, logic_available=7680, bram_available=32, utilisation={},
            fmax_mhz=50.0, freq_mhz=100.0, seed=1, clock="clk", critical_path=None,
            pass_period=design.timing.pass_period,
            yosys_flow="synth_ice40 -top cbm_machine", yosys_s=1.0, nextpnr_s=2.0)
    monkeypatch.setattr(synth, "synthesize", fake)
    monkeypatch.setattr(tools, "find_tool", lambda name: name)
    monkeypatch.setattr(tools, "tool_versions", lambda target: {"yosys": "Y", "nextpnr": "N"})
    made, n = _points_per_file(tmp_path, lambda: cbm(["synth", "--size", "4x4x4", "--json",
                                                      str(tmp_path / "s.json")]))
    assert made == ["s.json"] and n >= 2 and n % 2 == 0
    assert json.loads((tmp_path / "s.json").read_text())["runs"][0]["lanes"] == 1


def test_a_failed_figure_leaves_the_old_file(tmp_path, monkeypatch):
    from host.plots import figures
    p = tmp_path / "f.png"
    p.write_bytes(b"old")

    def broken(self, *a, **k):
        raise RuntimeError("drawing failed")
    monkeypatch.setattr(figures.plt.Figure, "savefig", broken)
    with pytest.raises(RuntimeError):
        figures.plot_fitness([{"generation": 0, "best": 0.1, "mean": 0.1}], p)
    assert p.read_bytes() == b"old" and os.listdir(tmp_path) == ["f.png"]
