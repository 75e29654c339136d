"""A brain on the golden model: each module grown and signaled on its own, plainly.

The reference for ``engine.brain`` (which batches modules of one configuration): one
``emulator.grow`` and one ``emulator.SignalState`` per module, and each brain step's drives
computed by walking the connections one by one (``machine.brain`` states the semantics).
"""

import numpy as np

from machine.brain import Brain, BrainTrace, DriveMode

from .growth import grow
from .signaling import SignalState

__all__ = ["BrainState", "run_brain"]


def connection_drive(connection, value, drive_max):
    """The drive a connection gives its input cell from its source channel's value over
    the previous brain step."""
    if connection.mode is DriveMode.SPIKE:
        return connection.level if value > 0 else 0
    return min(max(int(value), 0), drive_max)


class BrainState:
    """A brain's modules, grown, and their channel values of the last brain step.

    ``growth``: each module's ``GrowthResult`` to start from (``machine.brain_state``), instead
    of growing them."""

    def __init__(self, brain: Brain, growth=None):
        self.brain = brain
        self.growth = []
        self.modules = []
        for k, m in enumerate(brain.modules):
            res = grow(m.config, m.segments[None]) if growth is None else growth[k]
            self.growth.append(res)
            self.modules.append(SignalState(m.config, res.phenotype, m.segments[None]))
        # every module's channel values in the previous brain step (0 before the first)
        self.values = [np.zeros(m.config.n_channels, np.int64) for m in brain.modules]
        self.brain_steps = 0

    def step(self, external):
        """One brain step with the external inputs' drives ``external`` ``(n_inputs,)``
        (already checked: ``Brain.check_inputs``); returns every channel's value in this
        step, flat in module order ``(n_channels_total,)``."""
        brain = self.brain
        drives = [np.zeros(m.config.n_inputs, np.int64) for m in brain.modules]
        for c in brain.connections:
            value = self.values[c.source][c.channel]
            drives[c.target][c.input] = connection_drive(c, value, brain.modules[c.target].config.drive_max)
        for k, inp in enumerate(brain.inputs):
            for m, i in inp.targets:
                drives[m][i] = external[k]
        self.values = [st.burst(d[None], brain.steps)[0] for st, d in zip(self.modules, drives)]
        self.brain_steps += 1
        return np.concatenate(self.values) if self.values else np.zeros(0, np.int64)

    def phenotypes(self):
        """Every module's current state, one ``Phenotype`` (of one module) each."""
        return [st.phenotype() for st in self.modules]


def run_brain(brain: Brain, inputs=None, n_steps=1, channels=False, progress=None, state=None):
    """Run ``n_steps`` brain steps (``inputs``: see ``Brain.check_inputs``); a
    ``BrainTrace``.  ``progress(done)`` is called after each brain step; ``state`` continues
    a ``BrainState`` (a new one by default)."""
    ext = brain.check_inputs(inputs, n_steps)
    state = BrainState(brain) if state is None else state
    flat = np.zeros((ext.shape[0], brain.n_channels_total), np.int64)
    for t in range(ext.shape[0]):
        flat[t] = state.step(ext[t])
        if progress is not None:
            progress(t + 1)
    return BrainTrace.of(brain, flat, channels)
