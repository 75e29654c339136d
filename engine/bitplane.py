"""Bit-parallel signaling: one bit a cell, 64 cells a word, for presets whose signals are 0/1.

In a preset without dual axons (codi-1bit) nothing ever emits -1, so every axon and
dendrite signal is one bit, their rule an OR of masked neighbour bits, and the only cells
that count are the neurons, a few percent of the box.  ``BitSignalState`` keeps each
module's sig as a bit string (``engine._bitkernels``: the layout and the step), one
``uint64`` mask a direction and word from the golden model's fixed input weights
(``engine.weights``), and the neurons as a list (cell, weight class, acc, drive).
It has the methods and results of ``emulator.SignalState``; ``engine.SignalState`` picks it
where it applies (``applies``): no dual axon and every starting sig 0 or 1.

Memory: 6 mask bits, 2 sig bits and one byte of type and gate a cell, about 16 bytes a
neuron; the masks are built by a compiled loop over cells and shift terms
(``engine._bitkernels.bit_masks``, the golden model's weights cell by cell), whose only
work arrays are the neurons' two 6-bit masks, a byte each a cell while building.
"""

import numpy as np

# --- golden-model names (kept in one block) ---------------------------------------------
from machine import InputError, Phenotype, check_drives
from machine.config import NeuronActivity
from machine.checks import check_int
from machine.phenotype import NEURON
# ------------------------------------------------------------------------------------------

from ._bitkernels import bit_kernel, bit_masks, weight_sums, weight_class, acc_table
from .weights import pair_tables

__all__ = ["BitSignalState"]

#: module ranges a thread of a parallel state (so that a slow range does not hold the rest)
RANGES_PER_THREAD = 4
#: words a chunk of small modules spans at least (the kernel's loops run over a chunk)
CHUNK_WORDS = 256


#: the weighted sum of each weight class and neighbour pattern (``engine._bitkernels``)
_SUMS = weight_sums()


def _pack(bits, L):
    """``(B, N)`` booleans -> ``(B * L,)`` ``uint64`` words, bit ``c % 64`` of word ``c // 64``."""
    B, N = bits.shape
    full = np.zeros((B, L * 64), np.uint8)
    full[:, :N] = bits
    return np.packbits(full, axis=1, bitorder="little").view("<u8").astype(np.uint64).ravel()


def _unpack(words, B, N, L):
    """``(B * L,)`` words -> ``(B, N)`` ``uint8`` bits."""
    w = np.ascontiguousarray(words[:B * L], "<u8").view(np.uint8).reshape(B, L * 8)
    return np.unpackbits(w, axis=1, bitorder="little")[:, :N]


class _Layout:
    """What every module of one configuration shares: the shifts, the wrap masks, the
    channel words and which channels each cell is counted in."""

    def __init__(self, config):
        box = config.box
        N = config.n_cells
        self.N, self.L = N, (N + 63) // 64
        by_dir = {}
        for d, delta, mask in box.shift_terms():
            by_dir.setdefault(d, []).append((delta, mask))
        q = np.zeros(12, np.int64)
        r = np.zeros(12, np.uint64)
        geo = np.zeros((6, N), bool)
        wrapped = []
        for d in range(6):
            terms = by_dir[d]
            (d0, m0), (d1, _) = terms[0], terms[-1]
            geo[d] = True if (len(terms) == 1 or m0 is None) else m0
            wrapped.append(len(terms) == 2)
            q[d], r[d] = d0 // 64, d0 % 64
            q[6 + d], r[6 + d] = d1 // 64, d1 % 64
        self.q, self.r, self.rc = q, r, np.uint64(63) - r
        self.wrapped = tuple(wrapped)
        # modules a chunk of the kernel (its scratch rows CW words, the same for every
        # module up to CHUNK_WORDS words, so that one compiled kernel serves them all); the
        # wrap masks repeated for a whole chunk
        self.CW = max(CHUNK_WORDS, self.L)
        self.C = self.CW // self.L
        self.geo = np.ascontiguousarray(np.tile(_pack(geo, self.L).reshape(6, self.L), (1, self.C)))
        self.pad = int(np.abs(q).max()) + 2
        # channels: (word, mask, channel, multiplicity) entries; per cell its channels
        C = config.n_channels
        counts = np.zeros((N, C), np.int64)
        for k in range(C):
            np.add.at(counts[:, k], config.channel_indices(k), 1)
        ent = []
        for k in range(C):
            for m in np.unique(counts[:, k][counts[:, k] > 0]):
                cells = np.flatnonzero(counts[:, k] == m)
                for j in np.unique(cells // 64):
                    bits = cells[cells // 64 == j] % 64
                    mask = np.bitwise_or.reduce(np.uint64(1) << bits.astype(np.uint64))
                    ent.append((j, int(mask), k, m))
        self.chan_j = np.array([e[0] for e in ent], np.int64)
        self.chan_mask = np.array([e[1] for e in ent], np.uint64)
        self.chan_k = np.array([e[2] for e in ent], np.int64)
        self.chan_mult = np.array([e[3] for e in ent], np.int64)
        self.cell_counts = counts if config.neuron_activity is NeuronActivity.INPUT else None
        # the weights' terms for bit_masks: direction, delta and where each applies
        outside = box.outside_mask()
        terms = box.shift_terms()
        self.term_d = np.array([d for d, _, _ in terms], np.int64)
        self.term_delta = np.array([delta for _, delta, _ in terms], np.int64)
        self.term_valid = np.ascontiguousarray(np.stack(
            [(((outside >> d) & 1) == 0) if m is None else m for d, _, m in terms], 1), np.uint8)
        self.tables, self.K = pair_tables(config.preset.dual_axon)
        self.inp_of_cell = np.full(N, -1, np.int64)
        self.inp_of_cell[config.input_indices] = np.arange(config.n_inputs)
        p = config.preset
        numbers = (p.threshold, p.reset_below, p.acc_min, p.acc_max, self.wrapped,
                   self.CW, self.cell_counts is not None)
        self.kernels = (bit_kernel(*numbers), bit_kernel(*numbers, parallel=True))
        self.sums = _SUMS
        self.acc_step = acc_table(p.threshold, p.reset_below, p.acc_min, p.acc_max)


class BitSignalState:
    """Signaling state of ``B`` grown modules, one bit a cell (see the module's doc)."""

    @staticmethod
    def applies(config, phenotype):
        """Whether this state is exact for these modules: no dual axon (no -1 ever
        emitted, no -1 weight on an axon or dendrite) and every sig 0 or 1."""
        sig = phenotype.sig
        return (not config.preset.dual_axon) and bool(((sig == 0) | (sig == 1)).all())

    def __init__(self, config, phenotype, segments, parallel=False):
        if not self.applies(config, phenotype):
            raise InputError("the bit-parallel signaling state needs a preset without dual "
                             "axons and every sig 0 or 1")
        self.config = config
        self.parallel = bool(parallel)
        lay = self._lay = _Layout(config)
        typ, gate = phenotype.type, phenotype.gate
        B, N = typ.shape
        seg = np.atleast_2d(segments)
        L = lay.L
        self._tg = (typ | (gate << 2)).astype(np.uint8)                   # (B, N)
        W = np.zeros((6, B * L), np.uint64)
        npos = np.zeros((B, N), np.uint8)
        nneg = np.zeros((B, N), np.uint8)
        sign = seg if config.preset.sign_mask else np.zeros((1, 1), np.uint16)
        bit_masks(np.ascontiguousarray(typ), np.ascontiguousarray(gate),
                  np.ascontiguousarray(sign >> 7 if config.preset.sign_mask else sign),
                  bool(config.preset.sign_mask), lay.tables, lay.K, lay.term_d, lay.term_delta,
                  lay.term_valid, L, W, npos, nneg)
        self._W = W
        mod, cell = np.nonzero(typ == NEURON)                             # module-major
        self._nmod = mod.astype(np.int32)
        self._ncell = cell.astype(np.int32)
        self._nsidx = (64 * weight_class(npos[mod, cell], nneg[mod, cell])).astype(np.uint16)
        self._nacc = np.ascontiguousarray(phenotype.acc[mod, cell], np.int8)
        self._ndrv = np.zeros(mod.size, np.int16)
        self._bufs = np.zeros((2, 2 * lay.pad + B * L), np.uint64)
        self._bufs[0, lay.pad:lay.pad + B * L] = _pack(phenotype.sig == 1, L)
        self._cur = 0
        self.steps = 0
        self._index()

    def _index(self):
        """Per-module neuron ranges, the driven neurons and the input-counting entries."""
        lay, B = self._lay, self.n_modules
        self._nptr = np.searchsorted(self._nmod, np.arange(B + 1)).astype(np.int64)
        # each neuron's bit in its chunk, and 64 times its weight class above bit 32
        self._nstat = (((self._nmod.astype(np.int64) % lay.C) * (64 * lay.L) + self._ncell)
                       | (self._nsidx.astype(np.int64) << 32)).astype(np.uint64)
        self._nfire = np.zeros(self._ncell.size, np.uint8)
        # the quiet chunks (engine._bitkernels): whose words each row is known to hold 0 in
        # (none yet: every change of the rows outside the kernel comes through here)
        chunks = -(-B // lay.C)
        self._zero = np.zeros((2, chunks), np.uint8)
        self._rest = np.zeros(chunks, np.uint8)
        self._nsum = np.zeros(self._ncell.size if lay.cell_counts is not None else 0, np.int8)
        inp = lay.inp_of_cell[self._ncell] if self._ncell.size else np.zeros(0, np.int64)
        self._drv_neuron = np.flatnonzero(inp >= 0)
        self._drv_src = (self._nmod[self._drv_neuron].astype(np.int64) * self.config.n_inputs
                         + inp[self._drv_neuron])
        if lay.cell_counts is not None and self._ncell.size:
            cc = lay.cell_counts[self._ncell]                              # (K, C)
            k, ch = np.nonzero(cc)
            self._cin_ptr = np.searchsorted(k, np.arange(self._ncell.size + 1)).astype(np.int64)
            self._cin_ch, self._cin_mult = ch.astype(np.int64), cc[k, ch].astype(np.int64)
        else:
            self._cin_ptr = np.zeros(self._ncell.size + 1, np.int64)
            self._cin_ch = self._cin_mult = np.zeros(0, np.int64)

    @property
    def n_modules(self):
        return self._tg.shape[0]

    def activity(self):
        """``(cells with sig 1, neurons, neurons with acc not 0)`` over every module now."""
        lay = self._lay
        row = self._bufs[self._cur, lay.pad:lay.pad + self.n_modules * lay.L]
        return int(np.bitwise_count(row).sum()), self._nacc.size, int(np.count_nonzero(self._nacc))

    def nbytes(self):
        """Bytes held by the state's arrays (masks, sig rows, type and gate, neurons)."""
        arrays = (self._W, self._bufs, self._tg, self._nmod, self._ncell, self._nstat,
                  self._nsidx, self._nfire, self._nsum, self._nacc, self._ndrv, self._nptr,
                  self._drv_neuron,
                  self._drv_src, self._cin_ptr, self._cin_ch, self._cin_mult)
        return int(sum(a.nbytes for a in arrays))

    # ------------------------------------------------------------------------------------
    def _run(self, steps, out):
        lay = self._lay
        if self.parallel:
            import numba
            ranges = max(1, min(self.n_modules, RANGES_PER_THREAD * numba.get_num_threads()))
        else:
            ranges = 1
        vbuf = np.zeros((ranges, 6 * lay.CW), np.uint64)
        self._cur = lay.kernels[self.parallel](
            self._bufs, self._cur, lay.pad, lay.L, lay.C, lay.q, lay.r, lay.rc, lay.geo, self._W,
            self._nmod, self._nstat, self._nacc, self._ndrv, self._nptr, self._cin_ptr,
            self._cin_ch, self._cin_mult, lay.chan_j, lay.chan_mask, lay.chan_k, lay.chan_mult,
            lay.sums, lay.acc_step, vbuf, self._nfire, self._nsum, out, self._zero, self._rest,
            steps)
        self.steps += steps

    def _sig(self):
        """Current sig, ``(B, N)`` ``int8``."""
        lay = self._lay
        row = self._bufs[self._cur, lay.pad:]
        return _unpack(row, self.n_modules, lay.N, lay.L).view(np.int8)

    def set_drives(self, drives):
        """Drives for the following steps: ``(B, n_inputs)`` integers in 0..drive_max."""
        d = check_drives(self.config, drives, self.n_modules)
        self._ndrv[self._drv_neuron] = np.ascontiguousarray(d).ravel()[self._drv_src]

    def step(self):
        """One signaling step of every module; returns the new ``(N, B)`` sig."""
        self._run(1, np.zeros((self.n_modules, self.config.n_channels), np.int64))
        return np.ascontiguousarray(self._sig().T)

    def burst(self, drives, steps):
        """Run ``steps`` steps with the given drives; returns channel sums ``(B, n_channels)``."""
        steps = check_int(steps, "burst steps", lo=0, error=InputError)
        self.set_drives(drives)
        out = np.zeros((self.n_modules, self.config.n_channels), np.int64)
        if steps:
            self._run(int(steps), out)
        return out

    def burst_parts(self):
        """None: the fused robot loop (``host.robot.fused``) runs the byte kernel only."""
        return None

    def phenotype(self) -> Phenotype:
        """The current state of all modules (type, gate, acc, sig)."""
        B, N = self._tg.shape
        acc = np.zeros((B, N), np.int8)
        acc[self._nmod, self._ncell] = self._nacc
        return Phenotype((self._tg & 3).astype(np.uint8), (self._tg >> 2).astype(np.uint8),
                         acc, self._sig().copy())

    def grown_phenotype(self, keep):
        """The kept modules' type and gate with acc and sig 0: the phenotype growth left
        (signaling never changes type or gate)."""
        tg = self._tg[np.arange(self.n_modules)[keep]]
        zeros = np.zeros(tg.shape, np.int8)
        return Phenotype((tg & 3).astype(np.uint8), (tg >> 2).astype(np.uint8), zeros, zeros.copy())

    @classmethod
    def concat(cls, states):
        """One state of the modules of ``states`` (of one configuration), in order."""
        first = states[0]
        pad = first._lay.pad
        new = object.__new__(cls)
        new.__dict__.update(first.__dict__)
        new._tg = np.concatenate([s._tg for s in states])
        new._W = np.concatenate([s._W for s in states], axis=1)
        rows = [s._bufs[s._cur, pad:s._bufs.shape[1] - pad] for s in states]
        new._bufs = np.zeros((2, 2 * pad + sum(r.size for r in rows)), np.uint64)
        new._bufs[0, pad:new._bufs.shape[1] - pad] = np.concatenate(rows)
        new._cur = 0
        offs = np.cumsum([0] + [s.n_modules for s in states])
        new._nmod = np.concatenate([s._nmod + np.int32(o) for s, o in zip(states, offs)])
        for name in ("_ncell", "_nsidx", "_nacc", "_ndrv"):
            setattr(new, name, np.concatenate([getattr(s, name) for s in states]))
        new.steps = first.steps
        new._index()
        return new

    def select(self, keep):
        """Keep only some modules (a boolean mask or index array over the batch); a module
        kept twice is copied."""
        keep = np.arange(self.n_modules)[keep]
        L, pad = self._lay.L, self._lay.pad
        new = object.__new__(BitSignalState)
        new.__dict__.update(self.__dict__)
        words = (keep[:, None] * L + np.arange(L)[None, :]).ravel()
        new._tg = np.ascontiguousarray(self._tg[keep])
        new._W = np.ascontiguousarray(self._W[:, words])
        new._bufs = np.zeros((2, 2 * pad + keep.size * L), np.uint64)
        new._bufs[0, pad:pad + keep.size * L] = self._bufs[self._cur, pad + words]
        new._cur = 0
        counts = np.diff(self._nptr)[keep]
        sel = np.concatenate([np.arange(self._nptr[m], self._nptr[m + 1]) for m in keep]
                             + [np.zeros(0, np.int64)]).astype(np.int64)
        new._nmod = np.repeat(np.arange(keep.size), counts).astype(np.int32)
        for name in ("_ncell", "_nsidx", "_nacc", "_ndrv"):
            setattr(new, name, np.ascontiguousarray(getattr(self, name)[sel]))
        new._index()
        return new
