"""Crash safety by construction: a run killed (SIGKILL) at any of its write points continues
to the uninterrupted run's files byte for byte (timing.jsonl aside), with ``--resume`` once
``config.json`` exists and a plain restart before, and no temporary left behind.

The kills come from ``machine.files``' fault-injection hook (``CBM_KILL_AT_WRITE_POINT``),
not from timing luck; ``tests/support/crash_points.py`` drives them in its own process."""

import json
import os
import subprocess
import sys

import pytest

from machine.files import KILL_ENV
from host.commands.cli import main as cbm

DRIVER = os.path.join(os.path.dirname(__file__), "..", "..", "support", "crash_points.py")
ARGS = ["--generations", "2", "--population", "4", "--max-samples", "60", "--seed", "1",
        "--workers", "1", "--no-progress"]


def _drive(tmp_path, points):
    env = {k: v for k, v in os.environ.items() if k != KILL_ENV}
    r = subprocess.run([sys.executable, DRIVER, str(tmp_path), points, "--", *ARGS],
                       capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _check(doc):
    assert doc["points"] >= 30                # config, checkpoints, per-generation and final files
    for n, r in doc["results"].items():
        assert r["killed"], f"point {n} was not reached"
        assert r["rc"] == 0, f"continuing after a kill at point {n} failed ({r['then']})"
        assert r["diff"] == [], f"point {n}: {r['diff']} differ from the uninterrupted run"
        assert r["stray"] == [], f"point {n}: temporaries left: {r['stray']}"
    return doc["results"]


def test_kill_between_config_and_first_checkpoint_and_at_other_write_points(tmp_path):
    # 1: config.json's temporary written; 2: config.json in place, no checkpoint yet (the run
    # that could neither resume nor restart); 11: between generation 0's statistics and its
    # checkpoint (every point: the slow test below)
    res = _check(_drive(tmp_path, "1,2,11"))
    assert res["1"]["then"] == "restart" and res["1"]["left"][0].startswith(".config.json.tmp")
    assert res["2"]["then"] == "resume" and res["2"]["left"] == ["config.json"]
    assert "stats.jsonl" in res["11"]["left"] and "champions/gen_0000.json" in res["11"]["left"]


@pytest.mark.slow
def test_kill_at_every_write_point(tmp_path):
    doc = _drive(tmp_path, "all")
    res = _check(doc)
    assert len(res) == doc["points"]


def test_the_hook_kills_a_real_cbm_process(tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, **{KILL_ENV: "2"})
    r = subprocess.run([sys.executable, "-m", "host.commands.cli", "evolve", *ARGS, "--out", str(out)],
                       env=env, capture_output=True)
    assert r.returncode == -9
    assert sorted(os.listdir(out)) == ["best", "champions", "config.json"]
    assert cbm(["evolve", "--resume", str(out), "--workers", "1", "--no-progress"]) == 0
    assert (out / "best.json").exists()


def test_resume_accepts_a_run_with_only_its_configuration(tmp_path, capsys):
    ref, out = tmp_path / "ref", tmp_path / "run"
    assert cbm(["evolve", *ARGS, "--out", str(ref)]) == 0
    out.mkdir()
    (out / "config.json").write_bytes((ref / "config.json").read_bytes())
    (out / ".checkpoint.npz.tmp999999999").write_bytes(b"torn")      # a killed writer's
    assert cbm(["evolve", "--resume", str(out), "--workers", "1", "--no-progress"]) == 0
    for f in ("checkpoint.npz", "stats.jsonl", "best.json", "trace.json", "best/gen_0001.json"):
        assert (out / f).read_bytes() == (ref / f).read_bytes(), f
    assert not (out / ".checkpoint.npz.tmp999999999").exists()


def test_a_fresh_start_over_a_killed_start_cleans_its_temporaries(tmp_path):
    out = tmp_path / "run"
    (out / "best").mkdir(parents=True)
    (out / ".config.json.tmp999999999").write_text("{")
    (out / "best" / ".gen_0000.json.tmp999999999").write_text("{")
    assert cbm(["evolve", *ARGS, "--out", str(out)]) == 0
    leftovers = [n for _, _, names in os.walk(out) for n in names if ".tmp" in n]
    assert leftovers == []
