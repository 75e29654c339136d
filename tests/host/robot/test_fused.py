"""Whole samples in one compiled call (``host.robot.fused``, through
``RobotBatch.run_samples``) against the sample-by-sample loop on the golden model and the
reference robot kernels."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from machine import random_chromosomes
from machine.errors import InputError
from host.device import DeviceBackend
from host.robot.episode import EpisodeParams, evaluate
from host.robot.fitness import ClockwiseProgress
from host.robot.interface import BrainInterface, InterfaceParams
from host.robot.khepera import RobotBatch, RobotParams
from host.robot.trials import TrialParams, start_pose
from host.robot.world import load_world

#: the compiled engine, the CoDi back end of these evaluations
ENGINE = DeviceBackend("engine")


@pytest.fixture(scope="module")
def population():
    """Ten random chromosomes: seven whose robots crash at different samples within 230
    (picked by a quick run on the engine), then three that do not."""
    cfg = BrainInterface().config
    pool = random_chromosomes(cfg, 400, np.random.default_rng(21))
    world = load_world("baffles")
    r = evaluate(pool, world, range(400), EpisodeParams(max_samples=230), poses=_poses(world, 400), backend=ENGINE)
    crash = [int(i) for i in np.flatnonzero(r.samples < 230)]
    crash = sorted(crash, key=lambda i: r.samples[i])[::max(1, len(crash) // 7)][:7]
    stay = [int(i) for i in np.flatnonzero(r.samples == 230)][:3]
    assert len(crash) == 7 and len(stay) == 3
    return pool[crash + stay]


@pytest.fixture
def calls(monkeypatch):
    """Counts the compiled multi-sample calls (so a test knows the fused path ran)."""
    log = []
    real = RobotBatch.run_samples

    def counted(*a, **k):
        n, done = real(*a, **k)
        log.append(n)
        return n, done
    monkeypatch.setattr(RobotBatch, "run_samples", counted)
    return log


def _poses(world, n):
    return [start_pose(world, TrialParams(), 3, 0, i, 0) for i in range(n)]


def _reference(params):
    return dataclasses.replace(params, robot=dataclasses.replace(params.robot, caster="numpy"))


FIELDS = ("fitness", "lap", "crashed", "samples", "final_pose", "growth_ticks", "growth_stable",
          "neurons")


def _same(a, b):
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("blind", [False, True])
def test_the_engine_runs_samples_in_blocks_with_the_golden_models_results(population, calls, blind):
    world = load_world("baffles")
    params = EpisodeParams(max_samples=230)               # not a whole number of noise blocks
    poses = _poses(world, len(population))
    seeds = range(len(population))
    got = evaluate(population, world, seeds, params, DeviceBackend("engine"), poses=poses, blind=blind)
    assert calls and sum(calls) == got.samples.max() and max(calls) > 1
    ref = evaluate(population, world, seeds, _reference(params), DeviceBackend("emulator"),
                   poses=poses, blind=blind)
    _same(got, ref)
    # robots left the batch at different samples, some within a noise block
    assert len(set(got.samples.tolist())) > 2 and (got.samples % 64 != 0).any()


def test_without_noise_one_call_runs_to_the_first_robot_done(population, calls):
    quiet = RobotParams(sensor_noise=False, motor_noise=False)
    params = EpisodeParams(robot=quiet, max_samples=150)
    seeds = range(len(population))
    got = evaluate(population, "octagon", seeds, params, DeviceBackend("engine"))
    ref = evaluate(population, "octagon", seeds, _reference(params), DeviceBackend("emulator"))
    _same(got, ref)
    assert calls[0] == got.samples.min()


def test_tracing_a_robot_takes_the_sample_by_sample_path_with_the_same_results(population, calls):
    params = EpisodeParams(max_samples=90)
    a = evaluate(population, None, range(10), params, DeviceBackend("engine"), trace_robot=2)
    assert calls == []
    b = evaluate(population, None, range(10), params, DeviceBackend("engine"))
    assert calls
    _same(a, b)


def test_the_device_accounts_for_every_burst_as_signal_and_read_outputs(population):
    iface = BrainInterface(InterfaceParams())
    world = load_world("baffles")
    steps = iface.params.burst_steps

    def setup():
        modules = DeviceBackend("engine").grow(iface.config, population)
        robots = RobotBatch(world, range(len(population)), RobotParams(), poses=_poses(world, len(population)))
        return modules, robots, ClockwiseProgress(world.centre, robots.x, robots.y)

    m1, r1, p1 = setup()
    n, done = r1.run_samples(m1, m1.burst_parts(), iface, p1, steps, 20)
    m2, r2, p2 = setup()
    for _ in range(n):
        _, drives, _ = r2.sense_drives(iface)
        sums = m2.burst(drives, steps)
        _, done2 = r2.move_by_sums(sums, iface, p2)
    assert n > 0 and np.array_equal(done, done2)
    assert np.array_equal(r1.poses, r2.poses) and r1.steps == r2.steps == n
    d1, d2 = m1.device, m2.device
    assert np.array_equal(d1.read_outputs(), d2.read_outputs())
    assert np.array_equal(d1.status().cycles, d2.status().cycles)
    assert np.array_equal(d1.read_phenotype(), d2.read_phenotype())
    # and the next burst continues from the same state
    _, drives, _ = r2.sense_drives(iface)
    assert np.array_equal(m1.burst(drives, steps), m2.burst(drives, steps))


def test_a_too_fast_robot_is_refused_on_the_fused_path_too(population, calls):
    params = EpisodeParams(robot=RobotParams(speed_unit=200.0), max_samples=50)
    with pytest.raises(InputError, match="radius"):
        evaluate(population, None, range(10), params, DeviceBackend("engine"))


def test_run_samples_refuses_a_device_without_a_compiled_burst(population):
    iface = BrainInterface(InterfaceParams())
    world = load_world("baffles")
    modules = DeviceBackend("emulator").grow(iface.config, population[:2])
    robots = RobotBatch(world, [0, 1])
    with pytest.raises(InputError, match="engine device"):
        robots.run_samples(modules, modules.burst_parts(), iface,
                           ClockwiseProgress(world.centre, robots.x, robots.y), 16, 5)


_CACHE_SCRIPT = r"""
import numpy as np
from machine import random_chromosomes
from host.device import DeviceBackend
from host.robot.episode import EpisodeParams, evaluate
from host.robot.interface import BrainInterface
segs = random_chromosomes(BrainInterface().config, 2, np.random.default_rng(1))
r = evaluate(segs, None, [1, 2], EpisodeParams(max_samples=20), DeviceBackend("engine"))
print(int(r.samples.sum()))
"""


def test_the_sample_loop_is_loaded_from_the_disk_cache_by_the_next_process(tmp_path):
    """The loop closes over plain numbers, not over a compiled function (whose pickle
    carries a per-process id): a second process finds it and writes nothing new."""
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "c"),
               PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("NUMBA_DISABLE_JIT", None)

    def run():
        p = subprocess.run([sys.executable, "-c", _CACHE_SCRIPT], cwd=root, env=env,
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-3000:]
        return p.stdout.strip()

    def files():
        return sorted(os.path.relpath(os.path.join(r, f), tmp_path)
                      for r, _, fs in os.walk(tmp_path) for f in fs)
    first = run()
    cached = files()
    assert any("sample_loop" in f and f.endswith(".nbc") for f in cached)
    assert run() == first and files() == cached
