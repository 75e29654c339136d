"""Batched growth phase: chromosomes -> phenotypes, with the number of ticks taken.

Internally every per-cell array is ``(N, B)``: cells in raster order, the batch axis
innermost, so that a neighbour in direction d is a contiguous row shift of the whole array
and one numpy operation updates a cell in every module at once.  Each cell's growth
emission is a 16-bit word, bits 0..5 the directions it sends axon-growth (A) signals to and
bits 8..13 those it sends dendrite-growth (D) signals to; a cell counts the arrivals by
shifting, masking and adding these words (the low byte counts A, the high byte D).
"""

import numpy as np

from machine.chromosome import validate_segments, seed_lattice_mask
from machine.config import MachineConfig
from machine.phenotype import BLANK, NEURON, AXON, DENDRITE, Phenotype
from machine.results import GrowthResult

__all__ = ["grow"]


def _padded(N, B, pad, dtype):
    buf = np.zeros((N + 2 * pad, B), dtype)
    return buf, buf[pad:pad + N]


def grow(config: MachineConfig, segments, on_tick=None) -> GrowthResult:
    """Grow a population ``(B, N)`` (or one chromosome ``(N,)``) of segments.

    ``on_tick(tick, phenotype)`` is called after every tick if given (for tick-by-tick
    vectors); it sees all modules, including ones that have already stopped (they no longer
    change).
    """
    segments = validate_segments(segments, config)
    seg = np.ascontiguousarray(np.atleast_2d(segments).T)          # (N, B)
    N, B = seg.shape
    preset = config.preset
    box = config.box

    G = (seg & 0x3F).astype(np.uint16)
    neuron = (((seg >> 6) & 1) == 1) & seed_lattice_mask(config)[:, None]
    typ = np.where(neuron, NEURON, BLANK).astype(np.uint8)
    gate = np.where(neuron, G % 6, 0).astype(np.uint8)

    axon_lut = np.array([preset.axon_mask(g) for g in range(6)] + [0, 0], np.uint16)
    neuron_word = axon_lut[gate] | ((0x3F & ~axon_lut[gate]) << 8)
    word = np.where(neuron, neuron_word, 0).astype(np.uint16)       # emission of grown cells
    inside = (~box.outside_mask() & 0x3F).astype(np.uint16)
    inside = (inside | (inside << 8))[:, None]
    axon_word = G & inside
    dend_word = (G << 8) & inside
    word &= inside

    terms = box.shift_terms()
    pad = max(abs(delta) for _, delta, _ in terms)
    buf, mid = _padded(N, B, pad, np.uint16)
    views = []
    for d, delta, mask in terms:
        view = buf[pad + delta:pad + delta + N]
        m = None if mask is None else mask.astype(np.uint16)[:, None]
        views.append((d, d ^ 1, view, m))

    sched = [(0x00FF if a else 0) | (0xFF00 if dd else 0) for a, dd in preset.growth_schedule]
    period = len(sched)
    ticks = np.full(B, config.max_growth_ticks, np.int64)
    stable = np.zeros(B, bool)
    running = np.ones(B, bool)
    changed = np.zeros(B, bool)
    cnt = np.empty((N, B), np.uint16)
    gsum = np.empty((N, B), np.uint16)
    x = np.empty((N, B), np.uint16)
    blank = typ == BLANK
    tick = 0
    while tick < config.max_growth_ticks and running.any():
        phase_mask = sched[tick % period]
        if phase_mask == 0xFFFF:
            mid[...] = word
        else:
            np.bitwise_and(word, phase_mask, out=mid)
        cnt[...] = 0
        gsum[...] = 0
        for d, od, view, m in views:
            np.right_shift(view, od, out=x)
            x &= 0x0101
            if m is not None:
                x *= m
            cnt += x
            if d:
                x *= d
                gsum += x
        # blank cells with exactly one A become axons; with no A and one D, dendrites
        a = cnt & 0xFF
        to_axon = (a == 1) & blank
        to_dend = (cnt == 0x0100) & blank
        grew = to_axon | to_dend
        grew_mod = grew.any(axis=0)
        if grew_mod.any():
            ta = to_axon.view(np.uint8)
            td = to_dend.view(np.uint8)
            typ += ta * np.uint8(AXON) + td * np.uint8(DENDRITE)
            gate += (ta * (gsum & 0xFF) + td * (gsum >> 8)).astype(np.uint8)
            word += ta * axon_word + td * dend_word
            blank &= ~grew
            changed |= grew_mod
        tick += 1
        if tick % period == 0:
            done = running & ~changed
            ticks[done] = tick
            stable[done] = True
            running &= changed
            changed[...] = False
        if on_tick is not None:
            on_tick(tick, _phenotype(typ, gate))
    pheno = _phenotype(typ, gate)
    return GrowthResult(pheno, ticks, stable)


def _phenotype(typ, gate):
    t = np.ascontiguousarray(typ.T)
    return Phenotype(t, np.ascontiguousarray(gate.T), np.zeros(t.shape, np.int8), np.zeros(t.shape, np.int8))
