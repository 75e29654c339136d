"""Test helpers for the emulator suite.

Two kinds of helpers live here:

- builders for hand-made cases (configurations, segments and phenotypes given cell by cell);
- ``spec_grow`` / ``spec_signal_step``: a deliberately naive, cell-by-cell transcription of
  ``shared/spec/codi-model.md`` written for the tests, independently of ``emulator``'s own
  reference (``emulator.local_rule``).  It reads only the preset's raw parameters
  (``dual_axon``, ``sign_mask``, ``growth_schedule``, wraps, ``seed_lattice``, ``threshold``,
  ``reset_below``, ``acc_bits``), never the emulator's helper methods, so that a shared
  misreading between the fast model and the local rule still shows up.
"""

import numpy as np

import machine
from machine.phenotype import Phenotype

BLANK, NEURON, AXON, DENDRITE = 0, 1, 2, 3
E, W, N, S, T, B = range(6)
VEC = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


def bit(*dirs):
    """A 6-bit direction mask from direction numbers."""
    m = 0
    for d in dirs:
        m |= 1 << d
    return m


def opp(d):
    return d ^ 1


# --- geometry written from the spec ----------------------------------------------------------

def index(size, x, y, z):
    X, Y, _ = size
    return x + X * (y + Y * z)


def coords(size, i):
    X, Y, _ = size
    return i % X, (i // X) % Y, i // (X * Y)


def nbr(size, wrap, cell, d):
    """Neighbour of ``cell`` (x, y, z) in direction d, or None outside a closed boundary."""
    c = [cell[a] + VEC[d][a] for a in range(3)]
    for a in range(3):
        if wrap[a]:
            c[a] %= size[a]
        elif not 0 <= c[a] < size[a]:
            return None
    return tuple(c)


def preset_wrap(preset):
    return (bool(preset.wrap_x), bool(preset.wrap_y), False)


# --- builders -------------------------------------------------------------------------------

def make_config(size, preset="cho-song", **kw):
    return machine.MachineConfig(size, preset, **kw)


def make_segments(size, cells, default_growth=0):
    """``(N,)`` uint16 segments from ``{(x, y, z): (G, NS[, S])}``; other cells: G=default, NS=0."""
    X, Y, Z = size
    seg = np.full(X * Y * Z, default_growth, np.int64)
    for (x, y, z), spec in cells.items():
        g, ns = spec[0], spec[1]
        s = spec[2] if len(spec) > 2 else 0
        seg[index(size, x, y, z)] = g | (ns << 6) | (s << 7)
    return seg.astype(np.uint16)


def make_phenotype(size, cells):
    """A one-module ``Phenotype`` from ``{(x, y, z): (type, gate[, acc[, sig]])}``."""
    X, Y, Z = size
    n = X * Y * Z
    t = np.zeros((1, n), np.uint8)
    g = np.zeros((1, n), np.uint8)
    a = np.zeros((1, n), np.int8)
    s = np.zeros((1, n), np.int8)
    for (x, y, z), spec in cells.items():
        i = index(size, x, y, z)
        t[0, i] = spec[0]
        g[0, i] = spec[1]
        if len(spec) > 2:
            a[0, i] = spec[2]
        if len(spec) > 3:
            s[0, i] = spec[3]
    return Phenotype(t, g, a, s)


def grown_cells(pheno, size, b=0):
    """``{(x, y, z): (type, gate)}`` of the non-blank cells of module ``b``."""
    out = {}
    for i in np.flatnonzero(np.asarray(pheno.type[b]) != BLANK):
        out[coords(size, int(i))] = (int(pheno.type[b][i]), int(pheno.gate[b][i]))
    return out


def cell_field(pheno, size, field, cell, b=0):
    return int(getattr(pheno, field)[b][index(size, *cell)])


# --- the spec, cell by cell -----------------------------------------------------------------

def _axon_dirs(preset, g):
    return {g, g ^ 1} if preset.dual_axon else {g}


def spec_initial(preset, size, segments):
    n = size[0] * size[1] * size[2]
    sx, sy, sz = preset.seed_lattice
    typ = [BLANK] * n
    gate = [0] * n
    for i in range(n):
        x, y, z = coords(size, i)
        seg = int(segments[i])
        if (seg >> 6) & 1 and x % sx == 0 and y % sy == 0 and z % sz == 0:
            typ[i] = NEURON
            gate[i] = (seg & 0x3F) % 6
    return typ, gate


def spec_growth_tick(preset, size, tick, typ, gate, segments):
    """One growth tick; returns new (type, gate) lists."""
    wrap = preset_wrap(preset)
    n = len(typ)
    emit_a, emit_d = preset.growth_schedule[tick % len(preset.growth_schedule)]
    # emission of every cell toward each direction, from the previous state
    emit = [[None] * 6 for _ in range(n)]
    for i in range(n):
        G = int(segments[i]) & 0x3F
        for d in range(6):
            if typ[i] == NEURON:
                sigl = "A" if d in _axon_dirs(preset, gate[i]) else "D"
            elif typ[i] == AXON and (G >> d) & 1:
                sigl = "A"
            elif typ[i] == DENDRITE and (G >> d) & 1:
                sigl = "D"
            else:
                sigl = None
            if sigl == "A" and not emit_a or sigl == "D" and not emit_d:
                sigl = None
            emit[i][d] = sigl
    new_t, new_g = list(typ), list(gate)
    for i in range(n):
        if typ[i] != BLANK:
            continue
        c = coords(size, i)
        a_from, d_from = [], []
        for d in range(6):
            nb = nbr(size, wrap, c, d)
            if nb is None:
                continue
            s = emit[index(size, *nb)][opp(d)]
            if s == "A":
                a_from.append(d)
            elif s == "D":
                d_from.append(d)
        if len(a_from) == 1:
            new_t[i], new_g[i] = AXON, a_from[0]
        elif not a_from and len(d_from) == 1:
            new_t[i], new_g[i] = DENDRITE, d_from[0]
    return new_t, new_g


def spec_grow(preset, size, segments, max_ticks):
    """Grow one chromosome by the spec: ``(type, gate, ticks, stable)`` as (N,) arrays."""
    typ, gate = spec_initial(preset, size, segments)
    period = len(preset.growth_schedule)
    changed = False
    tick = 0
    while tick < max_ticks:
        nt, ng = spec_growth_tick(preset, size, tick, typ, gate, segments)
        changed |= nt != typ
        typ, gate = nt, ng
        tick += 1
        if tick % period == 0:
            if not changed:
                return np.array(typ), np.array(gate), tick, True
            changed = False
    return np.array(typ), np.array(gate), tick, False


def spec_signal_step(preset, size, typ, gate, acc, sig, segments, drive, neuron_input=None):
    """One signaling step by the spec, on (N,) sequences; returns new (acc, sig) arrays.

    ``drive`` is the external input per cell (it only acts on neurons).  ``neuron_input``, a
    list of N, receives each neuron's signed input this step (its weighted dendrite inputs,
    the drive excluded; 0 for other cells).
    """
    wrap = preset_wrap(preset)
    n = len(typ)
    lo, hi = -(1 << (preset.acc_bits - 1)), (1 << (preset.acc_bits - 1)) - 1

    def emission(j, d):
        t, g, s = typ[j], gate[j], int(sig[j])
        if t == AXON:
            return s
        if t == DENDRITE:
            return s if d == g else 0
        if t == NEURON and s == 1:
            if d == g:
                return 1
            if preset.dual_axon and d == (g ^ 1):
                return -1
        return 0

    new_acc = np.zeros(n, np.int64)
    new_sig = np.zeros(n, np.int64)
    for i in range(n):
        c = coords(size, i)
        inp = []
        for d in range(6):
            nb = nbr(size, wrap, c, d)
            inp.append(0 if nb is None else emission(index(size, *nb), opp(d)))
        t, g = typ[i], gate[i]
        if t == AXON:
            new_sig[i] = inp[g]
        elif t == DENDRITE:
            vals = [inp[d] for d in range(6) if d != g]
            if preset.sign_mask:          # codi-1bit: 0/1 signals, OR
                new_sig[i] = 1 if any(v == 1 for v in vals) else 0
            else:
                new_sig[i] = max(-1, min(1, sum(vals)))
        elif t == NEURON:
            smask = (int(segments[i]) >> 7) & 0x3F
            total = 0
            for d in range(6):
                if d in _axon_dirs(preset, g):
                    continue
                w = (1 if (smask >> d) & 1 else -1) if preset.sign_mask else 1
                total += w * inp[d]
            if neuron_input is not None:
                neuron_input[i] = total
            a = max(lo, min(hi, int(acc[i]) + total + int(drive[i])))
            if a > preset.threshold:
                new_sig[i], a = 1, 0
            elif a < preset.reset_below:
                a = 0
            new_acc[i] = a
    return new_acc, new_sig


def spec_activity(typ, sig, neuron_input=None):
    """Per-cell channel activity of one step's new state: axon/dendrite sig; neuron: fired
    (+1), or with ``neuron_input`` given (neuron_activity "input") its signed input."""
    typ = np.asarray(typ)
    sig = np.asarray(sig, np.int64)
    neuron = (sig == 1).astype(np.int64) if neuron_input is None else np.asarray(neuron_input, np.int64)
    return np.where((typ == AXON) | (typ == DENDRITE), sig, np.where(typ == NEURON, neuron, 0))
