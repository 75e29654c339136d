"""bench/studies/reproduce.py: seeds parsed, bad input refused before anything runs, and the
summary of a real (tiny) run read back from its run folder."""

import importlib.util
import json
import os

import pytest

from repo_paths import REPO
from host.device import get_backend
from host.evolution.experiment import FRESH_TRIAL, EvolutionConfig
from host.evolution.rates import LapCount, wilson
from host.robot.episode import evaluate_trials
from machine import Chromosome

# loaded from its file, as ``python bench/studies/reproduce.py`` runs it (bench/ is not installed)
_spec = importlib.util.spec_from_file_location(
    "bench_studies_reproduce", REPO / "bench" / "studies" / "reproduce.py")
reproduce = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reproduce)

TINY = ["--", "--population", "4", "--generations", "2", "--max-samples", "40"]


@pytest.mark.parametrize("text, seeds", [("0-9", list(range(10))), ("3", [3]), ("5-7,0,6", [0, 5, 6, 7])])
def test_seeds(text, seeds):
    assert reproduce.parse_seeds(text) == seeds


@pytest.mark.parametrize("text", ["", "a", "3-1", "1-", "-2"])
def test_bad_seeds(text):
    with pytest.raises(ValueError, match="--seeds"):
        reproduce.parse_seeds(text)


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "x"], "--seeds: 'x' is not a seed"),
    (["--fresh", "0"], "--fresh must be at least 1, not 0"),
    (["--", "--seed", "3"], "--seed is set by this script"),
    (["--at", "0"], "--at must be at least 1, not 0"),
    (["--at", "3", *TINY], "--at 3: the runs to make have 2 generations"),
    (["--at", "3", *TINY[:-4], "--generations", "6"], "--at 3: a run chooses its champion at every 5th"),
    (["--worlds", "octagon,nope"], "--worlds: no world named 'nope'"),
    (["--worlds", "elbow,square,elbow"], "--worlds names 'elbow' twice"),
])
def test_bad_input_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "runs"
    assert reproduce.main(["--out", str(out), *argv]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_an_unfinished_run_is_refused_before_any_other_runs(tmp_path, capsys):
    out = tmp_path / "runs"
    (out / "seed-1").mkdir(parents=True)
    (out / "seed-1" / "stray.txt").write_text("x")
    assert reproduce.main(["--out", str(out), "--seeds", "0-1", *TINY]) == 2
    assert "seed-1 is not a run folder" in capsys.readouterr().err
    assert sorted(os.listdir(out)) == ["seed-1"]            # seed 0 was not started


def test_a_tiny_sweep_is_summarised_from_its_run_folders(tmp_path, capsys):
    out = tmp_path / "runs"
    assert reproduce.main(["--out", str(out), "--seeds", "0", "--fresh", "2", *TINY]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    run, = summary["per_run"]
    rows = [json.loads(x) for x in (out / "seed-0" / "stats.jsonl").read_text().splitlines()]
    assert len(rows) == 2 and run["seed"] == 0
    assert run["best_last"] == round(rows[-1]["best"], 3)
    assert run["line"] == "".join("#" if r["best"] >= 1 else "." for r in rows)
    assert run["wall_s"] > 0 and summary["runs"] == 1
    # every lap count with its trials and interval, and the runs meeting the target with theirs
    for key in ("sighted", "blind"):
        c = run[key]
        assert c["trials"] == 2 and c["rate"] == c["laps"] / 2
        assert c["ci95"] == [round(x, 4) for x in wilson(c["laps"], 2)]
    assert run["meets_target"] == (run["sighted"]["rate"] >= 0.7 and run["blind"]["rate"] <= 0.1)
    assert summary["runs_meeting_target"] == int(run["meets_target"])
    assert summary["runs_meeting_target_ci95"] == [round(x, 4) for x in wilson(int(run["meets_target"]), 1)]
    assert any(line.startswith("runs meeting the per-run target") for line in lines)
    # the champion in each other world (by default octagon, square and elbow), on the same
    # fresh trial numbers from that world's start pose, with the run's episode and seeds
    assert summary["worlds"] == ["octagon", "square", "elbow"] == list(run["worlds"])
    cfg = EvolutionConfig.from_dict(json.loads((out / "seed-0" / "config.json").read_text()))
    chrom = Chromosome.load(out / "seed-0" / "best.json")
    g, k = run["result_generation"], run["result_index"]
    for name, got in run["worlds"].items():
        for key, blind in (("sighted", False), ("blind", True)):
            rate = evaluate_trials(chrom.segments[None], name, cfg.episode, 0, g, [k], trials=2,
                                   first_trial=FRESH_TRIAL, blind=blind,
                                   backend=get_backend("engine")).lap_rate[0]
            assert got[key] == LapCount.from_rate(rate, 2).to_dict(), (name, key)
        n = int(got["sighted"]["rate"] >= 0.7)
        assert summary["generalisation"][name] == {"runs_lapping": n, "runs": 1,
                                                   "ci95": [round(x, 4) for x in wilson(n, 1)]}
        assert any(line.startswith(f"champions lapping ≥ 70% of 2 fresh trials in {name}, sighted: "
                                   f"{n} of 1") for line in lines)
    header = next(line for line in lines if line.startswith("| seed |"))
    assert "| in octagon, sighted | in square, sighted | in elbow, sighted |" in header
    row = next(line for line in lines if line.startswith("| 0 |"))
    assert len(row.split("|")) == len(header.split("|"))
    assert reproduce._cell(run["worlds"]["elbow"]["sighted"]) in row
    # run again: the finished folder is summarised as it is, with the same figures
    assert reproduce.main(["--out", str(out), "--seeds", "0", "--fresh", "2", *TINY]) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["per_run"][0]
    assert again["wall_s"] is None
    assert {k: v for k, v in again.items() if k != "wall_s"} == {k: v for k, v in run.items() if k != "wall_s"}


def test_at_summarises_a_longer_run_as_the_shorter_run(tmp_path, capsys):
    """--at G on a run of 6 generations gives the figures of a run of G generations, for a
    G whose last generation chose a champion in the longer run too (a multiple of 5)."""
    def summary(out, argv):
        assert reproduce.main(["--out", str(out), "--seeds", "0", "--fresh", "2", *argv]) == 0
        run, = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["per_run"]
        return {k: v for k, v in run.items() if k not in ("wall_s", "evaluation_s")}
    tiny = TINY[:-4]
    six, five = ([*tiny, "--generations", str(g), "--max-samples", "40"] for g in (6, 5))
    longer = summary(tmp_path / "six", six)
    assert len(longer["line"]) == 6
    assert summary(tmp_path / "six", ["--at", "5", *six]) == summary(tmp_path / "five", five)
    assert reproduce.main(["--out", str(tmp_path / "six"), "--seeds", "0", "--at", "7"]) == 2
    err = capsys.readouterr().err
    assert "--at 7: " in err and "ran 6 generations" in err
    assert reproduce.main(["--out", str(tmp_path / "six"), "--seeds", "0", "--at", "3"]) == 2
    assert "--at 3: a run chooses its champion at every 5th generation" in capsys.readouterr().err


@pytest.mark.parametrize("sighted, blind, meets", [((70, 100), (10, 100), True), ((69, 100), (0, 100), False),
                                                   ((100, 100), (11, 100), False), ((7, 10), (1, 10), True)])
def test_the_per_run_target(sighted, blind, meets):
    assert reproduce.meets_target(LapCount(*sighted), LapCount(*blind)) is meets


def test_the_default_check_rests_on_100_trials():
    assert reproduce.FRESH_TRIALS == 100


def test_worlds_can_be_none_and_a_chosen_list_is_summarised_in_its_order(tmp_path, capsys):
    out = tmp_path / "runs"
    assert reproduce.main(["--out", str(out), "--seeds", "0", "--fresh", "1", "--worlds", "", *TINY]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["worlds"] == [] and summary["per_run"][0]["worlds"] == {} and summary["generalisation"] == {}
    assert reproduce.main(["--out", str(out), "--seeds", "0", "--fresh", "1", "--worlds", "elbow, baffles"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    run, = json.loads(lines[-1])["per_run"]
    assert list(run["worlds"]) == ["elbow", "baffles"]
    # the run's own world on the same fresh trials: the run's own sensing check
    assert run["worlds"]["baffles"] == {"sighted": run["sighted"], "blind": run["blind"]}


def test_parse_worlds():
    assert [w.name for w in reproduce.parse_worlds("square , elbow")] == ["square", "elbow"]
    assert reproduce.parse_worlds(" ") == []
    assert reproduce.WORLDS == ("octagon", "square", "elbow")
