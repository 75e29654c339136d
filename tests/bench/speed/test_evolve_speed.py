"""bench/speed/evolve_speed.py's breakdown: every part it times exists, and a tiny
experiment's parts add up (the figures themselves are the benchmark's, not asserted)."""

import importlib
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", ".."))

from bench.speed import evolve_speed  # noqa: E402
from host.evolution.experiment import EvolutionConfig  # noqa: E402
from host.evolution.ga import GAParams  # noqa: E402
from host.robot.episode import EpisodeParams  # noqa: E402


def _resolve(module, name):
    owner = importlib.import_module(module)
    for part in name.split("."):
        owner = getattr(owner, part)
    return owner


def test_every_timed_part_names_a_function_that_exists():
    for label, module, name in evolve_speed._PARTS:
        assert callable(_resolve(module, name)), (label, module, name)


def test_a_tiny_breakdown_times_each_part_and_puts_everything_back():
    before = {(m, n): _resolve(m, n) for _, m, n in evolve_speed._PARTS}
    cfg = EvolutionConfig(EpisodeParams(max_samples=30), GAParams(population=4), "baffles", 1, 0)
    total, parts, split, samples = evolve_speed._breakdown(cfg, 1)
    assert {"growth", "module setup", "sample loop"} <= set(parts)
    assert all(v >= 0 for v in parts.values()) and sum(parts.values()) <= total
    assert set(split) == {"sensing", "burst", "motion"} and split["burst"] > 0
    assert samples > 0
    assert {(m, n): _resolve(m, n) for _, m, n in evolve_speed._PARTS} == before
