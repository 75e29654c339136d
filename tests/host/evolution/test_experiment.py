"""The evolution experiment: run folders, exact resume (kill -9 included), identical results
whatever the workers or back end, and clear refusals of bad input."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from machine import Chromosome
from machine.errors import ConfigError
from host.robot.interface import InterfaceParams
from host.commands.cli import main as cbm
from host.robot.episode import EpisodeParams
from host.evolution.experiment import (EvolutionConfig, run_evolution, evaluate_population, SerialEvaluator)
from host.evolution.ga import GAParams

# neuron activity "fired" (the spec's rule; "input", the default, has tests of its own)
SMALL = ["--generations", "3", "--population", "6", "--max-samples", "120", "--seed", "5",
         "--world", "square", "--neuron-activity", "fired"]


def small_config(generations=3, seed=5):
    return EvolutionConfig(EpisodeParams(InterfaceParams(neuron_activity="fired"), max_samples=120),
                           GAParams(population=6), "square", generations, seed)


RESULT_FILES = ["config.json", "stats.jsonl", "checkpoint.npz", "best.json", "trace.json",
                "best/gen_0000.json", "best/gen_0001.json", "best/gen_0002.json",
                "champions/gen_0000.json", "champions/gen_0002.json"]


def assert_same_run(a, b):
    for f in RESULT_FILES:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    for f in ("fitness.png", "trajectory.png", "activations.png"):
        assert (b / f).stat().st_size > 1000


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    assert cbm(["evolve", *SMALL, "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    return out


def test_run_folder_contents(reference_run):
    cfg = json.loads((reference_run / "config.json").read_text())
    assert cfg["ga"]["population"] == 6 and cfg["seed"] == 5 and cfg["generations"] == 3
    assert cfg["world"]["name"] == "square" and cfg["episode"]["max_samples"] == 120
    rows = [json.loads(l) for l in (reference_run / "stats.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in rows] == [0, 1, 2]
    for r in rows:
        assert 0 <= r["worst"] <= r["mean"] <= r["best"] <= 1
        assert r["neurons_mean"] > 0 and "laps" in r
    best = Chromosome.load(reference_run / "best" / "gen_0002.json")
    assert best.segments.shape == (512,)
    assert [r["generation"] for r in rows if "champion_index" in r] == [0, 2]
    assert not (reference_run / "champions" / "gen_0001.json").exists()
    trace = json.loads((reference_run / "trace.json").read_text())
    champ = rows[-1]                         # the last generation's champion
    # the replayed champion scores exactly what it scored in its generation
    assert trace["result"]["fitness"] == champ["champion_fitness"]
    assert (trace["generation"], trace["index"]) == (champ["generation"], champ["champion_index"])


def test_same_seed_same_run(tmp_path, reference_run):
    out = tmp_path / "again"
    run_evolution(out, small_config(), workers=1, progress=False)
    assert_same_run(reference_run, out)


def test_resume_after_interruption_equals_uninterrupted(tmp_path, reference_run):
    out = tmp_path / "run"
    run_evolution(out, small_config(), workers=1, progress=False, stop_after=1)
    assert len((out / "stats.jsonl").read_text().splitlines()) == 1
    assert not (out / "best.json").exists()
    assert cbm(["evolve", "--resume", str(out), "--workers", "1", "--no-progress"]) == 0
    assert_same_run(reference_run, out)


def test_resume_after_kill_9(tmp_path, reference_run):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "host.commands.cli", "evolve", *SMALL, "--max-samples", "120",
           "--out", str(out), "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stats = out / "stats.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if stats.exists() and stats.read_text().count("\n") >= 1:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert cbm(["evolve", "--resume", str(out), "--workers", "1", "--no-progress"]) == 0
    assert_same_run(reference_run, out)


def test_results_do_not_depend_on_workers(tmp_path, reference_run):
    out = tmp_path / "pool"
    run_evolution(out, small_config(), workers=2, progress=False)
    assert_same_run(reference_run, out)


def test_dask_cluster_gives_the_in_process_result(tmp_path, reference_run):
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        assert cbm(["evolve", *SMALL, "--out", str(out), "--dask", cluster.scheduler_address,
                    "--no-progress"]) == 0
    assert_same_run(reference_run, out)


def test_chunking_does_not_change_fitness():
    cfg = small_config()
    pop = np.random.default_rng(1).integers(0, 128, (6, 512)).astype(np.uint16)

    class Three(SerialEvaluator):
        n_workers = 3
    a = evaluate_population(cfg, pop, 4, SerialEvaluator())
    b = evaluate_population(cfg, pop, 4, Three())
    for k in a:
        assert np.array_equal(a[k], b[k]), k


# --- mixed runs: the trials take turns in several worlds --------------------------------

def test_trial_t_of_a_mixed_run_runs_in_the_t_mod_n_th_world():
    """Every trial of a mixed run scores what it scores alone in its world (the run's world
    first, then ``worlds`` in order), for the evolution's trials and for any other trial
    numbers; the order of the worlds matters."""
    from host.device import get_backend
    from host.robot.episode import evaluate_trials
    base = small_config()
    cfg = EvolutionConfig(base.episode, base.ga, base.world, base.generations, base.seed,
                          worlds="octagon,elbow")
    assert [w.name for w in cfg.trial_worlds] == ["square", "octagon", "elbow"]
    pop = np.random.default_rng(1).integers(0, 128, (6, 512)).astype(np.uint16)
    mixed = evaluate_population(cfg, pop, 4, SerialEvaluator())
    alone = evaluate_population(base, pop, 4, SerialEvaluator())
    assert not np.array_equal(mixed["fitness"], alone["fitness"])
    engine = get_backend("engine")

    def by_hand(i, first, T):
        runs = [evaluate_trials(pop[i][None], ["square", "octagon", "elbow"][t % 3], cfg.episode,
                                cfg.seed, 4, [i], backend=engine, trials=1, first_trial=t)
                for t in range(first, first + T)]
        return (np.array([r.fitness[0] for r in runs]).mean(), sum(int(r.samples[0]) for r in runs))
    for i in range(6):
        assert by_hand(i, 0, 3) == (mixed["fitness"][i], mixed["samples"][i])
    later = evaluate_population(cfg, pop[[2]], 4, SerialEvaluator(), indices=[2], trials=4,
                                first_trial=1000)
    assert by_hand(2, 1000, 4) == (later["fitness"][0], later["samples"][0])
    swapped = EvolutionConfig(base.episode, base.ga, base.world, base.generations, base.seed,
                              worlds="elbow,octagon")
    assert not np.array_equal(evaluate_population(swapped, pop, 4, SerialEvaluator())["fitness"],
                              mixed["fitness"])


def test_the_sensing_check_in_another_world():
    """``sensing_check(world=W)``: the run's fresh trials, in W from W's start pose."""
    from host.device import get_backend
    from host.evolution.experiment import FRESH_TRIAL, sensing_check
    from host.robot.episode import evaluate_trials
    cfg = small_config()
    seg = np.random.default_rng(2).integers(0, 128, 512).astype(np.uint16)
    got = sensing_check(cfg, seg, 3, 1, trials=2, world="elbow")
    want = tuple(float(evaluate_trials(seg[None], "elbow", cfg.episode, cfg.seed, 3, [1],
                                       backend=get_backend("engine"), trials=2, first_trial=FRESH_TRIAL,
                                       blind=b).lap_rate[0]) for b in (False, True))
    assert got == want


def test_a_mixed_run_records_its_worlds_and_resumes_exactly(tmp_path, reference_run, capsys):
    """``--worlds`` is written to config.json (the worlds themselves, as ``world`` is) only
    when given, so a plain run's folder is as before; a mixed run resumes exactly, and a
    resume with other worlds is refused."""
    assert "worlds" not in json.loads((reference_run / "config.json").read_text())
    out, part = tmp_path / "mixed", tmp_path / "part"
    args = [*SMALL, "--worlds", "octagon,elbow", "--workers", "1", "--no-progress"]
    assert cbm(["evolve", *args, "--out", str(out)]) == 0
    doc = json.loads((out / "config.json").read_text())
    assert [w["name"] for w in doc["worlds"]] == ["octagon", "elbow"] and doc["world"]["name"] == "square"
    assert doc["worlds"][1] == EvolutionConfig(worlds="elbow").worlds[0].to_dict()
    assert EvolutionConfig.from_dict(doc).to_dict() == doc
    assert (out / "stats.jsonl").read_bytes() != (reference_run / "stats.jsonl").read_bytes()
    run_evolution(part, EvolutionConfig.from_dict(doc), workers=2, progress=False, stop_after=1)
    assert cbm(["evolve", "--resume", str(part), "--worlds", "octagon,elbow", "--workers", "1",
                "--no-progress"]) == 0
    assert_same_run(out, part)
    capsys.readouterr()
    assert cbm(["evolve", "--resume", str(out), "--worlds", "elbow", "--no-progress"]) == 2
    assert "was run with --worlds octagon,elbow, not elbow" in _err(capsys)
    doc["worlds"] = "octagon"
    with pytest.raises(ConfigError, match="bad.json: worlds must be a list of worlds"):
        EvolutionConfig.from_dict(doc, "bad.json")


# --- bad input ----------------------------------------------------------------------------

def _err(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_existing_run_is_not_overwritten(reference_run, capsys):
    before = {f: (reference_run / f).read_bytes() for f in RESULT_FILES}
    assert cbm(["evolve", *SMALL, "--out", str(reference_run), "--no-progress"]) == 2
    assert "already holds a run" in _err(capsys)
    assert before == {f: (reference_run / f).read_bytes() for f in RESULT_FILES}


def test_resume_with_other_configuration_is_refused(reference_run, capsys):
    before = (reference_run / "stats.jsonl").read_bytes()
    assert cbm(["evolve", "--resume", str(reference_run), "--population", "8", "--no-progress"]) == 2
    assert "was run with --population 6, not 8" in _err(capsys)
    assert (reference_run / "stats.jsonl").read_bytes() == before


def test_tournament_selection_is_recorded_and_resumes_exactly(tmp_path, reference_run, capsys):
    """The paper's selection is not written (older run folders resume as before); a
    tournament run records it, resumes exactly, and refuses another selection."""
    assert "selection" not in json.loads((reference_run / "config.json").read_text())["ga"]
    assert cbm(["evolve", "--resume", str(reference_run), "--selection", "half", "--no-progress"]) == 0
    out, part = tmp_path / "t", tmp_path / "part"
    args = [*SMALL, "--selection", "tournament", "--tournament-size", "2", "--workers", "1",
            "--no-progress"]
    assert cbm(["evolve", *args, "--out", str(out)]) == 0
    ga = json.loads((out / "config.json").read_text())["ga"]
    assert ga["selection"] == "tournament" and ga["tournament_size"] == 2
    assert (out / "stats.jsonl").read_bytes() != (reference_run / "stats.jsonl").read_bytes()
    run_evolution(part, EvolutionConfig.from_dict(json.loads((out / "config.json").read_text())),
                  workers=1, progress=False, stop_after=1)
    assert cbm(["evolve", "--resume", str(part), "--workers", "1", "--no-progress"]) == 0
    assert_same_run(out, part)
    capsys.readouterr()
    assert cbm(["evolve", "--resume", str(out), "--selection", "half", "--no-progress"]) == 2
    assert "was run with --selection tournament, not half" in _err(capsys)


def test_the_seed_probability_is_recorded_as_a_number(tmp_path, reference_run, capsys):
    """config.json holds the probability the run used (the preset's unless given), so a
    later change of a preset's default cannot change what an old run folder means."""
    assert json.loads((reference_run / "config.json").read_text())["ga"]["seed_probability"] == 0.2
    codi = EvolutionConfig(EpisodeParams(InterfaceParams(preset="codi-1bit")))
    assert codi.to_dict()["ga"]["seed_probability"] == 0.7
    out = tmp_path / "dense"
    assert cbm(["evolve", *SMALL, "--seed-probability", "0.5", "--out", str(out), "--workers", "1",
                "--no-progress"]) == 0
    assert json.loads((out / "config.json").read_text())["ga"]["seed_probability"] == 0.5
    assert (out / "stats.jsonl").read_bytes() != (reference_run / "stats.jsonl").read_bytes()
    capsys.readouterr()
    assert cbm(["evolve", "--resume", str(out), "--seed-probability", "0.2", "--no-progress"]) == 2
    assert "was run with --seed-probability 0.5, not 0.2" in _err(capsys)
    assert cbm(["evolve", *SMALL, "--seed-probability", "2", "--out", str(tmp_path / "bad"),
                "--no-progress"]) == 2
    assert "seed_probability must be a probability in [0, 1], not 2.0" in _err(capsys)
    assert not (tmp_path / "bad").exists()


def test_the_output_size_is_an_option(tmp_path, reference_run, capsys):
    """--output-size picks the output squares; it is recorded and a resume must agree."""
    assert json.loads((reference_run / "config.json").read_text())["episode"]["interface"][
        "output_size"] == 4                                       # the default (docs/robot.md)
    out = tmp_path / "wide"
    assert cbm(["evolve", *SMALL, "--output-size", "6", "--out", str(out), "--workers", "1",
                "--no-progress"]) == 0
    cfg = EvolutionConfig.from_dict(json.loads((out / "config.json").read_text()))
    assert cfg.episode.interface.output_size == 6
    assert set(cfg.machine_config.channels[0]) == {(x, y, 7) for x in range(1, 7) for y in range(1, 7)}
    capsys.readouterr()
    assert cbm(["evolve", "--resume", str(out), "--output-size", "2", "--no-progress"]) == 2
    assert "was run with --output-size 6, not 2" in _err(capsys)


def _as_version_1(doc):
    """A configuration as version 1 wrote it: no ga.seed_probability (cho-song's was 0.05)."""
    return {**doc, "version": 1, "ga": {k: v for k, v in doc["ga"].items() if k != "seed_probability"}}


def test_a_version_1_run_folder_reads_and_resumes_as_it_was_run(tmp_path, monkeypatch):
    """A folder written before the seed probability was recorded continues with 0.05, the
    cho-song value of the time, exactly as the same run at 0.05 from the start."""
    old = small_config()
    old = EvolutionConfig(old.episode, GAParams(population=6, seed_probability=0.05), old.world,
                          old.generations, old.seed)
    assert EvolutionConfig.from_dict(_as_version_1(old.to_dict())) == old
    whole = tmp_path / "whole"
    run_evolution(whole, old, workers=1, progress=False)
    part = tmp_path / "part"
    with monkeypatch.context() as m:                 # the folder as the earlier version wrote it
        m.setattr(EvolutionConfig, "to_dict", lambda self, f=EvolutionConfig.to_dict: _as_version_1(f(self)))
        run_evolution(part, old, workers=1, progress=False, stop_after=1)
    assert json.loads((part / "config.json").read_text())["version"] == 1
    assert cbm(["evolve", "--resume", str(part), "--workers", "1", "--no-progress"]) == 0
    for f in RESULT_FILES[1:]:
        if f == "checkpoint.npz":                    # it names its configuration's digest
            with np.load(part / f, allow_pickle=False) as a, np.load(whole / f, allow_pickle=False) as b:
                assert np.array_equal(a["population"], b["population"])
        else:
            assert (part / f).read_bytes() == (whole / f).read_bytes(), f


def test_corrupt_checkpoint_is_refused_and_kept(tmp_path, capsys):
    out = tmp_path / "run"
    run_evolution(out, small_config(), workers=1, progress=False, stop_after=1)
    data = (out / "checkpoint.npz").read_bytes()
    (out / "checkpoint.npz").write_bytes(data[:100])
    stats = (out / "stats.jsonl").read_bytes()
    assert cbm(["evolve", "--resume", str(out), "--no-progress"]) == 2
    assert "checkpoint.npz is corrupt or truncated" in _err(capsys)
    assert (out / "checkpoint.npz").read_bytes() == data[:100]
    assert (out / "stats.jsonl").read_bytes() == stats


@pytest.mark.parametrize("argv, msg", [
    (["--device", "fpga9000"], "unknown device 'fpga9000'"),
    (["--population", "1"], "population must be an integer of at least 2"),
    (["--mutation-rate", "2"], r"mutation_rate must be a probability in [0, 1]"),
    (["--world", "no-such-world"], "no world named 'no-such-world'"),
    (["--size", "0x8x8"], "size must be positive"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--worlds", "octagon,nope"], "worlds: no world named 'nope'"),
    (["--worlds", "octagon,octagon"], "worlds names 'octagon' twice"),
    (["--worlds", "square"], "worlds names 'square', the run's world, which takes the first turn"),
    (["--worlds", "octagon,elbow,baffles"], "worlds: 4 worlds take turns over the 3 trials of an "
                                            "individual, so 1 would score nobody; name at most 2"),
    (["--worlds", "elbow", "--trials", "1"], "worlds: 2 worlds take turns over the 1 trials"),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, argv, msg):
    out = tmp_path / "run"
    assert cbm(["evolve", *SMALL, "--out", str(out), "--no-progress", *argv]) == 2
    assert msg in _err(capsys)
    assert not (out / "stats.jsonl").exists()


def test_unwritable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cbm(["evolve", *SMALL, "--out", str(blocker), "--no-progress"]) == 2
    assert "exists and is not a folder" in _err(capsys)
    assert cbm(["evolve", *SMALL, "--out", str(blocker / "sub"), "--no-progress"]) == 2
    assert "cannot write to output folder" in _err(capsys)
    assert blocker.read_text() == "x"


def test_resume_of_a_missing_folder(tmp_path, capsys):
    assert cbm(["evolve", "--resume", str(tmp_path / "nope"), "--no-progress"]) == 2
    assert "is not a run folder" in _err(capsys)


#: a run small enough for a device that is slow per robot sample: one generation (its
#: champion chosen and checked, the replay), three individuals, one trial each
TINY = ["--generations", "1", "--population", "3", "--max-samples", "40", "--trials", "1",
        "--seed", "5", "--world", "square", "--neuron-activity", "fired"]


def _files(folder):
    """Every file of a run folder but its wall-clock timings, by relative path."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "timing.jsonl"}


def test_evolution_on_the_verilated_machine_equals_the_emulator_run(tmp_path):
    runs = {}
    for device in ("emulator", "verilator"):
        out = tmp_path / device
        assert cbm(["evolve", *TINY, "--out", str(out), "--device", device, "--workers", "1",
                    "--no-progress"]) == 0
        runs[device] = _files(out)
    assert "champions/gen_0000.json" in runs["emulator"] and "replay.gif" in runs["emulator"]
    assert runs["verilator"] == runs["emulator"]


def test_non_utf8_statistics_are_one_line_and_kept(tmp_path, capsys):
    out = tmp_path / "run"
    run_evolution(out, small_config(), workers=1, progress=False, stop_after=1)
    stats = out / "stats.jsonl"
    stats.write_bytes(b"\xff\xfe" + stats.read_bytes())
    before = stats.read_bytes()
    assert cbm(["evolve", "--resume", str(out), "--no-progress"]) == 2
    assert "stats.jsonl is corrupt: line 1 is not UTF-8 text" in _err(capsys)
    assert stats.read_bytes() == before


def test_overwide_checkpoint_is_refused_before_the_statistics_are_cut(tmp_path, capsys):
    from machine.files import read_npz, write_npz
    out = tmp_path / "run"
    run_evolution(out, small_config(), workers=1, progress=False)          # 3 generations
    meta, arrays = read_npz(out / "checkpoint.npz", "checkpoint", ["population"], limit=1 << 20)
    pop = arrays["population"].copy()
    pop[2, 17] = 0x1FF                                     # wider than cho-song's 7 bits
    write_npz(out / "checkpoint.npz", dict(meta, generation=1), population=pop)
    before = {f: (out / f).read_bytes() for f in ("stats.jsonl", "timing.jsonl", "checkpoint.npz")}
    assert cbm(["evolve", "--resume", str(out), "--no-progress"]) == 2
    err = _err(capsys)
    assert "checkpoint.npz: segment 17 has value 511, wider than the segment width of 7 bits" in err
    assert before == {f: (out / f).read_bytes() for f in before}


def test_resume_refuses_statistics_that_miss_generations(tmp_path, capsys):
    out = tmp_path / "run"
    run_evolution(out, small_config(), workers=1, progress=False, stop_after=2)
    (out / "stats.jsonl").write_text((out / "stats.jsonl").read_text().splitlines()[1] + "\n")
    before = (out / "stats.jsonl").read_bytes()
    assert cbm(["evolve", "--resume", str(out), "--no-progress"]) == 2
    assert "checkpoint.npz continues at generation 2" in _err(capsys)
    assert (out / "stats.jsonl").read_bytes() == before


def test_resume_refuses_a_missing_champion(tmp_path, capsys):
    out = tmp_path / "run"
    run_evolution(out, small_config(), workers=1, progress=False, stop_after=2)
    (out / "champions" / "gen_0000.json").unlink()
    before = (out / "stats.jsonl").read_bytes()
    assert cbm(["evolve", "--resume", str(out), "--no-progress"]) == 2
    assert "gen_0000.json" in _err(capsys)
    assert (out / "stats.jsonl").read_bytes() == before


def test_the_run_files_fit_the_sizes_the_run_folder_allows(reference_run):
    # the limits of the run folder's readers are derived from the fields the run writes:
    # the rows a real run wrote use those fields only, and every file fits its limit
    from host.evolution.runfolder import (CONFIG_FILE_BYTES, JSONL_BYTES, MAX_GENERATIONS,
                                          STATS_FIELDS, TIMING_FIELDS, checkpoint_bytes)
    rows = [json.loads(l) for l in (reference_run / "stats.jsonl").read_text().splitlines()]
    assert set().union(*rows) <= set(STATS_FIELDS)
    assert set(next(r for r in rows if "champion_index" in r)) == set(STATS_FIELDS)
    timing = [json.loads(l) for l in (reference_run / "timing.jsonl").read_text().splitlines()]
    assert all(set(r) == set(TIMING_FIELDS) for r in timing)
    for name in JSONL_BYTES:
        size = (reference_run / name).stat().st_size
        assert size * MAX_GENERATIONS / len(rows) <= JSONL_BYTES[name], name
    assert (reference_run / "checkpoint.npz").stat().st_size <= checkpoint_bytes((6, 512))
    assert (reference_run / "config.json").stat().st_size <= CONFIG_FILE_BYTES


def test_a_screened_generation_0_keeps_the_best_of_the_pool(tmp_path):
    """``--screen 3``: generation 0 is the best 6 of 18 candidates (the unscreened
    generation 0 and 12 more) by their fitness, evaluated here again independently with
    the same trials; its stats row says so; generation 1 follows from the kept ones as
    from any population; resume gives the same run; config.json records the screen, and
    a run without it keeps the old config.json (no "screen")."""
    from host.evolution.ga import initial_population, screen_pool
    base = small_config(generations=2)
    cfg = EvolutionConfig(base.episode, GAParams(population=6, screen=3), base.world, 2, base.seed)
    out = tmp_path / "screened"
    run_evolution(out, cfg, workers=1, progress=False)
    rows = [json.loads(l) for l in (out / "stats.jsonl").read_text().splitlines()]
    assert rows[0]["screened"] == 18 and "screened" not in rows[1]
    mc = cfg.machine_config
    pop0 = initial_population(mc, cfg.ga, cfg.seed)
    pool = screen_pool(mc, cfg.ga, cfg.seed, pop0)
    assert pool.shape == (18, mc.n_cells) and np.array_equal(pool[:6], pop0)
    fit = evaluate_population(cfg, pool, 0, SerialEvaluator())["fitness"]
    best6 = sorted(sorted(range(18), key=lambda i: (-fit[i], i))[:6])
    assert rows[0]["best"] == fit.max() and rows[0]["mean"] == pytest.approx(fit[best6].mean())
    b0 = Chromosome.load(out / "best" / "gen_0000.json")
    assert np.array_equal(b0.segments, pool[best6][rows[0]["best_index"]])
    assert json.loads((out / "config.json").read_text())["ga"]["screen"] == 3
    again = tmp_path / "again"
    run_evolution(again, cfg, workers=1, progress=False, stop_after=1)
    run_evolution(again, resume=True, workers=1, progress=False)
    for f in ("stats.jsonl", "best.json", "checkpoint.npz", "best/gen_0001.json"):
        assert (out / f).read_bytes() == (again / f).read_bytes(), f
    assert "screen" not in base.to_dict()["ga"]
    with pytest.raises(ConfigError, match="^screen must be an integer in 1..100, not 0$"):
        GAParams(population=6, screen=0)
