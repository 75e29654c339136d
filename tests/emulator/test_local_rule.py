"""The per-cell reference rule (emulator/local_rule.py): case by case from the spec, and the
fast batched model (growth.py, signaling.py) against it on random modules."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from machine import MachineConfig, PRESETS
from emulator import SignalState, grow
from machine.chromosome import random_chromosomes
from emulator.local_rule import (growth_update, signal_update, reference_grow, reference_signal_step, initial_phenotype)

from emu_spec import (BLANK, NEURON, AXON, DENDRITE, E, W, N, S, T, B, bit, make_segments, grown_cells)
from emu_cases import (LONE_SIZE, LONE_SEGMENTS, LONE_EXPECTED, CODI_SIZE, CODI_SEGMENTS, CODI_EXPECTED)

CHO = PRESETS["cho-song"]
CODI = PRESETS["codi-1bit"]


def _nbrs(spec):
    """(1, 6) neighbour arrays from {direction: (type, gate, growth mask)}."""
    t = np.zeros((1, 6), np.uint8)
    g = np.zeros((1, 6), np.uint8)
    m = np.zeros((1, 6), np.uint16)
    for d, (tt, gg, mm) in spec.items():
        t[0, d], g[0, d], m[0, d] = tt, gg, mm
    return t, g, m


def _gu(preset, tick, nbr_spec, own=(BLANK, 0)):
    t, g, m = _nbrs(nbr_spec)
    nt, ng = growth_update(preset, tick, np.array([own[0]], np.uint8), np.array([own[1]], np.uint8),
                           t, g, m)
    return int(nt[0]), int(ng[0])


# --- growth_update ------------------------------------------------------------------------------

@pytest.mark.parametrize("nbr_spec, want", [
    ({}, (BLANK, 0)),
    # the -x neighbour is a neuron of gate +x: an axon signal aimed at c
    ({W: (NEURON, E, 0)}, (AXON, W)),
    # ... gate -x: its inhibitory axon (opp(gate) = +x) also aims at c in cho-song
    ({W: (NEURON, W, 0)}, (AXON, W)),
    # ... gate +y: c is on a dendrite direction
    ({W: (NEURON, N, 0)}, (DENDRITE, W)),
    # an axon forwards A only where its G bit points at c
    ({N: (AXON, 0, bit(S))}, (AXON, N)),
    ({N: (AXON, 0, bit(N, E, W, T, B))}, (BLANK, 0)),
    ({T: (DENDRITE, 0, bit(B))}, (DENDRITE, T)),
    # collisions
    ({W: (NEURON, E, 0), E: (AXON, 0, bit(W))}, (BLANK, 0)),
    ({W: (NEURON, N, 0), E: (DENDRITE, 0, bit(W))}, (BLANK, 0)),
    ({W: (NEURON, N, 0), S: (AXON, 0, bit(N))}, (AXON, S)),
    ({W: (NEURON, N, 0), S: (AXON, 0, bit(N)), B: (DENDRITE, 0, bit(T))}, (AXON, S)),
    # blank neighbours emit nothing whatever their growth mask
    ({W: (BLANK, 0, 0x3F), E: (BLANK, 3, 0x3F)}, (BLANK, 0)),
])
def test_growth_update_cho_song(nbr_spec, want):
    assert _gu(CHO, 0, nbr_spec) == want


@pytest.mark.parametrize("own", [(NEURON, 4), (AXON, 2), (DENDRITE, 5)])
def test_growth_update_grown_cell_unchanged(own):
    assert _gu(CHO, 0, {W: (NEURON, E, 0)}, own) == own
    assert _gu(CODI, 3, {W: (NEURON, N, 0)}, own) == own


def test_growth_update_codi_schedule():
    neuron_gate_e = {W: (NEURON, E, 0)}      # A toward c
    neuron_gate_n = {W: (NEURON, N, 0)}      # D toward c
    neuron_gate_w = {W: (NEURON, W, 0)}      # codi: single axon, +x is a dendrite direction
    for tick in range(12):
        axon_tick = tick % 4 != 3
        assert _gu(CODI, tick, neuron_gate_e) == ((AXON, W) if axon_tick else (BLANK, 0)), tick
        assert _gu(CODI, tick, neuron_gate_n) == ((BLANK, 0) if axon_tick else (DENDRITE, W)), tick
        assert _gu(CODI, tick, neuron_gate_w) == ((BLANK, 0) if axon_tick else (DENDRITE, W)), tick
        assert _gu(CODI, tick, {S: (AXON, 0, bit(N))}) == ((AXON, S) if axon_tick else (BLANK, 0))
        assert _gu(CODI, tick, {S: (DENDRITE, 0, bit(N))}) == ((BLANK, 0) if axon_tick else (DENDRITE, S))
        # in codi-1bit an A and a D never meet: D from one side, A from the other
        both = {W: (NEURON, N, 0), E: (AXON, 0, bit(W))}
        assert _gu(CODI, tick, both) == ((AXON, E) if axon_tick else (DENDRITE, W))


# --- signal_update ------------------------------------------------------------------------------

def _su(preset, own, nbr_spec, drive=0, sign=0):
    """own = (type, gate, acc, sig); nbr_spec = {d: (type, gate, sig)}."""
    t = np.zeros((1, 6), np.uint8)
    g = np.zeros((1, 6), np.uint8)
    s = np.zeros((1, 6), np.int8)
    for d, (tt, gg, ss) in nbr_spec.items():
        t[0, d], g[0, d], s[0, d] = tt, gg, ss
    a, sg = signal_update(preset, np.array([own[0]]), np.array([own[1]]), np.array([own[2]]),
                          np.array([own[3]]), np.array([sign]), t, g, s, np.array([drive]))
    return int(a[0]), int(sg[0])


def test_signal_update_axon_copies_parent():
    assert _su(CHO, (AXON, W, 0, 0), {W: (AXON, 0, -1)}) == (0, -1)
    assert _su(CHO, (AXON, W, 0, 1), {W: (AXON, 0, 0)}) == (0, 0)
    assert _su(CHO, (AXON, W, 0, 0), {E: (AXON, 0, 1), N: (NEURON, S, 1)}) == (0, 0)
    # parent a neuron that fired: +1 from its gate side, -1 from its opp(gate) side
    assert _su(CHO, (AXON, W, 0, 0), {W: (NEURON, E, 1)}) == (0, 1)
    assert _su(CHO, (AXON, W, 0, 0), {W: (NEURON, W, 1)}) == (0, -1)
    assert _su(CODI, (AXON, W, 0, 0), {W: (NEURON, W, 1)}) == (0, 0)
    # a dendrite emits only toward its own gate
    assert _su(CHO, (AXON, W, 0, 0), {W: (DENDRITE, E, 1)}) == (0, 1)
    assert _su(CHO, (AXON, W, 0, 0), {W: (DENDRITE, N, 1)}) == (0, 0)
    # drives never act on axons
    assert _su(CHO, (AXON, W, 0, 0), {}, drive=15) == (0, 0)


def test_signal_update_dendrite():
    dn = (DENDRITE, E, 0, 0)
    assert _su(CHO, dn, {W: (AXON, 0, 1), N: (AXON, 0, 1)}) == (0, 1)
    assert _su(CHO, dn, {W: (AXON, 0, 1), N: (AXON, 0, -1)}) == (0, 0)
    assert _su(CHO, dn, {W: (AXON, 0, -1), N: (AXON, 0, -1), S: (AXON, 0, 1)}) == (0, -1)
    assert _su(CHO, dn, {E: (AXON, 0, 1)}) == (0, 0)            # own gate direction
    assert _su(CODI, dn, {W: (AXON, 0, 1), N: (AXON, 0, 1), T: (AXON, 0, 1)}) == (0, 1)
    assert _su(CODI, dn, {E: (AXON, 0, 1)}) == (0, 0)
    assert _su(CHO, dn, {}, drive=15) == (0, 0)


def test_signal_update_neuron():
    nr = (NEURON, N, 0, 0)          # cho-song: dendrite directions E, W, T, B
    assert _su(CHO, nr, {}, drive=2) == (2, 0)
    assert _su(CHO, nr, {}, drive=3) == (0, 1)
    assert _su(CHO, (NEURON, N, 2, 0), {E: (AXON, 0, 1)}) == (0, 1)
    assert _su(CHO, (NEURON, N, 2, 1), {N: (AXON, 0, 1), S: (AXON, 0, 1)}) == (2, 0)
    assert _su(CHO, (NEURON, N, -8, 0), {T: (AXON, 0, -1)}) == (0, 0)
    assert _su(CHO, (NEURON, N, -7, 0), {T: (AXON, 0, -1)}) == (-8, 0)
    assert _su(CHO, (NEURON, N, 1, 0), {E: (AXON, 0, 1), W: (AXON, 0, 1), B: (AXON, 0, -1)},
               drive=0) == (2, 0)
    # codi-1bit: five input directions, signed by the sign mask
    assert _su(CODI, (NEURON, N, 0, 0), {S: (AXON, 0, 1)}, sign=bit(S)) == (1, 0)
    assert _su(CODI, (NEURON, N, 0, 0), {S: (AXON, 0, 1)}, sign=0) == (-1, 0)
    assert _su(CODI, (NEURON, N, 0, 0), {N: (AXON, 0, 1)}, sign=0x3F) == (0, 0)
    assert _su(CODI, (NEURON, N, -6, 0), {d: (AXON, 0, 1) for d in (E, W, S, T, B)},
               sign=bit(N)) == (0, 0)              # -6 - 5 = -11 < -8: reset
    assert _su(CODI, (NEURON, N, 0, 0), {d: (AXON, 0, 1) for d in (E, W, S, T, B)},
               sign=0x3F) == (0, 1)


# --- whole-box reference on hand cases -----------------------------------------------------------

def test_reference_grow_hand_cases():
    for size, preset, segs, want, ticks in (
            (LONE_SIZE, "cho-song", LONE_SEGMENTS, LONE_EXPECTED, 5),
            (CODI_SIZE, "codi-1bit", CODI_SEGMENTS, CODI_EXPECTED, 16)):
        cfg = MachineConfig(size, preset)
        ph, t, stable, history = reference_grow(cfg, make_segments(size, segs))
        assert grown_cells(ph, size) == {c: v[:2] for c, v in want.items()}
        assert (t, stable, len(history)) == (ticks, True, ticks)
        for k, h in enumerate(history, start=1):
            assert grown_cells(h, size) == {c: v[:2] for c, v in want.items() if v[2] < k}


def test_initial_phenotype():
    size = (8, 4, 2)
    cfg = MachineConfig(size, "codi-1bit")
    segs = make_segments(size, {(0, 0, 0): (11, 1), (4, 0, 0): (3, 0), (1, 0, 0): (2, 1)})
    ph = initial_phenotype(cfg, segs)
    assert grown_cells(ph, size) == {(0, 0, 0): (NEURON, 5)}
    assert not ph.acc.any() and not ph.sig.any()


# --- fast model == reference on random modules -------------------------------------------------

@st.composite
def module(draw):
    kind = draw(st.sampled_from(["cho", "cho-wrap", "codi", "codi-dense"]))
    preset, size = {
        "cho": (CHO, (4, 4, 3)), "cho-wrap": (CHO.replace(wrap_x=True), (4, 3, 3)),
        "codi": (CODI, (8, 8, 2)), "codi-dense": (CODI.replace(seed_lattice=(2, 2, 1)), (6, 4, 3))}[kind]
    X, Y, Z = size
    lattice = [(x, y, z) for z in range(Z) for y in range(Y) for x in range(X)
               if x % preset.seed_lattice[0] == 0 and y % preset.seed_lattice[1] == 0
               and z % preset.seed_lattice[2] == 0]
    inputs = draw(st.lists(st.sampled_from(lattice), max_size=4, unique=True))
    cfg = MachineConfig(size, preset, input_cells=inputs, drive_max=3)
    seed = draw(st.integers(0, 2 ** 32 - 1))
    segs = random_chromosomes(cfg, 1, seed, growth_bit_probability=draw(st.sampled_from([0.15, 0.3, 0.5])),
                              seed_probability=draw(st.sampled_from([0.2, 0.5, 0.9])))
    drives = draw(st.lists(st.lists(st.integers(0, 3), min_size=len(inputs), max_size=len(inputs)),
                           min_size=30, max_size=30))
    return cfg, segs, np.array(drives, np.int64).reshape(30, len(inputs))


@settings(max_examples=80, deadline=None)
@given(module())
def test_fast_model_equals_reference(mod):
    cfg, segs, drives = mod
    res = grow(cfg, segs)
    ref, ticks, stable, _ = reference_grow(cfg, segs)
    assert np.array_equal(res.phenotype.type, ref.type)
    assert np.array_equal(res.phenotype.gate, ref.gate)
    assert (int(res.ticks[0]), bool(res.stable[0])) == (ticks, stable)
    st_ = SignalState(cfg, res.phenotype, segs)
    ph = ref
    for k in range(30):
        st_.burst(drives[k][None], 1)
        dc = np.zeros(cfg.n_cells, np.int64)
        dc[cfg.input_indices] = drives[k]
        ph = reference_signal_step(cfg, ph, segs, dc)
        assert st_.phenotype() == ph, k
