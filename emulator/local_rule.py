"""The CoDi cell rule for one cell, written as directly from the spec as possible.

This is the reference that everything else is checked against: the batched box model
(``emulator.growth``, ``emulator.signaling``) must equal ``reference_grow`` /
``reference_signal_step`` built from it, and the gateware cell (``hdl.cell``) must equal
``growth_update`` / ``signal_update`` case by case.  All functions are vectorised over a
leading axis of independent cases; a neighbour outside a closed boundary is passed as a
blank cell.
"""

import numpy as np

from machine.chromosome import unpack_segments, seed_lattice_mask
from machine.phenotype import BLANK, NEURON, AXON, DENDRITE, Phenotype
from machine.presets import Preset

__all__ = ["growth_emission", "growth_update", "signal_emission", "signal_update",
           "initial_phenotype", "neighbour_states", "reference_grow", "reference_growth_tick",
           "reference_signal_step"]

OPP = np.array([1, 0, 3, 2, 5, 4])


def _bits(mask):
    """``(M,)`` 6-bit masks -> ``(M, 6)`` booleans."""
    return ((np.asarray(mask)[..., None] >> np.arange(6)) & 1).astype(bool)


def _axon_dirs(preset: Preset, gate):
    d = np.arange(6)
    g = np.asarray(gate)[..., None]
    ax = d == g
    if preset.dual_axon:
        ax |= d == (g ^ 1)
    return ax


def growth_emission(preset: Preset, tick, type_, gate, growth_mask):
    """What each cell emits on growth tick ``tick``: ``(A, D)``, each ``(M, 6)`` bool."""
    emit_a, emit_d = preset.growth_schedule[tick % preset.growth_period]
    t = np.asarray(type_)[..., None]
    g_bits = _bits(growth_mask)
    ax = _axon_dirs(preset, gate)
    A = ((t == NEURON) & ax) | ((t == AXON) & g_bits)
    D = ((t == NEURON) & ~ax) | ((t == DENDRITE) & g_bits)
    return A & emit_a, D & emit_d


def growth_update(preset: Preset, tick, type_, gate, nbr_type, nbr_gate, nbr_growth):
    """New ``(type, gate)`` of cells after growth tick ``tick``.

    ``nbr_*`` are ``(M, 6)``: the state and growth mask of ``nbr(c, d)`` for each d.
    """
    M = np.shape(type_)[0]
    A, D = growth_emission(preset, tick, nbr_type.reshape(-1), nbr_gate.reshape(-1),
                           nbr_growth.reshape(-1))
    A = A.reshape(M, 6, 6)
    D = D.reshape(M, 6, 6)
    d = np.arange(6)
    # signal aimed at c from direction d: nbr(c, d) emitting toward opp(d)
    a_in = A[:, d, OPP]
    n_in = D[:, d, OPP]
    a = a_in.sum(1)
    n = n_in.sum(1)
    blank = np.asarray(type_) == BLANK
    to_axon = blank & (a == 1)
    to_dend = blank & (a == 0) & (n == 1)
    new_type = np.where(to_axon, AXON, np.where(to_dend, DENDRITE, type_)).astype(np.uint8)
    new_gate = np.where(to_axon, a_in.argmax(1), np.where(to_dend, n_in.argmax(1), gate)).astype(np.uint8)
    return new_type, new_gate


def signal_emission(preset: Preset, type_, gate, sig):
    """``(M, 6)`` int: the value each cell emits toward each direction after a step."""
    t = np.asarray(type_)[..., None]
    s = np.asarray(sig, np.int64)[..., None]
    d = np.arange(6)
    g = np.asarray(gate)[..., None]
    out = np.zeros(np.shape(type_) + (6,), np.int64)
    out = np.where(t == AXON, s, out)
    out = np.where((t == DENDRITE) & (d == g), s, out)
    fired = (t == NEURON) & (s == 1)
    out = np.where(fired & (d == g), 1, out)
    if preset.dual_axon:
        out = np.where(fired & (d == (g ^ 1)), -1, out)
    return out


def signal_update(preset: Preset, type_, gate, acc, sig, sign_mask, nbr_type, nbr_gate, nbr_sig,
                  drive):
    """New ``(acc, sig)`` of cells after one signaling step.

    ``sign_mask`` is each cell's segment sign mask (ignored unless the preset uses it),
    ``nbr_*`` are ``(M, 6)`` neighbour states, ``drive`` the external input (applied to
    neurons only).
    """
    M = np.shape(type_)[0]
    em = signal_emission(preset, nbr_type.reshape(-1), nbr_gate.reshape(-1),
                         nbr_sig.reshape(-1)).reshape(M, 6, 6)
    d = np.arange(6)
    inp = em[:, d, OPP]                                   # in[d]
    t = np.asarray(type_)
    g = np.asarray(gate, np.int64)
    own = d[None, :] == g[:, None]
    # axon copies its parent (clamped: a written -2 becomes -1, as for a dendrite)
    axon_sig = np.clip(inp[np.arange(M), g], -1, 1)
    # dendrite: clamp(sum of inputs from d != gate); for 0/1 signals this is OR
    dend_sig = np.clip(np.where(own, 0, inp).sum(1), -1, 1)
    # neuron
    ax = _axon_dirs(preset, g)
    if preset.sign_mask:
        weight = np.where(_bits(sign_mask), 1, -1)
    else:
        weight = np.ones((M, 6), np.int64)
    s = np.where(ax, 0, weight * inp).sum(1)
    a = np.clip(np.asarray(acc, np.int64) + s + np.asarray(drive, np.int64), preset.acc_min, preset.acc_max)
    fire = a > preset.threshold
    a = np.where(fire | (a < preset.reset_below), 0, a)
    new_sig = np.select([t == AXON, t == DENDRITE, t == NEURON], [axon_sig, dend_sig, fire.astype(np.int64)], 0)
    new_acc = np.where(t == NEURON, a, 0)
    return new_acc.astype(np.int8), new_sig.astype(np.int8)


# --- whole-box reference built from the local rule ----------------------------------------

def initial_phenotype(config, segments):
    """Growth's starting state: neurons where NS is set on the seed lattice, else blank."""
    segments = np.atleast_2d(segments)
    growth, ns, _ = unpack_segments(segments)
    neuron = (ns == 1) & seed_lattice_mask(config)[None, :]
    shape = segments.shape
    return Phenotype(np.where(neuron, NEURON, BLANK).astype(np.uint8),
                     np.where(neuron, growth % 6, 0).astype(np.uint8),
                     np.zeros(shape, np.int8), np.zeros(shape, np.int8))


def neighbour_states(config, arrays):
    """For each ``(N,)`` array, its ``(N, 6)`` neighbour values (0 outside the box)."""
    table = config.box.neighbour_table()
    inside = table >= 0
    idx = np.where(inside, table, 0)
    return [np.where(inside, a[idx], 0) for a in arrays]


def reference_growth_tick(config, tick, pheno: Phenotype, segments):
    """One growth tick of one module (``(1, N)`` phenotype), by the local rule at every cell."""
    growth = np.asarray(segments)[0] & 0x3F
    t, g = pheno.type[0], pheno.gate[0]
    nt, ng, nm = neighbour_states(config, [t, g, growth])
    new_t, new_g = growth_update(config.preset, tick, t, g, nt, ng, nm)
    return Phenotype(new_t[None], new_g[None], pheno.acc.copy(), pheno.sig.copy())


def reference_grow(config, segments):
    """Grow one module by the local rule: ``(phenotype, ticks, stable, history)``.

    ``history`` holds the phenotype after every tick (for tick-by-tick vectors).
    """
    segments = np.atleast_2d(segments)
    pheno = initial_phenotype(config, segments)
    period = config.preset.growth_period
    history = []
    changed_in_period = False
    tick = 0
    while tick < config.max_growth_ticks:
        new = reference_growth_tick(config, tick, pheno, segments)
        changed_in_period |= not np.array_equal(new.type, pheno.type)
        pheno = new
        history.append(pheno)
        tick += 1
        if tick % period == 0:
            if not changed_in_period:
                return pheno, tick, True, history
            changed_in_period = False
    return pheno, tick, False, history


def reference_signal_step(config, pheno: Phenotype, segments, drive_cells):
    """One signaling step of one module; ``drive_cells`` is an ``(N,)`` drive per cell."""
    sign = (np.asarray(segments)[0] >> 7) & 0x3F
    t, g, a, s = pheno.type[0], pheno.gate[0], pheno.acc[0], pheno.sig[0]
    nt, ng, ns = neighbour_states(config, [t, g, s])
    new_a, new_s = signal_update(config.preset, t, g, a, s, sign, nt, ng, ns, drive_cells)
    return Phenotype(pheno.type.copy(), pheno.gate.copy(), new_a[None], new_s[None])
