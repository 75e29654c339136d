"""A brain on the compiled engine: modules of one configuration grown and signaled as one batch.

The same results as ``emulator.brain``, bit for bit (tested).  Modules whose configurations
are equal form a group; each group is grown (``engine.grow``) and held as one
``engine.SignalState`` of ``B`` modules (the bit-parallel state where it applies, its
module ranges on numba's threads), so a brain step is one compiled burst per group.  The
drives are gathered for every connection at once from the flat vector of the previous
step's channel values.
"""

import numpy as np

from machine.brain import Brain, BrainTrace, DriveMode, config_groups
from machine.phenotype import Phenotype
from machine.results import GrowthResult

from .growth import grow
from .bitplane import BitSignalState
from .signaling import SignalState

__all__ = ["BrainState", "run_brain", "config_groups"]


#: modules grown (and their signaling state built) at once, so that growth's work arrays
#: (a byte or more a cell) stay small beside the bit state of a big brain
GROW_CHUNK = 512


class _Group:
    """One batch: the modules of one configuration, and where their drives come from.

    Where the bit-parallel state applies (``engine.bitplane``: codi-1bit) the modules grow
    ``GROW_CHUNK`` at a time into one state on numba's threads, and growth keeps only its
    ticks: the grown phenotype is the state's type and gate (signaling never changes them)
    with acc and sig 0.  Otherwise one growth and one byte state, as before.
    """

    def __init__(self, brain, config, members, growth=None):
        self.config = config
        self.members = np.array(members, np.int64)
        if growth is None and not config.preset.dual_axon:
            parts, ticks, stable = [], [], []
            for k in range(0, len(members), GROW_CHUNK):
                segs = np.stack([brain.modules[m].segments for m in members[k:k + GROW_CHUNK]])
                res = grow(config, segs)
                parts.append(BitSignalState(config, res.phenotype, segs, parallel=True))
                ticks.append(res.ticks)
                stable.append(res.stable)
            self.state = parts[0] if len(parts) == 1 else BitSignalState.concat(parts)
            self.ticks, self.stable = np.concatenate(ticks), np.concatenate(stable)
            self._grown = None
        else:
            segs = np.stack([brain.modules[m].segments for m in members])
            if growth is None:
                res = grow(config, segs)
            else:
                parts = [growth[m] for m in members]
                res = GrowthResult(Phenotype.concat([g.phenotype for g in parts]),
                                   np.concatenate([g.ticks for g in parts]),
                                   np.concatenate([g.stable for g in parts]))
            self.ticks, self.stable, self._grown = res.ticks, res.stable, res.phenotype
            self.state = SignalState(config, res.phenotype, segs, parallel=True)
        row = {m: b for b, m in enumerate(members)}
        conns = [c for c in brain.connections if c.target in row]
        self.c_row = np.array([row[c.target] for c in conns], np.int64)
        self.c_inp = np.array([c.input for c in conns], np.int64)
        self.c_src = np.array([brain.channel_offsets[c.source] + c.channel for c in conns], np.int64)
        self.c_spike = np.array([c.mode is DriveMode.SPIKE for c in conns], bool)
        self.c_level = np.array([c.level for c in conns], np.int64)
        ext = [(k, row[m], i) for k, inp in enumerate(brain.inputs) for m, i in inp.targets if m in row]
        self.e_idx, self.e_row, self.e_inp = (np.array([e[j] for e in ext], np.int64) for j in range(3))
        C = config.n_channels
        self.out_idx = np.array([[brain.channel_offsets[m] + k for k in range(C)] for m in members],
                                np.int64).reshape(len(members), C)
        self.drives = np.zeros((len(members), config.n_inputs), np.int16)

    def growth_of(self, b):
        """Module ``b``'s ``GrowthResult`` (of one module)."""
        ph = self._grown.select([b]) if self._grown is not None else self.state.grown_phenotype([b])
        return GrowthResult(ph, self.ticks[b:b + 1].copy(), self.stable[b:b + 1].copy())

    def burst(self, values, external, steps):
        d = self.drives
        d[...] = 0
        if self.c_row.size:
            v = values[self.c_src]
            d[self.c_row, self.c_inp] = np.where(self.c_spike, np.where(v > 0, self.c_level, 0),
                                                 np.clip(v, 0, self.config.drive_max))
        if self.e_row.size:
            d[self.e_row, self.e_inp] = external[self.e_idx]
        return self.state.burst(d, steps)


class BrainState:
    """A brain's modules, grown in batches, and every channel's value of the last brain step
    (``growth``: see ``emulator.brain.BrainState``)."""

    def __init__(self, brain: Brain, growth=None):
        self.brain = brain
        self.groups = [_Group(brain, cfg, members, growth) for cfg, members in config_groups(brain)]
        self.values = np.zeros(brain.n_channels_total, np.int64)
        self.brain_steps = 0

    @property
    def growth(self):
        """Each module's ``GrowthResult`` (of one module), in module order."""
        out = [None] * len(self.brain.modules)
        for g in self.groups:
            for b, m in enumerate(g.members):
                out[m] = g.growth_of(b)
        return out

    def step(self, external):
        """One brain step (see ``emulator.brain.BrainState.step``); every channel's value,
        flat in module order."""
        new = np.zeros_like(self.values)
        for g in self.groups:
            new[g.out_idx] = g.burst(self.values, external, self.brain.steps)
        self.values = new
        self.brain_steps += 1
        return new.copy()

    def phenotypes(self):
        """Every module's current state, one ``Phenotype`` (of one module) each."""
        out = [None] * len(self.brain.modules)
        for g in self.groups:
            ph = g.state.phenotype()
            for b, m in enumerate(g.members):
                out[m] = ph.select([b])
        return out


def run_brain(brain: Brain, inputs=None, n_steps=1, channels=False, progress=None, state=None):
    """Run ``n_steps`` brain steps; a ``BrainTrace`` (see ``emulator.brain.run_brain``)."""
    ext = brain.check_inputs(inputs, n_steps)
    state = BrainState(brain) if state is None else state
    flat = np.zeros((ext.shape[0], brain.n_channels_total), np.int64)
    for t in range(ext.shape[0]):
        flat[t] = state.step(ext[t])
        if progress is not None:
            progress(t + 1)
    return BrainTrace.of(brain, flat, channels)
