"""Compiled growth phase: chromosomes -> phenotypes, with the number of ticks taken.

Same results as ``emulator.grow`` (phenotype, ``ticks``, ``stable``); each module runs its
own tick loop and stops at its own tick.  See ``engine._kernels`` for the method.
"""

from functools import lru_cache

import numpy as np

from machine import Phenotype, validate_segments
from machine.results import GrowthResult

from ._kernels import growth_kernel

__all__ = ["grow"]


@lru_cache(maxsize=64)
def _geometry(box, seed_lattice, axon_masks):
    """Per-box tables: seed lattice (N,) uint8, neighbours (N, 6), inside masks (N,)."""
    x, y, z = box.coord_arrays()
    sx, sy, sz = seed_lattice
    lattice = ((x % sx == 0) & (y % sy == 0) & (z % sz == 0)).astype(np.uint8)
    nbr = np.ascontiguousarray(box.neighbour_table(), np.int64)
    inside = (~box.outside_mask() & 0x3F).astype(np.uint8)
    lut = np.zeros(8, np.uint8)
    lut[:6] = axon_masks
    for a in (lattice, nbr, inside, lut):
        a.setflags(write=False)
    return lattice, nbr, inside, lut


def _schedule(preset):
    amask = sum(1 << p for p, (a, _) in enumerate(preset.growth_schedule) if a)
    dmask = sum(1 << p for p, (_, d) in enumerate(preset.growth_schedule) if d)
    return amask, dmask, preset.growth_period


def grow(config, segments) -> GrowthResult:
    """Grow a population ``(B, N)`` (or one chromosome ``(N,)``) of segments."""
    segments = validate_segments(segments, config)
    seg = np.ascontiguousarray(np.atleast_2d(segments), np.uint16)
    B, N = seg.shape
    preset = config.preset
    lattice, nbr, inside, lut = _geometry(config.box, tuple(preset.seed_lattice),
                                          tuple(preset.axon_mask(g) for g in range(6)))
    typ = np.zeros((B, N), np.uint8)
    gate = np.zeros((B, N), np.uint8)
    ticks = np.zeros(B, np.int64)
    stable = np.zeros(B, np.bool_)
    kernel = growth_kernel(*_schedule(preset))
    kernel(seg, lattice, nbr, inside, lut, int(config.max_growth_ticks), typ, gate, ticks, stable)
    zeros = np.zeros((B, N), np.int8)
    return GrowthResult(Phenotype(typ, gate, zeros, zeros.copy()), ticks, stable)
