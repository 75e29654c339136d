"""Brains the robot can drive, for the tests of evolution in place (and the examples made
from them: ``examples/brains/robot-one.json`` and ``robot-reflex.json``, which a test checks
are these functions' output).

- ``one_module``: today's controller as a brain (``interface_brain``), its module ``m`` with
  a random chromosome.
- ``reflex``: the same module ``m`` beside a fixed 4x4x4 cho-song module ``reflex`` that
  both feeds ``m`` and is fed by it: ``reflex`` takes the robot inputs ``west_0``,
  ``east_0`` (which also feed ``m``) and ``east_2`` (which no longer does) and ``m``'s
  ``left`` channel, and its ``left`` channel drives ``m``'s ``east_2`` cells in place of the
  robot input (spikes of the interface's drive); the outputs are ``m``'s ``left`` and
  ``right`` (the motors) and ``reflex``'s ``left`` (a probe).
"""

import numpy as np

from machine import machine_config, random_chromosomes
from machine.brain import Brain, BrainModule, Connection, DriveMode, ExternalInput, ExternalOutput
from host.robot.brain_controller import interface_brain
from host.robot.interface import BrainInterface, InterfaceParams

#: the chromosome seeds of the examples' modules
M_SEED, REFLEX_SEED = 0, 9


def module_segments(params=None, seed=M_SEED):
    cfg = BrainInterface(params or InterfaceParams()).config
    return random_chromosomes(cfg, 1, seed)[0]


def one_module(params=None, seed=M_SEED):
    params = params or InterfaceParams()
    b = interface_brain(params, module_segments(params, seed))
    return Brain(b.modules, b.connections, b.inputs, b.outputs, b.steps,
                 "today's robot controller as a one-module brain (module m evolves in place)")


def reflex(params=None, seed=M_SEED):
    params = params or InterfaceParams()
    base = interface_brain(params, module_segments(params, seed))
    m = base.modules[0]
    rcfg = machine_config((4, 4, 4), "cho-song")
    r = BrainModule("reflex", rcfg, random_chromosomes(rcfg, 1, REFLEX_SEED)[0])
    names = [i.name for i in base.inputs]
    inputs = list(base.inputs)
    k = names.index("east_2")
    taken = inputs[k].targets                            # m's east_2 cells: fed by reflex instead
    inputs[k] = ExternalInput("east_2", ((1, 3),))
    for name, cell in (("west_0", 0), ("east_0", 1)):
        j = names.index(name)
        inputs[j] = ExternalInput(name, inputs[j].targets + ((1, cell),))
    left = rcfg.channel_names.index("left")
    conns = [Connection(1, left, 0, i, DriveMode.SPIKE, params.drive) for _, i in taken]
    conns.append(Connection(0, m.config.channel_names.index("left"), 1, 2, DriveMode.SPIKE, 1))
    outputs = list(base.outputs) + [ExternalOutput("reflex", 1, left)]
    return Brain([m, r], conns, inputs, outputs, base.steps,
                 "module m (evolved in place) beside a fixed module reflex that feeds it and "
                 "is fed by it")


def with_module(brain, name, segments):
    """``brain`` with module ``name``'s chromosome replaced (inline)."""
    mods = [BrainModule(x.name, x.config, np.asarray(segments)) if x.name == name else x
            for x in brain.modules]
    return Brain(mods, brain.connections, brain.inputs, brain.outputs, brain.steps,
                 brain.description)
