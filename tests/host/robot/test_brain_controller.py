"""The robot driven by a brain (``host.robot.brain_controller``): the one-module brain is
today's controller, a brain of several modules runs as the golden model's run mode, and
every brain the robot cannot drive is refused in one line."""

import dataclasses

import numpy as np
import pytest

import emulator.brain as golden
from machine import random_chromosomes
from machine.brain import Brain, BrainModule, ExternalInput
from machine.brain_state import brain_digest
from machine.config import NeuronActivity
from machine.errors import ConfigError
from host.device import DeviceBackend
from host.robot.brain_controller import (MOTOR_OUTPUTS, BrainBackend, BrainSite, interface_brain,
                                         robot_inputs)
from host.robot.interface import BrainInterface, InterfaceParams
from repo_paths import BRAINS
from robot_brains import one_module, reflex, with_module

PARAMS = InterfaceParams()
CFG = BrainInterface(PARAMS).config


def _sensor_values(rng, T, B):
    """IR values that cross both thresholds (far, middle and near readings)."""
    return rng.choice([0, 100, 400, 700, 1023], size=(T, B, 8))


def test_the_robot_inputs_are_named_after_face_and_square():
    names = [n for n, _, _ in robot_inputs(PARAMS)]
    assert names == [f"{f}_{r}" for f in ("west", "north", "south", "east") for r in range(3)]
    b = interface_brain(PARAMS, random_chromosomes(CFG, 1, 0)[0])
    assert b.input_names == tuple(names) and b.output_names == MOTOR_OUTPUTS
    iface = BrainInterface(PARAMS)
    # every input cell is fed by its own sensor's square, each exactly once
    fed = {i: inp.name for inp in b.inputs for _, i in inp.targets}
    assert sorted(fed) == list(range(CFG.n_inputs))
    for j, name in fed.items():
        face, r = name.rsplit("_", 1)
        assert PARAMS.faces[iface.input_sensor[j]] == face and iface.input_ring[j] == int(r)


def test_a_one_module_brain_gives_the_controllers_bursts():
    """Growth, channel sums and retirements: the brain back end against the engine device."""
    rng = np.random.default_rng(1)
    segs = random_chromosomes(CFG, 3, 4)
    site = BrainSite(interface_brain(PARAMS, segs[0]), "m")
    plain = DeviceBackend("engine").grow(CFG, segs)
    brain = BrainBackend(site, PARAMS).grow(CFG, segs)
    for k in ("ticks", "stable", "neurons"):
        assert np.array_equal(getattr(plain, k), getattr(brain, k))
    assert brain.phenotype == plain.phenotype
    iface = BrainInterface(PARAMS)
    moved = 0
    for t, values in enumerate(_sensor_values(rng, 24, 3)):
        if t == 12:                                       # robot 1 retires
            plain, brain, values = plain.select([0, 2]), brain.select([0, 2]), values[[0, 2]]
        elif t > 12:
            values = values[[0, 2]]
        drives, _ = iface.drives(values)
        a, b = plain.burst(drives, PARAMS.burst_steps), brain.burst(drives, PARAMS.burst_steps)
        assert np.array_equal(a, b), t
        moved += int(np.abs(a).sum())
    assert moved > 0                                      # the modules did something


def test_a_brain_of_two_modules_runs_as_the_golden_model_for_every_robot():
    """The reflex brain, its module m a different chromosome in each robot: the motors of
    every brain step against ``emulator.brain`` stepping each robot's brain on its own,
    its external inputs computed here from the sensor levels."""
    rng = np.random.default_rng(2)
    base = reflex()
    segs = random_chromosomes(CFG, 3, 5)
    site = BrainSite(base, "m")
    mods = BrainBackend(site, PARAMS).grow(CFG, segs)
    refs = [golden.BrainState(with_module(base, "m", s)) for s in segs]
    assert np.array_equal(mods.ticks, [r.growth[0].ticks[0] for r in refs])
    iface = BrainInterface(PARAMS)
    live = [0, 1, 2]
    outs = {n: k for k, n in enumerate(base.output_names)}
    differs = 0
    for t, values in enumerate(_sensor_values(rng, 10, 3)):
        if t == 5:
            mods, live = mods.select(np.array([True, False, True])), [0, 2]
        values = values[live]
        drives, scaled = iface.drives(values)
        got = mods.burst(drives, PARAMS.burst_steps)
        levels = iface.levels(scaled)
        for row, b in enumerate(live):
            ext = np.array([PARAMS.drive if levels[row, k] >= r else 0
                            for _, k, r in robot_inputs(PARAMS)])
            flat = refs[b].step(ext)
            want = flat[base.output_channels][[outs["left"], outs["right"]]]
            assert np.array_equal(got[row], want), (t, b)
            differs += int(flat[base.output_channels][outs["reflex"]] > 0)
    assert differs > 0                                    # the fixed module fired


def test_the_example_brains_are_the_support_functions_output():
    assert Brain.load(BRAINS / "robot-one.json") == one_module()
    assert Brain.load(BRAINS / "robot-reflex.json") == reflex()
    for name in ("robot-one.json", "robot-reflex.json"):
        BrainSite(Brain.load(BRAINS / name), "m").check(PARAMS)


def test_the_site_round_trips_through_its_json_form():
    site = BrainSite(reflex(), "m")
    d = site.to_dict()
    assert d["digest"] == brain_digest(site.brain) and d["module"] == "m"
    assert BrainSite.from_dict(d) == site
    with pytest.raises(ConfigError, match="^brain: the brain's digest is not the recorded one"):
        BrainSite.from_dict({**d, "digest": "0" * 64})
    with pytest.raises(ConfigError, match="^brain must hold exactly module, digest and brain$"):
        BrainSite.from_dict({"module": "m", "brain": d["brain"]})
    with pytest.raises(ConfigError, match="^--module x: the brain has no such module"):
        BrainSite.from_dict({**d, "module": "x"})


def _without_input(brain, name):
    return Brain(brain.modules, brain.connections, [i for i in brain.inputs if i.name != name],
                 brain.outputs, brain.steps)


def _refused(site, params, message):
    with pytest.raises(ConfigError) as e:
        site.check(params)
    assert str(e.value) == message


def test_a_brain_the_robot_cannot_drive_is_refused_in_one_line():
    with pytest.raises(ConfigError, match=r"^--module hub: the brain has no such module \(its "
                                          r"modules: m, reflex\)$"):
        BrainSite(reflex(), "hub")
    site = BrainSite(one_module(), "m")
    r = dataclasses.replace
    _refused(site, r(PARAMS, size=(6, 6, 6)), "module m has size 8x8x8, the evolution 6x6x6: "
             "leave --size out (a brain run takes it from the module)")
    _refused(site, r(PARAMS, preset="codi-1bit"), "module m has preset cho-song, the evolution "
             "codi-1bit: leave --preset out (a brain run takes it from the module)")
    _refused(site, r(PARAMS, neuron_activity=NeuronActivity.FIRED), "module m has neuron_activity "
             "input, the evolution fired: leave --neuron-activity out (a brain run takes it from "
             "the module)")
    _refused(site, r(PARAMS, max_growth_ticks=100), f"module m has max_growth_ticks "
             f"{PARAMS.max_growth_ticks}, the evolution 100: leave max_growth_ticks out (a brain "
             f"run takes it from the module)")
    _refused(site, r(PARAMS, burst_steps=8), "the brain runs 16 signaling steps a brain step, not "
             "--burst-steps 8: a robot sample is one brain step; leave --burst-steps out")
    wanted = ", ".join(n for n, _, _ in robot_inputs(PARAMS))
    _refused(BrainSite(_without_input(one_module(), "north_1"), "m"), PARAMS,
             f"the brain lacks the robot's external input 'north_1' (the robot feeds {wanted})")
    b = one_module()
    extra = Brain(b.modules, (), list(b.inputs[:-1]) + [ExternalInput("lamp", b.inputs[-1].targets)],
                  b.outputs, b.steps)
    _refused(BrainSite(extra, "m"), PARAMS, "the brain lacks the robot's external input 'east_2' "
             f"(the robot feeds {wanted})")
    extra = Brain([b.modules[0], BrainModule("x", b.modules[0].config, b.modules[0].segments)], (),
                  list(b.inputs) + [ExternalInput("lamp", ((1, 0),))], b.outputs, b.steps)
    _refused(BrainSite(extra, "m"), PARAMS, "the brain's external input 'lamp' is not one the "
             f"robot feeds ({wanted})")
    no_right = Brain(b.modules, (), b.inputs, b.outputs[:1], b.steps)
    _refused(BrainSite(no_right, "m"), PARAMS, "the brain lacks the external output 'right' (the "
             "robot's motors are the outputs left and right)")
    strong = r(PARAMS, drive=2)
    weak = BrainSite(interface_brain(PARAMS, b.modules[0].segments), "m")   # drive_max 1
    _refused(weak, strong, "external input 'west_0' feeds a module whose drive_max is 1, below "
             "the interface's drive 2")
