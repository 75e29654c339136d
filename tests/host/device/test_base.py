"""The robot loop on every device: the same chromosome, seed and world give the same
trajectory, wheel commands and fitness on the emulator, the gateware simulation and the
Verilated Verilog, with a channel's neurons counted by their firing (``neuron_activity``
"fired") and by their signed input ("input", the robot's default)."""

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

#: the compiled engine, the CoDi back end of these evaluations
ENGINE = DeviceBackend("engine")


@pytest.fixture(scope="module")
def population():
    cfg = BrainInterface(IFACE).config
    return random_chromosomes(cfg, 40, np.random.default_rng(0), seed_probability=0.15)


@pytest.fixture(scope="module")
def emulator_runs(population):
    return evaluate(population, None, range(40), PARAMS, backend=ENGINE)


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
    want = evaluate(population[pick], None, seeds, PARAMS, trace_robot=0, backend=ENGINE)
    got = evaluate(population[pick], None, seeds, PARAMS, backend=DeviceBackend("verilator"), trace_robot=0)
    _same(want, got)
    assert want.samples.sum() >= 300           # a few hundred control steps compared


def test_gateware_simulation_gives_the_emulator_run(population, emulator_runs):
    # the slowest back end: one robot that moves and stops (crash) early
    moved = _movers(emulator_runs, 40)
    i = min(moved, key=lambda k: emulator_runs.samples[k] if emulator_runs.samples[k] >= 40 else 10 ** 9)
    want = evaluate(population[[i]], None, [i], PARAMS, trace_robot=0, backend=ENGINE)
    got = evaluate(population[[i]], None, [i], PARAMS, backend=DeviceBackend("sim", lanes=5), trace_robot=0)
    _same(want, got)
    assert want.samples[0] >= 40


# the robot's default: a channel's neurons count their signed input (neuron_activity "input")
IFACE_INPUT = InterfaceParams(size=(5, 5, 5), region_sizes=(1, 2, 3), burst_steps=8,
                              neuron_activity="input")
INPUT_PARAMS = EpisodeParams(interface=IFACE_INPUT, max_samples=20)


@pytest.fixture(scope="module")
def input_robot(population):
    """A robot whose run under the input rule is the golden model's (the emulator device),
    and differs from its run under the firing rule: its channel sums go negative."""
    emu = DeviceBackend("emulator")
    fired_params = EpisodeParams(interface=IFACE, max_samples=20)
    for i in range(len(population)):
        want = evaluate(population[[i]], None, [i], INPUT_PARAMS, backend=emu, trace_robot=0)
        fired = evaluate(population[[i]], None, [i], fired_params, backend=emu, trace_robot=0)
        cs, fs = want.trace.channel_sums, fired.trace.channel_sums
        if (want.samples[0] == 20 and cs.min() <= -4 and cs.shape == fs.shape
                and not np.array_equal(cs, fs)):
            return i, want
    pytest.fail("no robot of the population has negative channel sums under the input rule")


@pytest.mark.parametrize("device", ["sim", "verilator"])
def test_the_input_rule_robot_run_is_the_emulators(population, input_robot, device):
    i, want = input_robot
    backend = DeviceBackend("sim", lanes=5) if device == "sim" else DeviceBackend("verilator")
    got = evaluate(population[[i]], None, [i], INPUT_PARAMS, backend=backend, trace_robot=0)
    _same(want, got)
    assert want.trace.channel_sums.min() < 0


def test_default_lanes():
    from machine import MachineConfig
    assert [default_lanes(MachineConfig((x, 2, 2))) for x in (8, 6, 5, 12)] == [4, 2, 1, 4]
