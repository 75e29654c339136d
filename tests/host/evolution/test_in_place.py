"""Evolution in place (``cbm evolve --brain FILE --module NAME``): a one-module brain gives
today's run folder, a module beside a fixed one evolves deterministically (workers, resume),
the champion goes back into the brain with ``cbm brain set``, and bad input is refused in
one line before anything is written."""

import json
import os

import numpy as np
import pytest

from machine import Chromosome
from machine.brain import Brain
from machine.brain_state import brain_digest
from machine.files import read_npz
from host.commands.cli import main as cbm
from host.evolution.experiment import EvolutionConfig, run_evolution
from host.evolution.runfolder import config_digest
from repo_paths import BRAINS
from robot_brains import one_module

ARGS = ["--generations", "2", "--population", "4", "--max-samples", "120", "--seed", "2",
        "--trials", "1", "--no-progress"]
ONE, REFLEX = str(BRAINS / "robot-one.json"), str(BRAINS / "robot-reflex.json")
#: the files whose bytes may differ between two runs of one configuration (wall-clock seconds)
TIMING = "timing.jsonl"


def _files(folder):
    out = {}
    for root, _, names in os.walk(folder):
        for n in names:
            p = os.path.join(root, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, folder)] = f.read()
    return out


def _evolve(tmp_path_factory, name, *extra):
    out = tmp_path_factory.mktemp(name) / "run"
    assert cbm(["evolve", *ARGS, "--out", str(out), *extra]) == 0
    return out


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    return _evolve(tmp_path_factory, "plain", "--workers", "1")


@pytest.fixture(scope="module")
def one(tmp_path_factory):
    return _evolve(tmp_path_factory, "one", "--workers", "1", "--brain", ONE, "--module", "m")


@pytest.fixture(scope="module")
def reflex_run(tmp_path_factory):
    return _evolve(tmp_path_factory, "reflex", "--workers", "1", "--brain", REFLEX, "--module", "m")


def _same_but_timing(a, b):
    fa, fb = _files(a), _files(b)
    assert sorted(fa) == sorted(fb)
    for name in fa:
        if name != TIMING:
            assert fa[name] == fb[name], name
    ta = [json.loads(line) for line in fa[TIMING].decode().splitlines()]
    tb = [json.loads(line) for line in fb[TIMING].decode().splitlines()]
    assert [(r["generation"], r["robot_samples"]) for r in ta] == \
        [(r["generation"], r["robot_samples"]) for r in tb]


def test_a_one_module_brain_gives_the_plain_run_folder(plain, one):
    """Every file byte for byte but three: config.json (the recorded brain), checkpoint.npz
    (the configuration's digest in its meta) and timing.jsonl (wall-clock seconds)."""
    fp, fo = _files(plain), _files(one)
    assert sorted(fp) == sorted(fo)
    for name in fp:
        if name not in ("config.json", "checkpoint.npz", TIMING):
            assert fp[name] == fo[name], name
    cp, co = json.loads(fp["config.json"]), json.loads(fo["config.json"])
    brain = co.pop("brain")
    assert co == cp
    assert brain == {"module": "m", "digest": brain_digest(Brain.load(ONE)),
                     "brain": Brain.load(ONE).to_dict(inline=True)}
    got = []
    for run, cfg in ((plain, cp), (one, {**co, "brain": brain})):
        meta, arrays = read_npz(run / "checkpoint.npz", "checkpoint", ["population"], limit=1 << 20)
        assert meta.pop("config_sha256") == config_digest(cfg)
        got.append((meta, arrays["population"]))
    assert got[0][0] == got[1][0] and np.array_equal(got[0][1], got[1][1])
    tp = [json.loads(line) for line in fp[TIMING].decode().splitlines()]
    to = [json.loads(line) for line in fo[TIMING].decode().splitlines()]
    assert [r["robot_samples"] for r in tp] == [r["robot_samples"] for r in to]


def test_a_module_beside_a_fixed_one_evolves_with_the_fixed_one(plain, reflex_run):
    stats = (reflex_run / "stats.jsonl").read_text()
    assert len(stats.splitlines()) == 2
    # the same GA, the same start population: only the fixed module makes the difference
    assert stats != (plain / "stats.jsonl").read_text()
    assert Chromosome.load(reflex_run / "best" / "gen_0000.json").segments.shape == (512,)


def test_the_reflex_run_is_the_same_with_two_workers(tmp_path_factory, reflex_run):
    two = _evolve(tmp_path_factory, "reflex2", "--workers", "2", "--brain", REFLEX, "--module", "m")
    _same_but_timing(reflex_run, two)


def test_a_brain_run_resumes_exactly(tmp_path, reflex_run):
    doc = json.loads((reflex_run / "config.json").read_text())
    out = tmp_path / "run"
    run_evolution(out, EvolutionConfig.from_dict(doc), workers=1, progress=False, stop_after=1)
    assert len((out / "stats.jsonl").read_text().splitlines()) == 1
    assert cbm(["evolve", "--resume", str(out), "--workers", "1", "--no-progress"]) == 0
    _same_but_timing(reflex_run, out)


def test_the_champion_goes_back_into_the_brain(tmp_path, reflex_run, capsys):
    new = tmp_path / "evolved.json"
    assert cbm(["brain", "set", REFLEX, "--module", "m", "--chromosome",
                str(reflex_run / "best.json"), "-o", str(new)]) == 0
    old, got = Brain.load(REFLEX), Brain.load(new)
    best = Chromosome.load(reflex_run / "best.json")
    assert np.array_equal(got.modules[0].segments, best.segments)
    assert np.array_equal(got.modules[1].segments, old.modules[1].segments)
    assert got.connections == old.connections and got.inputs == old.inputs
    assert cbm(["brain", "run", str(new), "--steps", "5", "--out", str(tmp_path / "trains")]) == 0
    trains = json.loads((tmp_path / "trains" / "trains.json").read_text())
    assert sorted(trains["outputs"]) == ["left", "reflex", "right"]


def test_replay_of_a_brain_run_is_the_one_module_replay(tmp_path, plain, one):
    """``cbm replay --params RUN/config.json`` of the one-module brain run replays the
    chromosome in that brain: the plain run's replay but for the brain it records."""
    a, b = tmp_path / "a", tmp_path / "b"
    best = str(one / "best.json")
    assert cbm(["replay", best, "--params", str(plain / "config.json"), "--out", str(a)]) == 0
    assert cbm(["replay", best, "--params", str(one / "config.json"), "--out", str(b)]) == 0
    ta, tb = (json.loads((d / "trace.json").read_text()) for d in (a, b))
    assert tb.pop("brain") == {"module": "m", "digest": brain_digest(Brain.load(ONE))}
    assert ta == tb
    for f in ("trajectory.png", "activations.png", "module.png", "replay.gif"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f


# --- bad input: one line, exit 2, nothing written ---------------------------------------------

def _bad(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    rc = cbm(["evolve", *ARGS, "--workers", "1", "--out", str(out), *argv])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert message in lines[0], lines[0]
    assert not out.exists()


@pytest.fixture(scope="module")
def bad_brains(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    b = one_module()
    Brain(b.modules, (), b.inputs[1:], b.outputs, b.steps).save(d / "no-west.json", inline=True)
    Brain(b.modules, (), b.inputs, b.outputs[1:], b.steps).save(d / "no-left.json", inline=True)
    return d


@pytest.mark.parametrize("argv, message", [
    (["--brain", ONE], "--brain needs --module NAME: the module of the brain to evolve"),
    (["--module", "m"], "--module needs --brain FILE: the brain the module is evolved in"),
    (["--brain", ONE, "--module", "hub"], "--module hub: the brain has no such module (its modules: m)"),
    (["--brain", REFLEX, "--module", "reflex"], "size 4x4x4 is too small for the controller interface"),
    (["--brain", ONE, "--module", "m", "--size", "6x6x6"],
     "module m has size 8x8x8, the evolution 6x6x6: leave --size out"),
    (["--brain", ONE, "--module", "m", "--preset", "codi-1bit"],
     "module m has preset cho-song, the evolution codi-1bit: leave --preset out"),
    (["--brain", ONE, "--module", "m", "--neuron-activity", "fired"],
     "module m has neuron_activity input, the evolution fired: leave --neuron-activity out"),
    (["--brain", ONE, "--module", "m", "--burst-steps", "8"],
     "the brain runs 16 signaling steps a brain step, not --burst-steps 8"),
    (["--brain", ONE, "--module", "m", "--device", "emulator"],
     "a module evolved in a brain runs on the engine device, not --device emulator"),
    (["--brain", "no-such-brain.json", "--module", "m"], "no-such-brain.json"),
    (["--brain", str(BRAINS / "loop3.json"), "--module", "hub"],
     "the brain lacks the robot's external input 'west_0' (the robot feeds west_0, west_1, "),
])
def test_bad_brain_options_are_refused(tmp_path, capsys, argv, message):
    _bad(tmp_path, capsys, argv, message)


@pytest.mark.parametrize("name, message", [
    ("no-west.json", "the brain lacks the robot's external input 'west_0'"),
    ("no-left.json", "the brain lacks the external output 'left'"),
])
def test_a_brain_without_the_robots_io_is_refused(tmp_path, capsys, bad_brains, name, message):
    _bad(tmp_path, capsys, ["--brain", str(bad_brains / name), "--module", "m"], message)


def test_resume_takes_no_brain_and_replay_no_other_device(tmp_path, capsys, one):
    before = _files(one)
    rc = cbm(["evolve", "--resume", str(one), "--brain", ONE, "--module", "m", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].endswith(
        f"--brain and --module start a new run; {one} records its own brain (if any): resume it "
        f"without them"), err
    assert _files(one) == before
    out = tmp_path / "never"
    rc = cbm(["replay", str(one / "best.json"), "--params", str(one / "config.json"),
              "--device", "emulator", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "evolved module m in a brain, which runs on the engine " \
        "device, not --device emulator" in err[0], err
    assert not out.exists()


def test_an_edited_brain_record_is_refused_on_resume(tmp_path, capsys, one):
    out = tmp_path / "run"
    doc = json.loads((one / "config.json").read_text())
    run_evolution(out, EvolutionConfig.from_dict(doc), workers=1, progress=False, stop_after=1)
    doc["brain"]["brain"]["steps"] = 8
    (out / "config.json").write_text(json.dumps(doc))
    before = _files(out)
    rc = cbm(["evolve", "--resume", str(out), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "brain: the brain's digest is not the recorded one" in err[0], err
    assert _files(out) == before


def test_a_brain_too_large_to_record_is_refused_before_anything_is_written(tmp_path, monkeypatch, one):
    import host.evolution.experiment as experiment
    from machine.errors import ConfigError
    doc = json.loads((one / "config.json").read_text())
    size = (one / "config.json").stat().st_size
    monkeypatch.setattr(experiment, "CONFIG_FILE_BYTES", size - 1)
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match=f"^the run's configuration takes {size} bytes, more than "
                                          f"a run folder's config.json may \\({size - 1}\\): the "
                                          f"brain is too large to record$"):
        run_evolution(out, EvolutionConfig.from_dict(doc), workers=1, progress=False)
    assert not out.exists()
