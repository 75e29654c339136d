"""Growth phase (emulator/growth.py): hand-worked cases from the spec, then properties.

Expected phenotypes below are worked out by hand from shared/spec/codi-model.md.
Conventions used throughout: directions 0:+x(E) 1:-x(W) 2:+y(N) 3:-y(S) 4:+z(T) 5:-z(B);
an axon/dendrite's gate is the direction of its parent; ticks are counted including the
final tick period without change (the model's documented choice).
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from machine import ChromosomeError, MachineConfig, PRESETS
from emulator import grow
from machine.chromosome import random_chromosomes
from emulator.local_rule import reference_growth_tick

from emu_spec import (NEURON, AXON, DENDRITE, E, W, N, S, T, B, bit, make_segments, grown_cells, index, coords, nbr, preset_wrap, spec_grow, spec_growth_tick)
from emu_cases import (LONE_SIZE, LONE_SEGMENTS, LONE_EXPECTED, CODI_SIZE, CODI_SEGMENTS, CODI_EXPECTED)

CHO = PRESETS["cho-song"]
CODI = PRESETS["codi-1bit"]


def _grow_one(size, preset, cells, **kw):
    cfg = MachineConfig(size, preset, **kw)
    res = grow(cfg, make_segments(size, cells))
    return cfg, res


# --- a lone neuron, cho-song ---------------------------------------------------------------
# LONE_* (emu_cases.py): box 9x9x9, neuron at (4,4,4), gate 2, trails given cell by cell.

def test_lone_neuron_cho_song_final_phenotype_and_ticks():
    cfg, res = _grow_one(LONE_SIZE, "cho-song", LONE_SEGMENTS)
    assert grown_cells(res.phenotype, LONE_SIZE) == {c: v[:2] for c, v in LONE_EXPECTED.items()}
    # last growth on tick index 3 (the 4th tick), the 5th tick shows no change
    assert res.ticks.tolist() == [5]
    assert res.stable.tolist() == [True]
    # acc and sig start at zero
    assert not res.phenotype.acc.any() and not res.phenotype.sig.any()


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_lone_neuron_cho_song_tick_by_tick(k):
    """Stopping at max_growth_ticks = k shows exactly the cells grown on ticks 0..k-1."""
    cfg, res = _grow_one(LONE_SIZE, "cho-song", LONE_SEGMENTS, max_growth_ticks=k)
    want = {c: v[:2] for c, v in LONE_EXPECTED.items() if v[2] < k}
    assert grown_cells(res.phenotype, LONE_SIZE) == want
    assert res.ticks.tolist() == [k]
    assert res.stable.tolist() == [False]


def test_lone_neuron_cho_song_stable_exactly_at_limit():
    cfg, res = _grow_one(LONE_SIZE, "cho-song", LONE_SEGMENTS, max_growth_ticks=5)
    assert res.ticks.tolist() == [5] and res.stable.tolist() == [True]


def test_neuron_gate_is_growth_mask_mod_6():
    size = (5, 5, 5)
    for G in (0, 5, 6, 11, 47, 63):
        _, res = _grow_one(size, "cho-song", {(2, 2, 2): (G, 1)}, max_growth_ticks=1)
        g = G % 6
        cells = grown_cells(res.phenotype, size)
        assert cells[(2, 2, 2)] == (NEURON, g)
        # axons in directions g and opp(g), dendrites in the other four
        for d, vec in enumerate(((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))):
            c = tuple(2 + v for v in vec)
            want_type = AXON if d in (g, g ^ 1) else DENDRITE
            assert cells[c] == (want_type, d ^ 1), (G, d)
        assert len(cells) == 7


# --- a lone neuron, codi-1bit --------------------------------------------------------------
# CODI_* (emu_cases.py): box 12x12x4, neuron at (4,4,2), gate 0; the axon grows on ticks
# 0,1,2,4,5; dendrites appear on tick indices 3, 7, 11 (the 4th, 8th, 12th tick).

def test_lone_neuron_codi_final_phenotype_and_ticks():
    cfg, res = _grow_one(CODI_SIZE, "codi-1bit", CODI_SEGMENTS)
    assert grown_cells(res.phenotype, CODI_SIZE) == {c: v[:2] for c, v in CODI_EXPECTED.items()}
    # last change on tick index 11 (period 3); period 4 (ticks 12..15) unchanged -> 16
    assert res.ticks.tolist() == [16]
    assert res.stable.tolist() == [True]


def test_lone_neuron_codi_tick_by_tick():
    for k in range(1, 16):
        cfg, res = _grow_one(CODI_SIZE, "codi-1bit", CODI_SEGMENTS, max_growth_ticks=k)
        want = {c: v[:2] for c, v in CODI_EXPECTED.items() if v[2] < k}
        cells = grown_cells(res.phenotype, CODI_SIZE)
        assert cells == want, k
        n_dend = sum(1 for t, _ in cells.values() if t == DENDRITE)
        n_axon = sum(1 for t, _ in cells.values() if t == AXON)
        # dendrites only appear on the 4th, 8th, 12th tick; axons never on those
        assert n_dend == {1: 0, 2: 0, 3: 0}.get(k, 5 + (k >= 8) + (k >= 12)), k
        assert n_axon == [0, 1, 2, 3, 3, 4, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5][k], k
        # not stable before a whole unchanged period has passed (ticks 12..15)
        assert res.ticks.tolist() == [k] and res.stable.tolist() == [False], k


def test_codi_stops_only_at_period_boundary():
    cfg, res = _grow_one(CODI_SIZE, "codi-1bit", CODI_SEGMENTS, max_growth_ticks=16)
    assert res.ticks.tolist() == [16] and res.stable.tolist() == [True]
    cfg, res = _grow_one(CODI_SIZE, "codi-1bit", CODI_SEGMENTS, max_growth_ticks=17)
    assert res.ticks.tolist() == [16] and res.stable.tolist() == [True]


def test_no_neuron_takes_one_period():
    size = (8, 8, 4)
    for preset, period in (("cho-song", 1), ("codi-1bit", 4)):
        cfg = MachineConfig(size, preset)
        res = grow(cfg, make_segments(size, {}, default_growth=63))
        assert res.ticks.tolist() == [period], preset
        assert res.stable.tolist() == [True]
        assert not res.phenotype.type.any()


def test_codi_lone_neuron_with_no_growth_takes_two_periods():
    size = (8, 8, 4)
    cfg = MachineConfig(size, "codi-1bit")
    res = grow(cfg, make_segments(size, {(4, 4, 2): (0, 1)}))
    cells = grown_cells(res.phenotype, size)
    assert cells == {(4, 4, 2): (NEURON, E), (5, 4, 2): (AXON, W), (3, 4, 2): (DENDRITE, E),
                     (4, 5, 2): (DENDRITE, S), (4, 3, 2): (DENDRITE, N),
                     (4, 4, 3): (DENDRITE, B), (4, 4, 1): (DENDRITE, T)}
    assert res.ticks.tolist() == [8] and res.stable.tolist() == [True]


def test_codi_seed_only_on_lattice():
    """NS off the seed lattice (x%4, y%4, z%2 not all 0) makes no neuron."""
    size = (8, 8, 4)
    off = {(1, 0, 0): (0, 1), (0, 2, 0): (0, 1), (0, 0, 1): (0, 1), (4, 4, 3): (0, 1)}
    cfg = MachineConfig(size, "codi-1bit")
    res = grow(cfg, make_segments(size, off))
    assert not res.phenotype.type.any()
    assert res.ticks.tolist() == [4]
    # on the lattice it does
    res = grow(cfg, make_segments(size, {(4, 4, 2): (3, 1)}))
    assert grown_cells(res.phenotype, size)[(4, 4, 2)] == (NEURON, 3)
    # a replaced lattice moves it
    cfg2 = MachineConfig(size, CODI.replace(seed_lattice=(1, 1, 1)))
    res = grow(cfg2, make_segments(size, {(1, 0, 0): (0, 1)}))
    assert grown_cells(res.phenotype, size)[(1, 0, 0)] == (NEURON, 0)


def test_cho_song_seeds_everywhere():
    size = (3, 3, 3)
    for cell in [(0, 0, 0), (1, 2, 1), (2, 1, 2)]:
        _, res = _grow_one(size, "cho-song", {cell: (4, 1)}, max_growth_ticks=1)
        assert grown_cells(res.phenotype, size)[cell] == (NEURON, 4)


# --- collision rules (cho-song: A and D signals on the same tick) ----------------------------

COLL_SIZE = (5, 5, 5)
TARGET = (2, 2, 2)


@pytest.mark.parametrize("neurons, expected", [
    # two A signals (from -x and +x) collide: blank
    ({(1, 2, 2): (0, 1), (3, 2, 2): (1, 1)}, None),
    # A from the -x neighbour, D from the +x neighbour: axon, gate toward the A sender (-x)
    ({(1, 2, 2): (0, 1), (3, 2, 2): (2, 1)}, (AXON, W)),
    # D from -x, A from +x: axon, gate +x
    ({(1, 2, 2): (2, 1), (3, 2, 2): (1, 1)}, (AXON, E)),
    # no A, two D: blank
    ({(1, 2, 2): (2, 1), (3, 2, 2): (2, 1)}, None),
    # exactly one D (from +x): dendrite, gate +x
    ({(3, 2, 2): (2, 1)}, (DENDRITE, E)),
    # exactly one A (from +y): axon, gate +y
    ({(2, 3, 2): (2, 1)}, (AXON, N)),
    # one A (from -x) and two D (from +x, +y): still an axon toward the A sender
    ({(1, 2, 2): (0, 1), (3, 2, 2): (2, 1), (2, 3, 2): (0, 1)}, (AXON, W)),
    # two A (from -x, +x) and one D (from +y): blank
    ({(1, 2, 2): (0, 1), (3, 2, 2): (1, 1), (2, 3, 2): (0, 1)}, None),
], ids=["AA", "A_D", "D_A", "DD", "D", "A", "ADD", "AAD"])
def test_collision_rules(neurons, expected):
    cfg, res = _grow_one(COLL_SIZE, "cho-song", neurons)
    cells = grown_cells(res.phenotype, COLL_SIZE)
    assert cells.get(TARGET) == expected
    for c, (g, _) in neurons.items():
        assert cells[c] == (NEURON, g % 6)
    assert res.stable.tolist() == [True]


def test_signal_into_neuron_is_ignored():
    # (1,2,2) gate 0 sends A into (2,2,2), a neuron of gate 2, which sends D back
    cfg, res = _grow_one(COLL_SIZE, "cho-song", {(1, 2, 2): (0, 1), (2, 2, 2): (2, 1)})
    cells = grown_cells(res.phenotype, COLL_SIZE)
    assert cells[(1, 2, 2)] == (NEURON, 0)
    assert cells[(2, 2, 2)] == (NEURON, 2)


def test_signal_into_grown_dendrite_is_ignored():
    """A dendrite grown on tick 0 is hit by an axon signal on tick 2 and stays a dendrite."""
    segs = {(2, 2, 2): (0, 1),          # neuron, gate +x
            (3, 2, 2): (bit(N), 0),     # its +x axon turns north on tick 1 ...
            (3, 3, 2): (bit(W), 0)}     # ... then aims west at (2,3,2) on tick 2
    cfg, res = _grow_one(COLL_SIZE, "cho-song", segs)
    assert grown_cells(res.phenotype, COLL_SIZE) == {
        (2, 2, 2): (NEURON, E),
        (3, 2, 2): (AXON, W), (1, 2, 2): (AXON, E), (3, 3, 2): (AXON, S),
        (2, 3, 2): (DENDRITE, S), (2, 1, 2): (DENDRITE, N),
        (2, 2, 3): (DENDRITE, B), (2, 2, 1): (DENDRITE, T),
    }
    assert res.ticks.tolist() == [3]


def test_growth_is_synchronous():
    """A cell grown on a tick emits only from the next tick: two trails one cell apart
    from a blank target meet it on the same tick and collide."""
    size = (7, 5, 5)
    # neurons at (1,2,2) gate 2 and (5,2,2) gate 2; their +x / -x dendrites are at (2,2,2)
    # and (4,2,2) after tick 0; both forward D into (3,2,2) on tick 1: two D -> blank
    segs = {(1, 2, 2): (2, 1), (5, 2, 2): (2, 1), (2, 2, 2): (bit(E), 0), (4, 2, 2): (bit(W), 0)}
    _, res = _grow_one(size, "cho-song", segs)
    cells = grown_cells(res.phenotype, size)
    assert cells[(2, 2, 2)] == (DENDRITE, W) and cells[(4, 2, 2)] == (DENDRITE, E)
    assert (3, 2, 2) not in cells
    # with only one of them forwarding, the target becomes its dendrite
    segs[(4, 2, 2)] = (0, 0)
    _, res = _grow_one(size, "cho-song", segs)
    assert grown_cells(res.phenotype, size)[(3, 2, 2)] == (DENDRITE, W)


# --- boundaries -------------------------------------------------------------------------------

def test_closed_boundary_stops_growth():
    size = (3, 3, 3)
    segs = {(1, 0, 0): (0, 1),          # neuron, gate +x; -y and -z lie outside
            (2, 0, 0): (bit(E), 0),     # axon at x = X-1 pointing out +x
            (0, 0, 0): (bit(W), 0)}     # axon at x = 0 pointing out -x
    _, res = _grow_one(size, "cho-song", segs)
    assert grown_cells(res.phenotype, size) == {
        (1, 0, 0): (NEURON, E), (2, 0, 0): (AXON, W), (0, 0, 0): (AXON, E),
        (1, 1, 0): (DENDRITE, S), (1, 0, 1): (DENDRITE, B)}
    assert res.ticks.tolist() == [2]


def test_wrap_x_replaced_preset_cho_song():
    size = (4, 3, 3)
    segs = {(1, 1, 1): (0, 1), (0, 1, 1): (bit(W), 0)}
    closed = {(1, 1, 1): (NEURON, E), (2, 1, 1): (AXON, W), (0, 1, 1): (AXON, E),
              (1, 2, 1): (DENDRITE, S), (1, 0, 1): (DENDRITE, N),
              (1, 1, 2): (DENDRITE, B), (1, 1, 0): (DENDRITE, T)}
    _, res = _grow_one(size, "cho-song", segs)
    assert grown_cells(res.phenotype, size) == closed
    assert res.ticks.tolist() == [2]
    _, res = _grow_one(size, CHO.replace(wrap_x=True), segs)
    # the -x axon at x=0 wraps to x=3; its neighbour across the wrap is +x, so gate E
    assert grown_cells(res.phenotype, size) == {**closed, (3, 1, 1): (AXON, E)}
    assert res.ticks.tolist() == [3]


def test_wrap_y_replaced_preset_cho_song_never_z():
    size = (3, 4, 2)
    segs = {(1, 0, 0): (2, 1),                  # gate +y: axons +y, -y; -y wraps to y=3
            (1, 1, 0): (bit(N), 0),             # +y axon continues north
            (1, 3, 0): (bit(S), 0),             # -y axon continues south
            (1, 0, 1): (bit(T), 0)}             # +z dendrite points out of the top
    _, res = _grow_one(size, CHO.replace(wrap_y=True), segs)
    cells = grown_cells(res.phenotype, size)
    assert cells[(1, 3, 0)] == (AXON, N)        # grown across the y wrap on tick 0
    assert (1, 2, 0) not in cells               # A from (1,1,0) and (1,3,0) collide there
    # z is closed: the neuron at z=0 sends nothing down (a z wrap would make (1,0,1) a
    # two-D collision), and the dendrite at z=1 pointing up grows nothing
    assert cells[(1, 0, 1)] == (DENDRITE, B)
    assert all(c[2] == 0 or c == (1, 0, 1) for c in cells)


def test_codi_wraps_x_and_y_not_z():
    size = (4, 4, 2)
    segs = {(0, 0, 0): (0, 1, 0),           # neuron, gate +x
            (1, 0, 0): (bit(S), 0),         # its axon turns -y, across the y wrap
            (0, 1, 0): (bit(B), 0)}         # a dendrite pointing out through z = 0
    _, res = _grow_one(size, "codi-1bit", segs)
    assert grown_cells(res.phenotype, size) == {
        (0, 0, 0): (NEURON, E), (1, 0, 0): (AXON, W), (1, 3, 0): (AXON, N),
        (3, 0, 0): (DENDRITE, E), (0, 1, 0): (DENDRITE, S), (0, 3, 0): (DENDRITE, N),
        (0, 0, 1): (DENDRITE, B)}
    assert res.ticks.tolist() == [8]


def test_codi_closed_when_wrap_disabled():
    size = (4, 4, 2)
    segs = {(0, 0, 0): (0, 1, 0), (1, 0, 0): (bit(S), 0)}
    _, res = _grow_one(size, CODI.replace(wrap_x=False, wrap_y=False), segs)
    assert grown_cells(res.phenotype, size) == {
        (0, 0, 0): (NEURON, E), (1, 0, 0): (AXON, W),
        (0, 1, 0): (DENDRITE, S), (0, 0, 1): (DENDRITE, B)}


# --- results and batches -----------------------------------------------------------------------

def test_single_chromosome_and_batch_of_hand_cases():
    cfg = MachineConfig(LONE_SIZE, "cho-song", max_growth_ticks=256)
    a = make_segments(LONE_SIZE, LONE_SEGMENTS)
    b = make_segments(LONE_SIZE, {})
    res = grow(cfg, np.stack([a, b, a]))
    assert res.ticks.tolist() == [5, 1, 5]
    assert res.stable.tolist() == [True, True, True]
    assert grown_cells(res.phenotype, LONE_SIZE, 2) == {c: v[:2] for c, v in LONE_EXPECTED.items()}
    assert not res.phenotype.type[1].any()
    sel = res.select([1, 2])
    assert sel.ticks.tolist() == [1, 5]
    assert np.array_equal(sel.phenotype.type, res.phenotype.type[[1, 2]])
    one = grow(cfg, a)
    assert one.phenotype.type.shape == (1, cfg.n_cells)
    assert np.array_equal(one.phenotype.type[0], res.phenotype.type[0])


def test_max_growth_ticks_limits_unstable_growth():
    """A long trail cannot finish within the limit: ticks == limit, not stable."""
    size = (12, 3, 3)
    segs = {(0, 1, 1): (0, 1)}
    segs.update({(x, 1, 1): (bit(E), 0) for x in range(1, 11)})
    _, res = _grow_one(size, "cho-song", segs, max_growth_ticks=6)
    cells = grown_cells(res.phenotype, size)
    assert [x for x in range(12) if (x, 1, 1) in cells] == list(range(0, 7))
    assert res.ticks.tolist() == [6] and res.stable.tolist() == [False]
    _, res = _grow_one(size, "cho-song", segs)
    assert all((x, 1, 1) in grown_cells(res.phenotype, size) for x in range(12))
    # the trail grows x=1 on tick 0 ... x=11 on tick 10; tick 11 unchanged
    assert res.ticks.tolist() == [12] and res.stable.tolist() == [True]


# --- properties on random chromosomes -------------------------------------------------------------

SIZES_CHO = [(3, 3, 3), (4, 3, 2), (5, 4, 3), (2, 5, 4), (1, 4, 4)]
SIZES_CODI = [(8, 8, 2), (4, 8, 4), (5, 6, 3), (8, 4, 4)]


@st.composite
def population(draw, min_b=1, max_b=4):
    kind = draw(st.sampled_from(["cho", "cho-wrap", "codi", "codi-dense", "codi-closed"]))
    if kind.startswith("cho"):
        preset = CHO if kind == "cho" else CHO.replace(wrap_x=True, wrap_y=draw(st.booleans()))
        size = draw(st.sampled_from(SIZES_CHO))
    else:
        preset = {"codi": CODI, "codi-dense": CODI.replace(seed_lattice=(2, 2, 1)),
                  "codi-closed": CODI.replace(wrap_x=False, wrap_y=False, seed_lattice=(2, 2, 1))}[kind]
        size = draw(st.sampled_from(SIZES_CODI))
    cfg = MachineConfig(size, preset, max_growth_ticks=draw(st.sampled_from([256, 256, 7])))
    n = draw(st.integers(min_b, max_b))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    pg = draw(st.sampled_from([0.1, 0.2, 0.35, 0.6]))
    ps = draw(st.sampled_from([0.05, 0.2, 0.5]))
    return cfg, random_chromosomes(cfg, n, seed, growth_bit_probability=pg, seed_probability=ps)


@settings(max_examples=60, deadline=None)
@given(population(2, 5))
def test_batch_equals_per_module(pop):
    cfg, segs = pop
    res = grow(cfg, segs)
    for b in range(segs.shape[0]):
        one = grow(cfg, segs[b])
        assert np.array_equal(one.phenotype.type[0], res.phenotype.type[b])
        assert np.array_equal(one.phenotype.gate[0], res.phenotype.gate[b])
        assert one.ticks[0] == res.ticks[b] and one.stable[0] == res.stable[b]


@settings(max_examples=100, deadline=None)
@given(population(1, 3))
def test_growth_equals_spec_transcription(pop):
    """The batched model equals the tests' own cell-by-cell reading of the spec."""
    cfg, segs = pop
    res = grow(cfg, segs)
    for b in range(segs.shape[0]):
        t, g, ticks, stable = spec_grow(cfg.preset, cfg.size, segs[b], cfg.max_growth_ticks)
        assert np.array_equal(res.phenotype.type[b], t)
        assert np.array_equal(res.phenotype.gate[b], g)
        assert (int(res.ticks[b]), bool(res.stable[b])) == (ticks, stable)
    assert not res.phenotype.acc.any() and not res.phenotype.sig.any()


@settings(max_examples=40, deadline=None)
@given(population(1, 3))
def test_stable_growth_is_a_fixed_point(pop):
    cfg, segs = pop
    res = grow(cfg, segs)
    P = cfg.preset.growth_period
    for b in range(segs.shape[0]):
        T = int(res.ticks[b])
        if not res.stable[b]:
            assert T == cfg.max_growth_ticks
            continue
        assert T % P == 0 and T <= cfg.max_growth_ticks
        # another whole period of the rule changes nothing
        ph = res.phenotype.module(b)
        typ, gate = list(res.phenotype.type[b]), list(res.phenotype.gate[b])
        for k in range(P):
            nt, ng = spec_growth_tick(cfg.preset, cfg.size, T + k, typ, gate, segs[b])
            assert nt == typ and ng == gate
            nxt = reference_growth_tick(cfg, T + k, ph, segs[b:b + 1])
            assert np.array_equal(nxt.type, ph.type) and np.array_equal(nxt.gate, ph.gate)
        # and the last period was really needed only to see it: one period earlier the
        # growth was already complete but not yet known stable
        if T > P:
            early = grow(cfg.replace(max_growth_ticks=T - P), segs[b])
            assert not early.stable[0] and early.ticks[0] == T - P
            assert np.array_equal(early.phenotype.type[0], res.phenotype.type[b])


@settings(max_examples=80, deadline=None)
@given(population(1, 3))
def test_every_trail_has_a_parent_chain_to_a_neuron(pop):
    cfg, segs = pop
    res = grow(cfg, segs)
    size, wrap, preset = cfg.size, preset_wrap(cfg.preset), cfg.preset
    n = cfg.n_cells
    for b in range(segs.shape[0]):
        typ, gate = res.phenotype.type[b], res.phenotype.gate[b]
        for i in np.flatnonzero((typ == AXON) | (typ == DENDRITE)):
            i = int(i)
            # the parent emitted this kind of growth signal toward the child
            p = nbr(size, wrap, coords(size, i), int(gate[i]))
            assert p is not None
            j = index(size, *p)
            toward = int(gate[i]) ^ 1
            if typ[j] == NEURON:
                g = int(gate[j])
                axon_dirs = {g, g ^ 1} if preset.dual_axon else {g}
                assert (toward in axon_dirs) == (typ[i] == AXON)
            else:
                assert typ[j] == typ[i]
                assert (int(segs[b, j]) >> toward) & 1
            # the chain ends at a neuron
            seen = set()
            k = i
            while typ[k] != NEURON:
                assert k not in seen and typ[k] in (AXON, DENDRITE)
                seen.add(k)
                k = index(size, *nbr(size, wrap, coords(size, k), int(gate[k])))
            assert len(seen) < n


@settings(max_examples=15, deadline=None)
@given(st.sampled_from(["cho-song", "codi-1bit"]), st.integers(0, 2 ** 32 - 1))
def test_same_seed_same_growth(preset, seed):
    cfg = MachineConfig((8, 8, 4), preset)
    a = random_chromosomes(cfg, 3, seed)
    b = random_chromosomes(cfg, 3, seed)
    assert np.array_equal(a, b)
    ra, rb = grow(cfg, a), grow(cfg, b)
    assert np.array_equal(ra.phenotype.type, rb.phenotype.type)
    assert np.array_equal(ra.phenotype.gate, rb.phenotype.gate)
    assert np.array_equal(ra.ticks, rb.ticks)


def test_growth_rejects_bad_segments():
    cfg = MachineConfig((3, 3, 3))
    with pytest.raises(ChromosomeError, match="segment"):
        grow(cfg, np.zeros(26, np.uint16))
    with pytest.raises(ChromosomeError, match="width"):
        grow(cfg, np.full(27, 128, np.uint16))
