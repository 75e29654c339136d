"""A seeded evolution writes the same run folder on the compiled engine (the default) as on
the numpy golden model; with the other tests of test_experiment.py (workers, Dask, resume on
the default device) that makes the run independent of engine, workers and cluster."""

from host.commands.cli import main as cbm

SMALL = ["--generations", "3", "--population", "6", "--max-samples", "120", "--seed", "5",
         "--workers", "1", "--no-progress"]
RESULT_FILES = ["config.json", "stats.jsonl", "checkpoint.npz", "best.json", "trace.json",
                "best/gen_0000.json", "best/gen_0001.json", "best/gen_0002.json",
                "champions/gen_0000.json", "champions/gen_0002.json", "fitness.png", "trajectory.png", "activations.png", "module.png"]


def test_engine_and_golden_model_write_the_same_run(tmp_path):
    for device in ("engine", "emulator"):
        assert cbm(["evolve", *SMALL, "--out", str(tmp_path / device), "--device", device]) == 0
    for f in RESULT_FILES:
        assert (tmp_path / "engine" / f).read_bytes() == (tmp_path / "emulator" / f).read_bytes(), f
