"""``cbm brain check`` and ``cbm brain run`` on the example brain: the summary, the trains
file (identical bytes from the engine, the golden model and the paged gateware, and equal
to the run mode's values), the figure, and bad input (one stderr line, status 2, nothing written)."""

import contextlib
import io
import json
import os
import shutil

import numpy as np
import pytest

import emulator.brain
from host.commands.cli import main as cbm
from machine.brain import Brain
from repo_paths import BRAINS
from snapshots import snapshot


@pytest.fixture()
def work(tmp_path):
    """A folder holding a copy of the example brain (loop3.json, its hub, its inputs)."""
    shutil.copytree(BRAINS, tmp_path / "brains")
    return tmp_path


def _call(folder, argv):
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = cbm(argv)
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


def test_check_prints_the_summary(work):
    rc, out, err = _call(work, ["brain", "check", "brains/loop3.json", "--grow"])
    assert rc == 0 and err == "", err
    lines = out.splitlines()
    assert lines[0].startswith("brain brains/loop3.json: 3 modules (2 configurations, 344 cells), "
                               "4 connections, 1 external input, 2 external outputs, 8 signaling steps")
    assert any(ln.startswith("module hub: 6x6x6 codi-1bit, 216 cells, 2 input cells") and
               "chromosome loop3-hub.json; grown in" in ln and "neurons" in ln for ln in lines)
    assert "connection hub.out -> right input 0 (0, 1, 2) (clamp)" in lines
    assert "external input light -> left input 0 (0, 1, 2) (drives 0..15)" in lines
    assert "external output motor <- right.out" in lines


def test_run_writes_the_same_trains_on_both_devices(work):
    runs = {}
    for device in ("engine", "emulator"):
        rc, out, err = _call(work, ["brain", "run", "brains/loop3.json", "--steps", "48", "--device",
                                    device, "--inputs", "brains/loop3.inputs.json", "--channels",
                                    "--out", f"out-{device}"])
        assert rc == 0 and err == "", err
        assert f"wrote out-{device}/trains.json, out-{device}/trains.png" in out
        assert (work / f"out-{device}" / "trains.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        runs[device] = (work / f"out-{device}" / "trains.json").read_bytes()
    assert runs["engine"] == runs["emulator"]
    doc = json.loads(runs["engine"])
    assert doc["format"] == "cbm-brain-trains" and doc["version"] == 1
    assert (doc["brain_steps"], doc["signal_steps"]) == (48, 8)
    assert sorted(doc["outputs"]) == ["motor", "probe"]
    assert sorted(doc["channels"]) == ["hub.out", "left.out", "right.out"]
    brain = Brain.load(BRAINS / "loop3.json")
    t = emulator.brain.run_brain(brain, brain.load_inputs(BRAINS / "loop3.inputs.json", 48), 48)
    assert np.array([doc["outputs"]["motor"], doc["outputs"]["probe"]]).T.tolist() == t.outputs.tolist()
    assert doc["outputs"]["motor"] == doc["channels"]["right.out"]
    # without --inputs every external input is 0; without --channels only the outputs
    rc, out, err = _call(work, ["brain", "run", "brains/loop3.json", "--steps", "5", "--out", "quiet"])
    assert rc == 0, err
    doc = json.loads((work / "quiet" / "trains.json").read_text())
    assert "channels" not in doc and len(doc["outputs"]["motor"]) == 5


def test_run_on_verilator_pages_the_brain_and_writes_the_same_bytes(work):
    """The paged run mode (``host.device.brain``) behind ``--device verilator``: the same
    trains file as the engine's, and the machine cycles per brain step printed, as the
    machines' STATUS counters counted them."""
    runs = {}
    for device in ("engine", "verilator"):
        rc, out, err = _call(work, ["brain", "run", "brains/loop3.json", "--steps", "6", "--device",
                                    device, "--inputs", "brains/loop3.inputs.json", "--channels",
                                    "--out", f"out-{device}"])
        assert rc == 0, err
        runs[device] = (work / f"out-{device}" / "trains.json").read_bytes()
    assert runs["verilator"] == runs["engine"]
    assert ("gateware (paged, 2 machines): 2229 machine cycles per brain step by the timing model "
            "(4x4x4 cho-song 2 modules 718, 6x6x6 codi-1bit 1 module 1511)") in out
    assert "gateware counted 13374 cycles in 6 brain steps (6 x 2229: as predicted)" in out


def test_run_resident_on_verilator_writes_the_same_bytes(work):
    """``--resident`` (``host.device.resident``): the example of one configuration resident on
    one Verilated chip, the same trains file as the engine's; the cycles per brain step
    printed, as module 0's STATUS counter counted them."""
    runs = {}
    for device, extra in (("engine", []), ("verilator", ["--resident"])):
        rc, out, err = _call(work, ["brain", "run", "brains/trio.json", "--steps", "6", "--device",
                                    device, "--inputs", "brains/trio.inputs.json", "--channels",
                                    "--out", f"out-{device}", *extra])
        assert rc == 0, err
        runs[device] = (work / f"out-{device}" / "trains.json").read_bytes()
    assert runs["verilator"] == runs["engine"]
    assert ("gateware (resident, one array of 3 2x2x2 cho-song modules): 103 machine cycles per "
            "brain step by the timing model; table 14 cycles, growth ") in out
    assert "gateware counted 620 cycles in 6 brain steps (6 x 103 + 2 x 1 BRAIN_RUN: as predicted)" in out


def test_run_resident_on_a_board_over_the_serial_line_writes_the_same_bytes(work):
    """``--resident --device serial:URL`` on the Verilated serial top of a resident array of
    4 (what ``cbm build --modules 4 --resident`` puts on a board; the library the device
    tests build too): the engine's bytes, and the line that says every BRAIN_RUN was timed
    through BRAIN_STATUS."""
    from host.device.spec import DeviceSpec
    from host.device.verilator_serial import VerilatedSerial
    brain = Brain.load(work / "brains" / "trio.json")
    design = DeviceSpec.parse("verilator").design(brain.modules[0].config)
    argv = ["brain", "run", "brains/trio.json", "--steps", "7", "--inputs",
            "brains/trio.inputs.json", "--channels"]
    assert _call(work, argv + ["--device", "engine", "--out", "out-engine"])[0] == 0
    with VerilatedSerial(design, divisor=8, modules=4, resident=True) as board:
        rc, out, err = _call(work, argv + ["--resident", "--device", f"serial:{board.url}",
                                           "--out", "out-serial"])
    assert rc == 0, err
    assert ((work / "out-serial" / "trains.json").read_bytes()
            == (work / "out-engine" / "trains.json").read_bytes())
    # 3 + 4 + max(4 * 5 + 3 * 4, 5 + 78 + 3 * 4, 4 * 5 + 78) + 4 * 1: a step of four modules
    assert ("gateware (resident, one array of 4 2x2x2 cho-song modules): 109 machine cycles per "
            "brain step by the timing model; table 18 cycles, growth ") in out
    assert ("every BRAIN_RUN's cycles checked against the timing model by BRAIN_STATUS (done - "
            "accepted - the cycles it waited on the line)") in out


@pytest.mark.parametrize("argv, words", [
    (["--steps", "4", "--device", "sim", "--resident"],
     "resident mode needs every module of one configuration; this brain has 2 (the paged mode runs it)"),
    (["--steps", "4", "--resident"], "--resident: a resident brain runs on --device sim, verilator or serial:PORT, not engine"),
    (["--steps", "0"], "--steps must be an integer in 1..10000000"),
    (["--steps", "-3"], "--steps must be an integer"),
    (["--steps", "x"], "--steps"),
    (["--steps", "4", "--device", "serial:/dev/nowhere"],
     "--device serial:/dev/nowhere: the brain pages through one board per configuration, 2 here, "
     "so name 2 ports, not 1"),
    (["--steps", "4", "--device", "gpu"], "unknown device 'gpu'; devices: engine, emulator, sim, verilator"),
    (["--steps", "4", "--device", "verilator", "--state", "grown.npz"],
     "--state: a paged gateware run grows its modules on the device"),
    (["--steps", "4", "--device", "sim", "--resident", "--state", "grown.npz"],
     "--state: a resident gateware run grows its modules on the device"),
    (["--steps", "4", "--inputs", "nowhere.json"], "nowhere.json does not exist"),
    (["--steps", "60", "--inputs", "brains/loop3.inputs.json"], "gives 48 drives, fewer than the 60"),
    (["--steps", "4", "--inputs", "brains/loop3.json"], "not a brain inputs file"),
    (["--steps", "4", "--out", "brains/loop3.json"], "exists and is not a folder"),
])
def test_bad_run_options(work, argv, words):
    _refused(work, ["brain", "run", "brains/loop3.json", "--out", "new", *argv], words)


@pytest.mark.parametrize("change, words", [
    (lambda d: d["connections"][0]["to"].update(module="nope"), "connections[0] (left.out -> nope input 0)"),
    (lambda d: d["connections"][1]["to"].update(module="left", input=1),
     "input 1 (3, 2, 1) of module 'left' has two sources"),
    (lambda d: d.update(version=7), "version 7"),
    (lambda d: d["modules"][2].update(size=[6, 6, 5]),
     "module 'hub': loop3-hub.json: chromosome is for a 6x6x6 box but the configuration size is 6x6x5"),
])
def test_a_bad_brain_is_refused_by_both_actions(work, change, words):
    path = work / "brains" / "loop3.json"
    d = json.loads(path.read_text())
    change(d)
    path.write_text(json.dumps(d))
    for argv in (["brain", "check", "brains/loop3.json"],
                 ["brain", "run", "brains/loop3.json", "--steps", "3", "--out", "new"]):
        msg = _refused(work, argv, words)
        assert msg.startswith("cbm brain: error: brains/loop3.json: "), msg


def test_a_missing_action_or_file(work):
    _refused(work, ["brain"], "ACTION")
    _refused(work, ["brain", "check", "none.json"], "none.json does not exist")
    os.mkfifo(work / "fifo.json")
    _refused(work, ["brain", "check", "fifo.json"], "is a named pipe (FIFO), not a regular file")


def _refused(folder, argv, words):
    before = snapshot(folder)
    rc, out, err = _call(folder, argv)
    lines = err.strip().splitlines()
    assert rc == 2, (argv, rc, out, err)
    assert len(lines) == 1 and "Traceback" not in err, lines
    assert words in lines[0], (words, lines[0])
    assert snapshot(folder) == before, "a file was created or changed"
    return lines[0]


def test_every_file_is_written_atomically(work):
    """Two write points per file (machine.files.write_atomic): the brain file and the
    run's trains and figure."""
    from machine.files import write_points
    write_points(reset=True)
    rc, _, err = _call(work, ["brain", "run", "brains/loop3.json", "--steps", "3", "--out", "o"])
    assert rc == 0, err
    assert write_points() == 4 and sorted(os.listdir(work / "o")) == ["trains.json", "trains.png"]
    write_points(reset=True)
    Brain.load(BRAINS / "loop3.json").save(work / "again.json", inline=True)
    assert write_points() == 2


def test_show_draws_the_module_graph(work):
    rc, out, err = _call(work, ["brain", "show", "brains/loop3.json", "--out", "pic"])
    assert rc == 0 and err == "", err
    brain = Brain.load(BRAINS / "loop3.json")
    neurons = sum(int(g.phenotype.counts()["neurons"][0]) for g in emulator.brain.BrainState(brain).growth)
    assert f"3 modules, {neurons} neurons grown; wrote pic/brain.png" in out
    assert (work / "pic" / "brain.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _refused(work, ["brain", "show", "brains/loop3.json", "--out", "brains/loop3.json"],
             "exists and is not a folder")


def _chromosome(path, size, preset, seed):
    from machine import Chromosome, MachineConfig, random_chromosomes
    segs = random_chromosomes(MachineConfig(size, preset), 1, seed)[0]
    Chromosome(segs, size, preset).save(path)
    return segs


def test_set_writes_a_copy_with_one_chromosome_replaced(work):
    segs = _chromosome(work / "hub2.json", (6, 6, 6), "codi-1bit", 3)
    rc, out, err = _call(work, ["brain", "set", "brains/loop3.json", "--module", "hub",
                                "--chromosome", "hub2.json", "-o", "brains/loop3b.json"])
    assert rc == 0 and err == "", err
    old, new = Brain.load(BRAINS / "loop3.json"), Brain.load(work / "brains" / "loop3b.json")
    assert new.modules[2].segments.tolist() == segs.tolist()
    assert [m.segments.tolist() for m in new.modules[:2]] == [m.segments.tolist() for m in old.modules[:2]]
    assert new.connections == old.connections and new.outputs == old.outputs
    # beside the source, the other modules still name their chromosome files
    assert [m.chromosome for m in new.modules] == [m.chromosome for m in old.modules[:2]] + [None]


@pytest.mark.parametrize("argv, words", [
    (["--module", "nope", "--chromosome", "hub2.json"], "--module 'nope': the brain has no such module"),
    (["--module", "left", "--chromosome", "hub2.json"],
     "a 6x6x6 codi-1bit chromosome, but module 'left' is 4x4x4 cho-song"),
    (["--module", "hub", "--chromosome", "none.json"], "none.json does not exist"),
])
def test_set_refuses_bad_input(work, argv, words):
    _chromosome(work / "hub2.json", (6, 6, 6), "codi-1bit", 3)
    _refused(work, ["brain", "set", "brains/loop3.json", *argv, "-o", "new.json"], words)
    _refused(work, ["brain", "set", "brains/loop3.json", "--module", "hub", "--chromosome",
                    "hub2.json", "-o", "brains/loop3.json"], "must not be the brain file itself")


def test_grow_writes_a_state_that_run_starts_from(work):
    rc, out, err = _call(work, ["brain", "grow", "brains/loop3.json", "-o", "grown.npz"])
    assert rc == 0 and err == "", err
    assert "3 modules grown" in out and "wrote grown.npz" in out
    runs = {}
    for device in ("engine", "emulator"):
        for state in ([], ["--state", "grown.npz"]):
            name = f"{device}{'-state' if state else ''}"
            rc, _, err = _call(work, ["brain", "run", "brains/loop3.json", "--steps", "12", "--device",
                                      device, "--inputs", "brains/loop3.inputs.json", *state,
                                      "--out", name])
            assert rc == 0, err
            runs[name] = (work / name / "trains.json").read_bytes()
    assert len(set(runs.values())) == 1
    _refused(work, ["brain", "grow", "brains/loop3.json", "-o", "grown.json"], "must be a .npz file")
    _refused(work, ["brain", "run", "brains/loop3.json", "--steps", "3", "--state", "brains/loop3.json",
                    "--out", "x"], "is corrupt or truncated")
