"""Compiled signaling phase: bursts of K steps with drives in and channel sums out.

``SignalState(config, phenotype, segments, kernel="auto")`` has the same methods and
semantics as ``emulator.SignalState`` and is one of two compiled states:

- ``BitSignalState`` (``engine.bitplane``, ``kernel="bits"``): one bit a cell, 64 cells a
  word; exact where no cell ever emits -1 (no dual axon: codi-1bit) and every starting sig
  is 0 or 1, which ``"auto"`` checks;
- ``ByteSignalState`` (below, ``kernel="bytes"``): one byte a cell, every preset and every
  starting state (a phenotype written with sig -1 or -2), the reference the bit state is
  also tested against.  On construction (and on ``select``) it derives, once, every cell's
  fixed input weights exactly as the golden model does (``engine.weights``) and splits
  them into a dense part (the ``+1`` weights of one shift per direction, as ``int8``
  masks) and a sparse part (``-1`` weights, the wrap shifts); a whole burst, all its
  steps and the channel sums, is then one compiled call (``engine._kernels``).
"""

import abc

import numpy as np

# --- golden-model names (kept in one block) ---------------------------------------------
from machine import InputError, Phenotype, check_drives
from machine.config import NeuronActivity
from machine.checks import check_int
from machine.phenotype import NEURON, AXON, DENDRITE
# ------------------------------------------------------------------------------------------

from ._kernels import signal_kernel
from .weights import term_weights
from .bitplane import BitSignalState

__all__ = ["SignalState", "ByteSignalState", "BitSignalState", "KERNELS"]

#: the ``kernel`` choices of ``SignalState``
KERNELS = ("auto", "bits", "bytes")


def _check_steps(steps):
    return check_int(steps, "burst steps", lo=0, error=InputError)


class ByteSignalState:
    """Signaling state of ``B`` grown modules, kept across bursts (compiled; one byte a
    cell, every preset and every state).

    ``phenotype`` gives type and gate (and the starting acc and sig: all zero after
    growth); ``segments`` the chromosomes (only the sign masks are used, by codi-1bit).
    """

    def __init__(self, config, phenotype, segments):
        self.config = config
        typ = np.ascontiguousarray(phenotype.type.T)                     # (N, B)
        N, B = typ.shape
        seg = np.ascontiguousarray(np.atleast_2d(segments).T)
        sign = ((seg >> 7) & 0x3F).astype(np.int64) if config.preset.sign_mask else None
        sig = np.zeros((N, B), np.int8)
        sig[...] = np.ascontiguousarray(phenotype.sig.T)
        acc = np.ascontiguousarray(phenotype.acc.T).astype(np.int16)
        self._typ = typ
        self._gate = np.ascontiguousarray(phenotype.gate.T).astype(np.int64).astype(np.uint8)
        self._gate_in = np.ascontiguousarray(phenotype.gate.T).astype(np.int64)
        self._sign = sign
        self._drv = np.zeros((B, config.n_inputs), np.int16)
        self.steps = 0
        p = config.preset
        self._numbers = (int(p.threshold), int(p.reset_below), int(p.acc_min), int(p.acc_max))
        self._kernel = signal_kernel(*self._numbers)
        # which input each cell is (-1: none); channels: each distinct channel cell once,
        # then each channel's rows among them
        inp_of_cell = np.full(N, -1, np.int64)
        inp_of_cell[config.input_indices] = np.arange(config.n_inputs)
        self._inp_of_cell = inp_of_cell
        chans = [config.channel_indices(k) for k in range(config.n_channels)]
        cells = sorted({int(c) for ch in chans for c in ch})
        pos = {c: i for i, c in enumerate(cells)}
        rows = [[pos[int(c)] for c in ch] for ch in chans]
        self._chan_cells = np.array(cells, np.int64)
        self._chan_ptr = np.array([0] + [int(v) for v in np.cumsum([len(r) for r in rows])], np.int64)
        self._chan_rows = np.array([i for r in rows for i in r], np.int64)
        self._build(sig, acc)

    @property
    def n_modules(self):
        return self._typ.shape[1]

    # ------------------------------------------------------------------------------------
    def _build(self, sig, acc):
        """Kernel arrays from type/gate/sign and the current sig (N, B) and acc (N, B).

        Stored encoding: where the state allows it (every neuron's sig 0 or 1; for the
        axons and dendrites also every sig 0 or 1 and no negative input weight, which then
        holds forever: codi-1bit), a cell stores minus its sig, so that a ``-1`` weight on
        it is a dense ``-1`` mask and a ``+1`` weight a ``1`` mask; other ``-1`` weights
        are sparse corrections.
        """
        config = self.config
        typ = self._typ
        N, B = typ.shape
        M = N * B
        terms = term_weights(config, typ, self._gate_in, self._sign)
        neuron = typ == NEURON
        wire = (typ == AXON) | (typ == DENDRITE)
        neg_neuron = bool(np.isin(sig[neuron], (0, 1)).all())
        wire_ok = not any(((w < 0) & wire).any() for _, _, w in terms)
        neg_wire = neg_neuron and wire_ok and bool(np.isin(sig[wire], (0, 1)).all())
        neg = (neuron & neg_neuron) | (wire & neg_wire)
        self._neg = neg
        self._mode = (neg_neuron, neg_wire, wire_ok)
        tpad = max(abs(delta) for _, delta, _ in terms)
        neg_pad = np.zeros((N + 2 * tpad, B), bool)
        neg_pad[tpad:tpad + N] = neg
        masks = np.zeros((6, M), np.int8)
        offs = np.zeros(6, np.int64)
        cor = []                                       # (cell, source, weight) arrays
        by_dir = {}
        for d, delta, w in terms:
            by_dir.setdefault(d, []).append((delta, w.ravel(),
                                             neg_pad[tpad + delta:tpad + delta + N].ravel()))
        for d, dterms in by_dir.items():
            main = int(np.argmax([np.count_nonzero(w) for _, w, _ in dterms]))
            for k, (delta, w, eneg) in enumerate(dterms):
                if k == main:
                    offs[d] = delta * B
                    # a negated emitter: the mask is the weight; else -1 (all ones) for +1
                    masks[d] = np.where(eneg, w, -(w == 1).view(np.int8))
                    sel = np.flatnonzero((w == -1) & ~eneg)
                else:
                    sel = np.flatnonzero(w)
                if sel.size:
                    cor.append((sel, sel + delta * B, w[sel] * np.where(eneg[sel], -1, 1)))
        pad = int(np.abs(offs).max()) if M else 0
        if cor:
            ci = np.concatenate([c[0] for c in cor])
            order = np.argsort(ci, kind="stable")
            self._cor_i = np.ascontiguousarray(ci[order], np.int64)
            self._cor_src = np.ascontiguousarray(np.concatenate([c[1] for c in cor])[order] + pad, np.int64)
            self._cor_w = np.ascontiguousarray(np.concatenate([c[2] for c in cor])[order], np.int8)
        else:
            self._cor_i = np.zeros(0, np.int64)
            self._cor_src = np.zeros(0, np.int64)
            self._cor_w = np.zeros(0, np.int8)
        self._masks = masks
        self._offs = offs
        self._pad = pad
        self._bufs = np.zeros((2, M + 2 * pad), np.int8)
        self._bufs[0, pad:pad + M] = np.where(neg, -sig, sig).ravel()
        self._cur = 0
        # neurons, compact, in flat (cell-major) order
        nidx = np.flatnonzero(neuron.ravel())
        self._nidx = nidx.astype(np.int64)
        self._nacc = np.ascontiguousarray(acc.ravel()[nidx], np.int16)
        n_inp = self._inp_of_cell[nidx // B] if B else np.zeros(0, np.int64)
        n_mod = nidx % B if B else np.zeros(0, np.int64)
        self._ndrv_idx = np.where(n_inp >= 0, n_mod * config.n_inputs + n_inp, -1).astype(np.int64)
        self._chan_sign = np.ascontiguousarray(np.where(neg[self._chan_cells], -1, 1), np.int8)
        # neuron_activity "input": the (row, module, neuron) entries of channel neurons
        if config.neuron_activity is NeuronActivity.INPUT and self._chan_cells.size and nidx.size:
            flat = (self._chan_cells[:, None] * B + np.arange(B)[None, :]).ravel()
            where = np.searchsorted(nidx, flat)
            hit = (where < nidx.size) & (nidx[np.minimum(where, nidx.size - 1)] == flat)
            entry = np.flatnonzero(hit)
            self._cin = (entry // B, entry % B, where[entry])
        else:
            self._cin = (np.zeros(0, np.int64),) * 3
        self._cin = tuple(np.ascontiguousarray(a, np.int64) for a in self._cin)
        self._no_out = np.zeros((B, 0), np.int64)

    def _run(self, steps, out):
        neg_neuron, neg_wire, wire_ok = self._mode
        self._cur = self._kernel(
            self._bufs, self._cur, self._pad, self._masks, self._offs, neg_wire,
            -1 if neg_neuron else 1, self._cor_i, self._cor_src, self._cor_w, self._nidx,
            self._nacc, self._ndrv_idx, self._drv.ravel(), self._chan_cells, self._chan_sign,
            self._chan_ptr, self._chan_rows, *self._cin, out, steps)
        self.steps += steps
        # after a step every neuron's sig is 0 or 1: switch to the fast encoding if the
        # state did not allow it so far
        if steps and (not neg_neuron or (wire_ok and not neg_wire)):
            sig = self._sig()
            if not neg_neuron or np.isin(sig[(self._typ == AXON) | (self._typ == DENDRITE)], (0, 1)).all():
                self._build(sig, self._acc_cells())

    def _sig(self):
        """Current sig, ``(N, B)`` int8."""
        N, B = self._typ.shape
        pad = self._pad
        stored = self._bufs[self._cur, pad:pad + N * B].reshape(N, B)
        return np.where(self._neg, -stored, stored).astype(np.int8)

    def _acc_cells(self):
        """Current acc of every cell, ``(N, B)`` int16 (0 off neurons)."""
        N, B = self._typ.shape
        acc = np.zeros(N * B, np.int16)
        acc[self._nidx] = self._nacc
        return acc.reshape(N, B)

    # ------------------------------------------------------------------------------------
    def burst_parts(self):
        """``(numbers, bufs, cur, head, tail)`` for callers that run whole bursts inside their
        own compiled loop (``host.robot.fused``): call ``cur = engine.burst_steps(
        *numbers, bufs, cur, *head, drv, *tail, out, steps)`` with the neuron ``numbers``
        (threshold, reset, accumulator range) as constants of that loop, ``drv`` the flat
        ``int16`` drives ``(B * n_inputs,)`` (already checked) and ``out (B, n_channels)``
        zeroed, then ``bursts_done(cur, bursts, steps)``.  None where the stored encoding
        may change after a burst (only after WRITE_PHENOTYPE of an unusual state): use
        ``burst`` then."""
        neg_neuron, neg_wire, wire_ok = self._mode
        if not neg_neuron or (wire_ok and not neg_wire):
            return None
        head = (self._pad, self._masks, self._offs, neg_wire, -1 if neg_neuron else 1,
                self._cor_i, self._cor_src, self._cor_w, self._nidx, self._nacc, self._ndrv_idx)
        tail = (self._chan_cells, self._chan_sign, self._chan_ptr, self._chan_rows, *self._cin)
        return self._numbers, self._bufs, self._cur, head, tail

    def bursts_done(self, cur, bursts, steps, drives):
        """Record ``bursts`` bursts of ``steps`` steps run through ``burst_parts``, the
        last with ``drives`` ``(B, n_inputs)``."""
        self._cur = int(cur)
        self.steps += int(bursts) * int(steps)
        self._drv = np.ascontiguousarray(drives, np.int16)

    def set_drives(self, drives):
        """Drives for the following steps: ``(B, n_inputs)`` integers in 0..drive_max."""
        d = check_drives(self.config, drives, self.n_modules)
        self._drv = np.ascontiguousarray(d, np.int16)

    def step(self):
        """One signaling step of every module; returns the new ``(N, B)`` sig."""
        self._run(1, self._no_out)
        return self._sig()

    def burst(self, drives, steps):
        """Run ``steps`` steps with the given drives; returns channel sums ``(B, n_channels)``."""
        steps = _check_steps(steps)
        self.set_drives(drives)
        out = np.zeros((self.n_modules, self.config.n_channels), np.int64)
        if steps:
            self._run(steps, out)
        return out

    def phenotype(self) -> Phenotype:
        """The current state of all modules (type, gate, acc, sig)."""
        return Phenotype(np.ascontiguousarray(self._typ.T), np.ascontiguousarray(self._gate.T),
                         np.ascontiguousarray(self._acc_cells().T).astype(np.int8),
                         np.ascontiguousarray(self._sig().T).astype(np.int8))

    def select(self, keep):
        """Keep only some modules (a boolean mask or index array over the batch); a module
        kept twice is copied."""
        keep = np.arange(self.n_modules)[keep]
        new = object.__new__(ByteSignalState)
        new.__dict__.update(self.__dict__)
        new._typ = np.ascontiguousarray(self._typ[:, keep])
        new._gate = np.ascontiguousarray(self._gate[:, keep])
        new._gate_in = np.ascontiguousarray(self._gate_in[:, keep])
        new._sign = None if self._sign is None else np.ascontiguousarray(self._sign[:, keep])
        new._drv = np.ascontiguousarray(self._drv[keep])
        new._build(np.ascontiguousarray(self._sig()[:, keep]),
                   np.ascontiguousarray(self._acc_cells()[:, keep]))
        return new


class SignalState(abc.ABC):
    """The compiled signaling state of ``B`` grown modules: a ``BitSignalState`` where it is
    exact (``kernel="auto"``, the default, or ``"bits"``, refused where it is not), else a
    ``ByteSignalState`` (``"bytes"``: always).  ``parallel=True`` lets the bit kernel run
    ranges of modules on numba's threads (a big batch in one process, ``engine.brain``;
    never inside a worker pool); the byte kernel is one thread."""

    def __new__(cls, config, phenotype, segments, kernel="auto", parallel=False):
        if kernel not in KERNELS:
            raise InputError(f"kernel must be one of {', '.join(KERNELS)}, not {kernel!r}")
        if kernel == "bits" or (kernel == "auto" and BitSignalState.applies(config, phenotype)):
            return BitSignalState(config, phenotype, segments, parallel=parallel)
        return ByteSignalState(config, phenotype, segments)


SignalState.register(BitSignalState)
SignalState.register(ByteSignalState)
