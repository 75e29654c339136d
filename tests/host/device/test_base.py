"""The robot loop on every device: the same chromosome, seed and world give the same
trajectory, wheel commands and fitness on the emulator, the gateware simulation and the
Verilated Verilog."""

import numpy as np
import pytest

from machine import random_chromosomes
from host.robot.interface import InterfaceParams, BrainInterface
from host.device import DeviceBackend
from machine import default_lanes
from host.robot.episode import EpisodeParams, evaluate

# a 5x5x5 box with the paper's layout scaled down (input squares 1, 2, 3 on each side face)
IFACE = InterfaceParams(size=(5, 5, 5), region_sizes=(1, 2, 3), burst_steps=8, neuron_activity="fired")
PARAMS = EpisodeParams(interface=IFACE, max_samples=300)


@pytest.fixture(scope="module")
def population():
    cfg = BrainInterface(IFACE).config
    return random_chromosomes(cfg, 40, np.random.default_rng(0), seed_probability=0.15)


@pytest.fixture(scope="module")
def emulator_runs(population):
    return evaluate(population, None, range(40), PARAMS)


def _movers(runs, n):
    moved = np.hypot(runs.final_pose[:, 0] - 500, runs.final_pose[:, 1] - 150) > 20
    return [int(i) for i in np.flatnonzero(moved)][:n]


def _same(a, b):
    assert np.array_equal(a.fitness, b.fitness)
    assert np.array_equal(a.samples, b.samples) and np.array_equal(a.crashed, b.crashed)
    assert np.array_equal(a.growth_ticks, b.growth_ticks)
    ta, tb = a.trace, b.trace
    assert np.array_equal(ta.poses, tb.poses)
    assert np.array_equal(ta.motors, tb.motors) and np.array_equal(ta.channel_sums, tb.channel_sums)


def test_verilator_gives_the_emulator_run(population, emulator_runs):
    pick = _movers(emulator_runs, 3)
    assert len(pick) == 3
    seeds = pick
    want = evaluate(population[pick], None, seeds, PARAMS, trace_robot=0)
    got = evaluate(population[pick], None, seeds, PARAMS, backend=DeviceBackend("verilator"), trace_robot=0)
    _same(want, got)
    assert want.samples.sum() >= 300           # a few hundred control steps compared


def test_gateware_simulation_gives_the_emulator_run(population, emulator_runs):
    # the slowest back end: one robot that moves and stops (crash) early
    moved = _movers(emulator_runs, 40)
    i = min(moved, key=lambda k: emulator_runs.samples[k] if emulator_runs.samples[k] >= 40 else 10 ** 9)
    want = evaluate(population[[i]], None, [i], PARAMS, trace_robot=0)
    got = evaluate(population[[i]], None, [i], PARAMS, backend=DeviceBackend("sim", lanes=5), trace_robot=0)
    _same(want, got)
    assert want.samples[0] >= 40


def test_default_lanes():
    from machine import MachineConfig
    assert [default_lanes(MachineConfig((x, 2, 2))) for x in (8, 6, 5, 12)] == [4, 2, 1, 4]
