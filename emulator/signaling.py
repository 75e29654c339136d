"""Batched signaling phase: bursts of K steps with drives in and channel sums out.

After growth a module's wiring is fixed, so every cell's input is a fixed linear form of
its neighbours' previous ``sig``: ``u(c) = sum_d w[c, d] * sig(nbr(c, d))`` with
``w in {-1, 0, +1}`` (the receiving cell's use of direction d times the neighbour's
emission coefficient toward c).  ``SignalState`` computes those weights once and then
runs each step as a few contiguous multiply-adds over ``(N, B)`` arrays (cells, batch):
axons and dendrites take ``clamp(u, -1, 1)`` (an axon has one non-zero weight, its parent;
for 0/1 signals the clamp is the OR), neurons, held in a compact list, integrate
``acc + u + drive`` and fire.  This is exactly ``emulator.local_rule.signal_update``
applied to every cell, which the tests check.
"""

import numpy as np

from machine.config import MachineConfig, NeuronActivity, check_drives
from machine.errors import InputError
from machine.phenotype import NEURON, AXON, DENDRITE, Phenotype
from machine.checks import check_int

__all__ = ["SignalState"]




class SignalState:
    """Signaling state of ``B`` grown modules, kept across bursts.

    ``phenotype`` gives type and gate (and the starting acc and sig: all zero after
    growth); ``segments`` the chromosomes (only the sign masks are used, by codi-1bit).
    """

    def __init__(self, config: MachineConfig, phenotype: Phenotype, segments):
        self.config = config
        preset = config.preset
        box = config.box
        typ = np.ascontiguousarray(phenotype.type.T)                     # (N, B)
        gate = np.ascontiguousarray(phenotype.gate.T).astype(np.int64)
        N, B = typ.shape
        self.n_modules = B
        seg = np.ascontiguousarray(np.atleast_2d(segments).T)
        sign = ((seg >> 7) & 0x3F).astype(np.int64)
        d6 = np.arange(6)
        g = gate[..., None]
        own = d6 == g                                                     # (N, B, 6)
        axdir = own | ((d6 == (g ^ 1)) if preset.dual_axon else False)
        t = typ[..., None]
        # how the receiving cell uses its input from direction d
        if preset.sign_mask:
            weight = np.where((sign[..., None] >> d6) & 1, 1, -1)
        else:
            weight = 1
        recv = np.where(t == AXON, own, 0) + np.where(t == DENDRITE, ~own, 0) \
            + np.where(t == NEURON, np.where(axdir, 0, weight), 0)
        # coefficient of a cell's sig in what it emits toward direction e
        emit = np.where(t == AXON, 1, 0) + np.where(t == DENDRITE, own, 0) \
            + np.where(t == NEURON, own.astype(np.int64) - ((d6 == (g ^ 1)) & preset.dual_axon), 0)
        outside = box.outside_mask()
        terms = box.shift_terms()
        pad = max(abs(delta) for _, delta, _ in terms)
        emit_pad = np.zeros((N + 2 * pad, B, 6), np.int64)
        emit_pad[pad:pad + N] = emit
        self._pad = pad
        self._buf = np.zeros((N + 2 * pad, B), np.int8)
        self._terms = []                      # (weights (N, B) int8, row shift)
        for d, delta, mask in terms:
            nb_emit = emit_pad[pad + delta:pad + delta + N, :, d ^ 1]
            w = recv[:, :, d] * nb_emit
            if mask is None:
                w = w * (((outside >> d) & 1) == 0)[:, None]
            else:
                w = w * mask[:, None]
            if w.any():
                self._terms.append((np.ascontiguousarray(w.astype(np.int8)), delta))
        self._bind()
        # neurons, compact
        flat_neuron = np.flatnonzero(typ.ravel() == NEURON)
        self._nidx = flat_neuron
        self._acc = np.ascontiguousarray(phenotype.acc.T).ravel()[flat_neuron].astype(np.int16)
        self._mid[...] = np.ascontiguousarray(phenotype.sig.T)
        # which input (if any) each neuron is
        cell_of = flat_neuron // B
        self._n_module = flat_neuron % B
        inp_of_cell = np.full(N, -1, np.int64)
        inp_of_cell[config.input_indices] = np.arange(config.n_inputs)
        self._n_input = inp_of_cell[cell_of]
        self._n_driven = self._n_input >= 0
        self._drive = np.zeros(flat_neuron.size, np.int16)
        # channels
        cells = sorted({c for k in range(config.n_channels) for c in config.channel_indices(k)})
        self._chan_cells = np.array(cells, np.int64)
        pos = {c: i for i, c in enumerate(cells)}
        self._chan_rows = [np.array([pos[c] for c in config.channel_indices(k)], np.int64)
                           for k in range(config.n_channels)]
        # neuron_activity "input": a channel's neurons contribute their signed input u
        self._chan_input = None
        if config.neuron_activity is NeuronActivity.INPUT and self._chan_cells.size:
            self._chan_input = np.ascontiguousarray(typ[self._chan_cells] == NEURON)   # (C, B)
        self._typ = typ
        self._gate = gate.astype(np.uint8)
        self.steps = 0

    # ------------------------------------------------------------------------------------
    def set_drives(self, drives):
        """Drives for the following steps: ``(B, n_inputs)`` integers in 0..drive_max."""
        d = check_drives(self.config, drives, self.n_modules)
        drive = np.zeros(self._nidx.size, np.int16)
        sel = self._n_driven
        drive[sel] = d[self._n_module[sel], self._n_input[sel]]
        self._drive = drive

    def step(self):
        """One signaling step of every module; returns the new ``(N, B)`` sig (a view)."""
        u, tmp = self._u, self._tmp
        if self._views:
            w, view = self._views[0]
            np.multiply(w, view, out=u)
            for w, view in self._views[1:]:
                np.multiply(w, view, out=tmp)
                u += tmp
        else:
            u[...] = 0
        p = self.config.preset
        if self._nidx.size:
            acc = self._acc + u.ravel()[self._nidx] + self._drive
            np.clip(acc, p.acc_min, p.acc_max, out=acc)
            fire = acc > p.threshold
            acc[fire | (acc < p.reset_below)] = 0
            self._acc = acc
        np.clip(u, -1, 1, out=self._mid)
        if self._nidx.size:
            self._mid.ravel()[self._nidx] = fire
        self.steps += 1
        return self._mid

    def burst(self, drives, steps):
        """Run ``steps`` steps with the given drives; returns channel sums ``(B, n_channels)``."""
        steps = check_int(steps, "burst steps", lo=0, error=InputError)
        self.set_drives(drives)
        rows = np.zeros((self._chan_cells.size, self.n_modules), np.int32)
        cells = self._chan_cells
        for _ in range(int(steps)):
            self.step()
            if self._chan_input is not None:
                rows += np.where(self._chan_input, self._u[cells], self._mid[cells])
            elif cells.size:
                rows += self._mid[cells]
        out = np.zeros((self.n_modules, self.config.n_channels), np.int64)
        for k, r in enumerate(self._chan_rows):
            out[:, k] = rows[r].sum(axis=0)
        return out

    def phenotype(self) -> Phenotype:
        """The current state of all modules (type, gate, acc, sig)."""
        N, B = self._typ.shape
        acc = np.zeros(N * B, np.int8)
        acc[self._nidx] = self._acc
        return Phenotype(np.ascontiguousarray(self._typ.T), np.ascontiguousarray(self._gate.T),
                         np.ascontiguousarray(acc.reshape(N, B).T),
                         np.ascontiguousarray(self._mid.T).astype(np.int8))

    def _bind(self):
        """Point the per-term shifted views and work arrays at the current buffer."""
        N = self._buf.shape[0] - 2 * self._pad
        pad = self._pad
        self._mid = self._buf[pad:pad + N]
        self._views = [(w, self._buf[pad + delta:pad + delta + N]) for w, delta in self._terms]
        self._u = np.empty(self._mid.shape, np.int8)
        self._tmp = np.empty(self._mid.shape, np.int8)

    def select(self, keep):
        """Keep only some modules (a boolean mask or index array over the batch)."""
        keep = np.arange(self.n_modules)[keep]
        new = object.__new__(SignalState)
        new.__dict__.update(self.__dict__)
        B = keep.size
        new.n_modules = B
        new._buf = np.ascontiguousarray(self._buf[:, keep])
        new._terms = [(np.ascontiguousarray(w[:, keep]), delta) for w, delta in self._terms]
        new._typ = np.ascontiguousarray(self._typ[:, keep])
        if self._chan_input is not None:
            new._chan_input = np.ascontiguousarray(self._chan_input[:, keep])
        new._gate = np.ascontiguousarray(self._gate[:, keep])
        new._bind()
        # neurons: renumber to the new batch (a module kept twice is copied), raster-major order
        B_old = self.n_modules
        cell = self._nidx // B_old
        by_module = np.argsort(self._n_module, kind="stable")
        counts = np.bincount(self._n_module, minlength=B_old)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        sel = np.concatenate([by_module[starts[m]:starts[m] + counts[m]] for m in keep]
                             + [np.zeros(0, np.int64)]).astype(np.int64)
        module = np.repeat(np.arange(B), counts[keep])
        flat = cell[sel] * B + module
        order = np.argsort(flat, kind="stable")
        new._nidx = flat[order]
        new._n_module = module[order]
        new._acc = self._acc[sel][order]
        new._n_input = self._n_input[sel][order]
        new._n_driven = new._n_input >= 0
        new._drive = self._drive[sel][order]
        return new
