"""Signaling phase (emulator/signaling.py): hand-made structures worked out from the spec,
then properties on grown random modules.

Timing convention (spec): every cell updates at once from the previous step's state, so a
spike moves one cell per step; "after step s" means the state returned by the s-th step.
Channel activity is accumulated from each step's new state (the model's documented choice).
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import machine
from machine import MachineConfig, PRESETS, InputError
from emulator import SignalState, grow
from machine.chromosome import random_chromosomes

from emu_spec import (BLANK, NEURON, AXON, DENDRITE, E, W, N, S, T, bit, make_segments, make_phenotype, cell_field, index, spec_signal_step, spec_activity)

CHO = PRESETS["cho-song"]
CODI = PRESETS["codi-1bit"]


def _state(size, preset, cells, inputs=(), channels=(), segments=None, drive_max=15):
    cfg = MachineConfig(size, preset, input_cells=list(inputs), channels=channels,
                        drive_max=drive_max)
    seg = make_segments(size, segments or {})
    return cfg, SignalState(cfg, make_phenotype(size, cells), seg)


def _run(st_, drives, steps):
    """Run single-step bursts; returns the phenotype after each step."""
    out = []
    for _ in range(steps):
        st_.burst(drives, 1)
        out.append(st_.phenotype())
    return out


# --- a spike along a chain: neuron -> 3 axon cells -> dendrite -> neuron ---------------------

CHAIN_SIZE = (6, 3, 3)
N1, N2 = (0, 1, 1), (5, 1, 1)
AX = [(1, 1, 1), (2, 1, 1), (3, 1, 1)]
DEND = (4, 1, 1)
N2_EXC, N2_INH = (5, 2, 1), (5, 0, 1)      # N2 gate +y: +y axon (excitatory), -y (inhibitory)


def chain_cells(n2_acc=0):
    cells = {N1: (NEURON, E), DEND: (DENDRITE, E), N2: (NEURON, N, n2_acc),
             N2_EXC: (AXON, S), N2_INH: (AXON, N)}
    for c in AX:
        cells[c] = (AXON, W)
    return cells


def test_spike_travels_one_cell_per_step_and_fires_next_neuron():
    cfg, st_ = _state(CHAIN_SIZE, "cho-song", chain_cells(n2_acc=2), inputs=[N1])
    st_.burst([[3]], 1)                        # N1: acc 0 + 3 > 2: fires on step 1
    hist = [st_.phenotype()] + _run(st_, [[0]], 7)
    path = [N1] + AX + [DEND, N2]              # the cell holding the spike after step s
    watched = path + [N2_EXC, N2_INH]
    for s, ph in enumerate(hist, start=1):
        sig = {c: cell_field(ph, CHAIN_SIZE, "sig", c) for c in watched}
        want = {c: 0 for c in watched}
        if s <= 6:
            want[path[s - 1]] = 1
        if s == 7:                             # N2 fired on step 6: +1 and -1 into its axons
            want[N2_EXC], want[N2_INH] = 1, -1
        assert sig == want, s
        assert int(np.abs(ph.sig).sum()) == sum(abs(v) for v in want.values()), s
        # N2 holds acc 2 until its input arrives, then fires and resets to 0
        assert cell_field(ph, CHAIN_SIZE, "acc", N2) == (2 if s < 6 else 0), s
        assert cell_field(ph, CHAIN_SIZE, "acc", N1) == 0
    # type and gate never change during signaling
    assert np.array_equal(hist[-1].type, make_phenotype(CHAIN_SIZE, chain_cells()).type)
    assert np.array_equal(hist[-1].gate, make_phenotype(CHAIN_SIZE, chain_cells()).gate)


def test_spike_chain_codi_1bit():
    size = (8, 3, 3)
    n1, n2 = (1, 1, 1), (6, 1, 1)
    cells = {n1: (NEURON, E), (2, 1, 1): (AXON, W), (3, 1, 1): (AXON, W), (4, 1, 1): (AXON, W),
             (5, 1, 1): (DENDRITE, E), n2: (NEURON, N, 2), (6, 2, 1): (AXON, S)}
    path = [n1, (2, 1, 1), (3, 1, 1), (4, 1, 1), (5, 1, 1), n2, (6, 2, 1)]
    for exc, n2_fires in ((True, True), (False, False)):
        seg = {n2: (0, 0, bit(W) if exc else 0)}
        cfg, st_ = _state(size, "codi-1bit", cells, inputs=[n1], segments=seg)
        st_.burst([[3]], 1)
        hist = [st_.phenotype()] + _run(st_, [[0]], 7)
        for s, ph in enumerate(hist, start=1):
            sig = [cell_field(ph, size, "sig", c) for c in path]
            want = [0] * len(path)
            if s <= 5 or (n2_fires and s <= 7):
                want[s - 1] = 1
            assert sig == want, (exc, s)
        # excitatory: 2 + 1 fires (acc 0); inhibitory: 2 - 1 = 1, no fire
        assert cell_field(hist[-1], size, "acc", n2) == (0 if exc else 1)


def test_state_starts_from_the_given_phenotype():
    """SignalState continues from the acc and sig it is given (all zero after growth)."""
    cells = chain_cells(n2_acc=2)
    cells[AX[1]] = (AXON, W, 0, 1)           # a spike already on the second axon cell
    cfg, st_ = _state(CHAIN_SIZE, "cho-song", cells, inputs=[N1])
    hist = _run(st_, [[0]], 4)
    assert [cell_field(h, CHAIN_SIZE, "sig", AX[2]) for h in hist] == [1, 0, 0, 0]
    assert [cell_field(h, CHAIN_SIZE, "sig", DEND) for h in hist] == [0, 1, 0, 0]
    assert [cell_field(h, CHAIN_SIZE, "sig", N2) for h in hist] == [0, 0, 1, 0]
    assert [cell_field(h, CHAIN_SIZE, "sig", AX[1]) for h in hist] == [0, 0, 0, 0]


# --- channel sums -----------------------------------------------------------------------------

CHAIN_CHANNELS = [[N1], [AX[0], AX[1]], [N2_INH], [N2_EXC, N2_INH], [N2, DEND, (2, 0, 0)],
                  [AX[2]]]
# N1 driven with 3 fires on every step 1..12; axon x fires from step x+1; the dendrite from
# step 5; N2 gets +1 from step 6: acc 1, 2, fire(8), 1, 2, fire(11), 1; its axons follow one
# step later (steps 9 and 12), the -y one with -1.
CHAIN_TOTAL_12 = [12, 11 + 10, -2, 0, 2 + 8 + 0, 9]
CHAIN_FIRST_5 = [5, 4 + 3, 0, 0, 0 + 1 + 0, 2]
CHAIN_FIRST_4 = [4, 3 + 2, 0, 0, 0, 1]


def test_channel_sums_over_a_burst():
    cfg, st_ = _state(CHAIN_SIZE, "cho-song", chain_cells(), inputs=[N1], channels=CHAIN_CHANNELS)
    out = st_.burst([[3]], 12)
    assert out.shape == (1, 6)
    assert out[0].tolist() == CHAIN_TOTAL_12


def test_channel_sums_split_bursts_keep_state():
    cfg, st_ = _state(CHAIN_SIZE, "cho-song", chain_cells(), inputs=[N1], channels=CHAIN_CHANNELS)
    a = st_.burst([[3]], 5)
    b = st_.burst([[3]], 7)
    assert a[0].tolist() == CHAIN_FIRST_5
    assert b[0].tolist() == [t - f for t, f in zip(CHAIN_TOTAL_12, CHAIN_FIRST_5)]


def test_spike_in_flight_crosses_burst_boundary():
    cfg, st_ = _state(CHAIN_SIZE, "cho-song", chain_cells(n2_acc=2), inputs=[N1],
                      channels=[[DEND], [N2], [N2_EXC], [N2_INH], [N1]])
    first = st_.burst([[3]], 1)
    assert first[0].tolist() == [0, 0, 0, 0, 1]
    # steps 2..7 with no drive: the spike reaches the dendrite on step 5, N2 fires on
    # step 6 and its axons carry +1 / -1 on step 7
    second = st_.burst([[0]], 6)
    assert second[0].tolist() == [1, 1, 1, -1, 0]
    third = st_.burst([[0]], 5)
    assert third[0].tolist() == [0, 0, 0, 0, 0]


def test_zero_step_burst_changes_nothing():
    cfg, st_ = _state(CHAIN_SIZE, "cho-song", chain_cells(n2_acc=2), inputs=[N1],
                      channels=[[N1]])
    before = st_.phenotype()
    assert st_.burst([[3]], 0).tolist() == [[0]]
    assert st_.phenotype() == before


# --- dendrites --------------------------------------------------------------------------------

# Dendrite D at (2,2,2) with gate +x; four driven one-step sources around it:
#   P1 (1,2,2) gate +x: fires +1 into D (from -x)
#   P2 (2,3,2) gate -y: fires +1 into D (from +y)
#   M1 (2,1,2) gate -y: its opp(gate) axon direction is +y, so it fires -1 into D (from -y)
#   G1 (3,2,2) gate -x: fires +1 into D from D's own gate direction (+x): ignored
D_SIZE = (5, 5, 5)
D_CELL = (2, 2, 2)
D_SOURCES = [(1, 2, 2), (2, 3, 2), (2, 1, 2), (3, 2, 2)]


@pytest.mark.parametrize("drives, want", [
    ([0, 0, 0, 0], 0),
    ([3, 0, 0, 0], 1),
    ([3, 3, 0, 0], 1),          # +1 +1 clamps to +1
    ([0, 0, 3, 0], -1),
    ([3, 0, 3, 0], 0),          # +1 -1 cancel
    ([3, 3, 3, 0], 1),          # +1 +1 -1
    ([0, 0, 0, 3], 0),          # only the input from its own gate direction
    ([0, 0, 3, 3], -1),
])
def test_dendrite_clamp_cho_song(drives, want):
    cells = {D_CELL: (DENDRITE, E), D_SOURCES[0]: (NEURON, E), D_SOURCES[1]: (NEURON, S),
             D_SOURCES[2]: (NEURON, S), D_SOURCES[3]: (NEURON, W)}
    cfg, st_ = _state(D_SIZE, "cho-song", cells, inputs=D_SOURCES, channels=[[D_CELL]])
    ph1, ph2, ph3 = _run(st_, [drives], 3)
    assert cell_field(ph1, D_SIZE, "sig", D_CELL) == 0          # sources fire on step 1
    assert cell_field(ph2, D_SIZE, "sig", D_CELL) == want
    assert cell_field(ph3, D_SIZE, "sig", D_CELL) == want      # they keep firing
    for c, d in zip(D_SOURCES, drives):
        assert cell_field(ph2, D_SIZE, "sig", c) == (1 if d else 0)


@pytest.mark.parametrize("drives, want", [
    ([0, 0, 0, 0], 0),
    ([3, 0, 0, 0], 1),
    ([0, 3, 0, 0], 1),
    ([3, 3, 0, 0], 1),          # OR, not a sum
    ([3, 3, 3, 0], 1),
    ([0, 0, 0, 3], 0),          # from its own gate direction: ignored
])
def test_dendrite_or_codi(drives, want):
    # codi-1bit sources fire 1 into their single axon direction only
    cells = {D_CELL: (DENDRITE, E), D_SOURCES[0]: (NEURON, E), D_SOURCES[1]: (NEURON, S),
             D_SOURCES[2]: (NEURON, N), D_SOURCES[3]: (NEURON, W)}
    cfg, st_ = _state(D_SIZE, "codi-1bit", cells, inputs=D_SOURCES, channels=[[D_CELL]])
    out = st_.burst([drives], 4)
    # D carries its value on steps 2, 3, 4
    assert out[0].tolist() == [3 * want]
    assert cell_field(st_.phenotype(), D_SIZE, "sig", D_CELL) == want


def test_dendrite_emits_only_toward_its_gate():
    """A dendrite's value reaches the neuron at its gate, not a neuron on another side."""
    size = (5, 5, 5)
    src, dend, tgt, side = (1, 2, 2), (2, 2, 2), (3, 2, 2), (2, 3, 2)
    cells = {src: (NEURON, E), dend: (DENDRITE, E),
             tgt: (NEURON, N, 2), side: (NEURON, E, 2)}  # side listens to -y = the dendrite
    cfg, st_ = _state(size, "cho-song", cells, inputs=[src], channels=[[tgt], [side]])
    out = st_.burst([[3]], 3)   # src fires 1..3, dendrite +1 from step 2, tgt fires on step 3
    assert out[0].tolist() == [1, 0]
    assert cell_field(st_.phenotype(), size, "acc", side) == 2


def test_axon_copies_only_its_parent():
    size = (5, 3, 3)
    # axon (2,1,1) with parent -x (an axon fed by a firing neuron); a second firing neuron
    # at (2,2,1) aims its +1 at the axon from +y: not the parent, ignored
    cells = {(0, 1, 1): (NEURON, E), (1, 1, 1): (AXON, W), (2, 1, 1): (AXON, W),
             (2, 2, 1): (NEURON, S)}
    cfg, st_ = _state(size, "cho-song", cells, inputs=[(0, 1, 1), (2, 2, 1)],
                      channels=[[(2, 1, 1)]])
    assert st_.burst([[0, 3]], 4)[0].tolist() == [0]
    cfg, st_ = _state(size, "cho-song", cells, inputs=[(0, 1, 1), (2, 2, 1)],
                      channels=[[(2, 1, 1)]])
    # fed by its parent chain: +1 from step 3 on
    assert st_.burst([[3, 0]], 4)[0].tolist() == [2]


@pytest.mark.parametrize("preset, wraps", [("codi-1bit", True), ("cho-song", False),
                                           (CHO.replace(wrap_x=True), True)])
def test_signals_cross_a_wrapped_boundary_only(preset, wraps):
    """A neuron at x = X-1 firing toward +x reaches the neuron at x = 0 only with wrap_x."""
    size = (4, 3, 3)
    src, tgt = (3, 1, 1), (0, 1, 1)
    cfg, st_ = _state(size, preset, {src: (NEURON, E), tgt: (NEURON, N)}, inputs=[src],
                      segments={tgt: (0, 0, bit(W))})
    hist = _run(st_, [[3]], 3)
    assert [cell_field(h, size, "acc", tgt) for h in hist] == ([0, 1, 2] if wraps else [0, 0, 0])


def test_signals_never_wrap_in_z():
    size = (3, 3, 2)
    src, tgt = (1, 1, 1), (1, 1, 0)       # src fires toward +z, out of the top
    for preset in ("codi-1bit", CHO.replace(wrap_x=True, wrap_y=True)):
        cfg, st_ = _state(size, preset, {src: (NEURON, T), tgt: (NEURON, N)}, inputs=[src],
                          segments={tgt: (0, 0, 0x3F)})
        hist = _run(st_, [[3]], 3)
        # cho-song's opp(gate) axon aims -1 straight down at tgt; codi-1bit sends nothing
        want = [0, -1, -2] if preset != "codi-1bit" else [0, 0, 0]
        assert [cell_field(h, size, "acc", tgt) for h in hist] == want


# --- neurons ------------------------------------------------------------------------------------

NEU_SIZE = (3, 3, 3)
NEU = (1, 1, 1)


@pytest.mark.parametrize("drive, fires", [
    (0, [0, 0, 0, 0, 0, 0]),
    (1, [0, 0, 1, 0, 0, 1]),        # acc 1, 2 (== 2: no fire), 3 -> fire, reset to 0
    (2, [0, 1, 0, 1, 0, 1]),        # acc 2 (no fire), 4 -> fire
    (3, [1, 1, 1, 1, 1, 1]),
    (15, [1, 1, 1, 1, 1, 1]),
])
def test_neuron_threshold_and_reset(drive, fires):
    cfg, st_ = _state(NEU_SIZE, "cho-song", {NEU: (NEURON, E)}, inputs=[NEU])
    acc = 0
    for s, ph in enumerate(_run(st_, [[drive]], 6)):
        acc += drive
        want_fire = acc > 2
        if want_fire:
            acc = 0
        assert cell_field(ph, NEU_SIZE, "sig", NEU) == fires[s] == int(want_fire), s
        assert cell_field(ph, NEU_SIZE, "acc", NEU) == acc, s


def test_threshold_is_a_parameter():
    cfg, st_ = _state(NEU_SIZE, CHO.replace(threshold=4), {NEU: (NEURON, E)}, inputs=[NEU])
    sig = [cell_field(ph, NEU_SIZE, "sig", NEU) for ph in _run(st_, [[2]], 6)]
    assert sig == [0, 0, 1, 0, 0, 1]        # acc 2, 4 (== 4: no), 6 > 4 fires


def test_neuron_low_reset_through_inhibitory_axon():
    """A firing neuron puts -1 into its opp(gate) axon; the receiving neuron's acc goes down
    by one per step, -8 stays, -9 resets to 0."""
    size = (4, 3, 3)
    p, ax, n = (0, 1, 1), (1, 1, 1), (2, 1, 1)
    # p: gate -x (outside), so its only axon cell is the inhibitory one at +x
    cells = {p: (NEURON, W), ax: (AXON, W), n: (NEURON, N)}
    cfg, st_ = _state(size, "cho-song", cells, inputs=[p], channels=[[ax]])
    hist = _run(st_, [[3]], 13)
    assert [cell_field(h, size, "sig", ax) for h in hist] == [0] + [-1] * 12
    accs = [cell_field(h, size, "acc", n) for h in hist]
    # input -1 from step 3 on
    assert accs == [0, 0, -1, -2, -3, -4, -5, -6, -7, -8, 0, -1, -2]
    assert all(cell_field(h, size, "sig", n) == 0 for h in hist)


def test_neuron_ignores_input_from_its_axon_directions():
    size = (3, 3, 3)
    # n gate +x: axon directions +x and -x; a firing neighbour aims +1 at it from -x
    cells = {(0, 1, 1): (NEURON, E), (1, 1, 1): (NEURON, E)}
    cfg, st_ = _state(size, "cho-song", cells, inputs=[(0, 1, 1)])
    hist = _run(st_, [[3]], 4)
    assert [cell_field(h, size, "acc", (1, 1, 1)) for h in hist] == [0, 0, 0, 0]
    # the same neighbour from a dendrite direction (n gate +y) counts
    cells[(1, 1, 1)] = (NEURON, N)
    cfg, st_ = _state(size, "cho-song", cells, inputs=[(0, 1, 1)])
    hist = _run(st_, [[3]], 4)
    assert [cell_field(h, size, "acc", (1, 1, 1)) for h in hist] == [0, 1, 2, 0]
    assert [cell_field(h, size, "sig", (1, 1, 1)) for h in hist] == [0, 0, 0, 1]


def test_codi_neuron_listens_to_its_opp_gate_direction():
    """codi-1bit: a neuron's only axon direction is its gate; opp(gate) is a dendrite
    direction (cho-song ignores it, see above)."""
    size = (5, 3, 3)
    src, tgt = (1, 1, 1), (2, 1, 1)            # both gate +x; src fires into tgt's -x side
    cfg, st_ = _state(size, "codi-1bit", {src: (NEURON, E), tgt: (NEURON, E)},
                      inputs=[src], segments={tgt: (0, 0, 0x3F)})
    hist = _run(st_, [[3]], 4)
    assert [cell_field(h, size, "acc", tgt) for h in hist] == [0, 1, 2, 0]
    assert [cell_field(h, size, "sig", tgt) for h in hist] == [0, 0, 0, 1]


@pytest.mark.parametrize("sign, drives, accs, fires", [
    # S bit W (-x) set: excitatory from the left source; bit E clear: inhibitory from the right
    (bit(W, T), [3, 0], [0, 1, 2, 0, 1, 2, 0], [0, 0, 0, 1, 0, 0, 1]),
    (bit(W, T), [0, 3], [0, -1, -2, -3, -4, -5, -6], [0] * 7),
    (bit(W, T), [3, 3], [0, 0, 0, 0, 0, 0, 0], [0] * 7),
    (bit(W, E), [3, 3], [0, 2, 0, 2, 0, 2, 0], [0, 0, 1, 0, 1, 0, 1]),  # both excitatory
    (0, [3, 3], [0, -2, -4, -6, -8, 0, -2], [0] * 7),  # both inhibitory: -8 stays, -10 resets
])
def test_codi_sign_mask(sign, drives, accs, fires):
    size = (5, 3, 3)
    a, n, b = (1, 1, 1), (2, 1, 1), (3, 1, 1)
    cells = {a: (NEURON, E), n: (NEURON, N), b: (NEURON, W)}
    cfg, st_ = _state(size, "codi-1bit", cells, inputs=[a, b], segments={n: (0, 0, sign)})
    hist = _run(st_, [drives], len(accs))
    assert [cell_field(h, size, "acc", n) for h in hist] == accs
    assert [cell_field(h, size, "sig", n) for h in hist] == fires


def test_codi_sign_mask_long_inhibition_resets():
    size = (5, 3, 3)
    a, n, b = (1, 1, 1), (2, 1, 1), (3, 1, 1)
    cells = {a: (NEURON, E), n: (NEURON, N), b: (NEURON, W)}
    cfg, st_ = _state(size, "codi-1bit", cells, inputs=[a, b], segments={n: (0, 0, bit(W))})
    hist = _run(st_, [[0, 3]], 11)
    assert [cell_field(h, size, "acc", n) for h in hist] == [0, -1, -2, -3, -4, -5, -6, -7, -8, 0, -1]


def test_saturation_positive_with_large_drive_and_threshold():
    preset = CHO.replace(threshold=14)
    cfg, st_ = _state(NEU_SIZE, preset, {NEU: (NEURON, E)}, inputs=[NEU], drive_max=40)
    # 0 + 20 saturates at 15 > 14: fires (a wrapping 5-bit register would hold -12)
    assert [cell_field(h, NEU_SIZE, "sig", NEU) for h in _run(st_, [[20]], 3)] == [1, 1, 1]
    cfg, st_ = _state(NEU_SIZE, preset, {NEU: (NEURON, E)}, inputs=[NEU], drive_max=40)
    hist = _run(st_, [[14]], 4)
    # 14 (not > 14), 28 -> 15 fires, 14, fire
    assert [cell_field(h, NEU_SIZE, "acc", NEU) for h in hist] == [14, 0, 14, 0]
    assert [cell_field(h, NEU_SIZE, "sig", NEU) for h in hist] == [0, 1, 0, 1]


def test_saturation_negative_then_sum_saturated_once():
    """With the low reset moved to -16 the accumulator saturates at -16 and stays there;
    sat5 applies to the whole sum acc + s + drive."""
    preset = CHO.replace(reset_below=-16)
    p, n = (0, 1, 1), (1, 1, 1)
    cells = {p: (NEURON, W), n: (NEURON, N)}   # p fires -1 straight into n (from -x)
    cfg, st_ = _state(NEU_SIZE, preset, cells, inputs=[p, n])
    hist = _run(st_, [[3, 0]], 20)
    accs = [cell_field(h, NEU_SIZE, "acc", n) for h in hist]
    assert accs == [0] + [-k for k in range(1, 17)] + [-16, -16, -16]
    # step 21: p fired on step 20, so s = -1; drive 15: sat5(-16 - 1 + 15) = -2
    ph = _run(st_, [[0, 15]], 2)
    assert cell_field(ph[0], NEU_SIZE, "acc", n) == -2
    assert cell_field(ph[0], NEU_SIZE, "sig", n) == 0
    # step 22: p silent, -2 + 15 = 13 > 2 fires
    assert cell_field(ph[1], NEU_SIZE, "sig", n) == 1
    assert cell_field(ph[1], NEU_SIZE, "acc", n) == 0


# --- external input ------------------------------------------------------------------------------

def test_drives_ignored_on_non_neurons_after_growth():
    size = (5, 5, 5)
    seg = make_segments(size, {(2, 2, 2): (0, 1)})   # neuron, gate +x, no other growth
    inputs = [(3, 2, 2), (2, 3, 2), (0, 0, 0), (2, 2, 2)]   # axon, dendrite, blank, neuron
    cfg = MachineConfig(size, "cho-song", input_cells=inputs,
                        channels=[[c] for c in inputs])
    res = grow(cfg, seg)
    types = [cell_field(res.phenotype, size, "type", c) for c in inputs]
    assert types == [AXON, DENDRITE, BLANK, NEURON]
    st_ = SignalState(cfg, res.phenotype, seg)
    out = st_.burst([[15, 15, 15, 0]], 6)
    assert out[0].tolist() == [0, 0, 0, 0]
    ph = st_.phenotype()
    assert not ph.sig.any() and not ph.acc.any()
    # the neuron itself does take its drive: 1, 2, fire, 1, 2, fire; its axons follow
    out = st_.burst([[15, 15, 15, 1]], 6)
    assert out[0].tolist() == [1, 0, 0, 2]


def test_drives_apply_to_every_input_neuron_independently():
    size = (5, 3, 3)
    a, b = (0, 1, 1), (4, 1, 1)
    cfg, st_ = _state(size, "cho-song", {a: (NEURON, N), b: (NEURON, N)}, inputs=[a, b],
                      channels=[[a], [b], [a, b]])
    assert st_.burst([[1, 2]], 6)[0].tolist() == [2, 3, 5]
    assert st_.burst([[2, 0]], 4)[0].tolist() == [2, 0, 2]   # a: acc 0 -> 2, fire, 2, fire


# --- batches and selection ---------------------------------------------------------------------

def _chain_batch(drives_per_module):
    B_ = len(drives_per_module)
    ph = make_phenotype(CHAIN_SIZE, chain_cells())
    ph = machine.Phenotype(*(np.repeat(getattr(ph, f), B_, axis=0) for f in ("type", "gate", "acc", "sig")))
    cfg = MachineConfig(CHAIN_SIZE, "cho-song", input_cells=[N1], channels=CHAIN_CHANNELS)
    return cfg, SignalState(cfg, ph, np.zeros((B_, cfg.n_cells), np.uint16))


def test_batch_modules_are_independent():
    cfg, st_ = _chain_batch([3, 0, 3])
    out = st_.burst([[3], [0], [3]], 12)
    assert out[0].tolist() == CHAIN_TOTAL_12
    assert out[1].tolist() == [0] * 6
    assert out[2].tolist() == CHAIN_TOTAL_12


@pytest.mark.parametrize("keep", [[2, 0], [0], np.array([True, False, True]), [1, 2]])
def test_select_keeps_chosen_modules(keep):
    drives = [3, 2, 1]
    cfg, full = _chain_batch(drives)
    cfg, part = _chain_batch(drives)
    d = np.array(drives)[:, None]
    a_full = full.burst(d, 4)
    a_part = part.burst(d, 4)
    assert np.array_equal(a_part, a_full)           # two batches of the same chains
    idx = np.arange(3)[keep]
    part = part.select(keep)
    assert part.n_modules == idx.size
    b_full = full.burst(d, 8)
    b_part = part.burst(d[idx], 8)
    assert np.array_equal(b_part, b_full[idx])
    assert part.phenotype() == full.phenotype().select(idx)
    if 0 in idx.tolist():
        row = idx.tolist().index(0)       # module 0 is driven with 3: the hand-worked chain
        assert a_full[0].tolist() == CHAIN_FIRST_4
        assert b_part[row].tolist() == [t - f for t, f in zip(CHAIN_TOTAL_12, CHAIN_FIRST_4)]


def test_select_keeps_drives_for_direct_steps():
    """Drives set before select stay with their modules for later step() calls."""
    drives = np.array([[3], [2], [1]])
    cfg, full = _chain_batch([0, 0, 0])
    cfg, part = _chain_batch([0, 0, 0])
    full.set_drives(drives)
    part.set_drives(drives)
    part = part.select([2, 0])
    for _ in range(8):
        full.step()
        part.step()
    assert part.phenotype() == full.phenotype().select([2, 0])
    # module 0 (drive 3) fired on every step, module 2 (drive 1) on steps 3 and 6
    n1 = index(CHAIN_SIZE, *N1)
    assert part.phenotype().acc[:, n1].tolist() == [2, 0]


def test_select_twice_and_all():
    cfg, st_ = _chain_batch([0, 0, 0, 0])
    d = np.array([[3], [0], [1], [2]])
    ref = _chain_batch([0, 0, 0, 0])[1]
    st_.burst(d, 3)
    ref.burst(d, 3)
    a = st_.select([True, True, True, True]).select([3, 1, 2]).select([0, 2])
    out = a.burst(d[[3, 2]], 9)
    assert np.array_equal(out, ref.burst(d, 9)[[3, 2]])


def test_select_repeated_index_is_a_copy_or_refused():
    """An index array may repeat a module (numpy indexing semantics, as Phenotype.select and
    GrowthResult.select do); each copy must then behave as the original.  Refusing repeats
    with a CbmError would also be acceptable; silently breaking a copy is not."""
    cfg, st_ = _chain_batch([0, 0])
    try:
        two = st_.select([0, 0])
    except machine.CbmError:
        return
    out = two.burst([[3], [3]], 12)
    assert out.tolist() == [CHAIN_TOTAL_12, CHAIN_TOTAL_12]


# --- bad input ----------------------------------------------------------------------------------

def _two_module_state():
    cfg = MachineConfig((3, 3, 3), "cho-song", input_cells=[(1, 1, 1)], drive_max=7)
    ph = make_phenotype((3, 3, 3), {(1, 1, 1): (NEURON, E)})
    ph = machine.Phenotype(*(np.repeat(getattr(ph, f), 2, axis=0) for f in ("type", "gate", "acc", "sig")))
    return SignalState(cfg, ph, np.zeros((2, 27), np.uint16))


@pytest.mark.parametrize("drives", [
    [[0.5], [1]],                 # not an integer
    [[1], ["a"]],
    [[-1], [0]],                  # negative
    [[8], [0]],                   # above drive_max = 7
    [[1, 1], [1, 1]],             # wrong shape: two inputs
    [[1], [1], [1]],              # wrong shape: three modules
    [1, 1, 1],
])
def test_bad_drives(drives):
    st_ = _two_module_state()
    before = st_.phenotype()
    with pytest.raises(InputError, match="drive"):
        st_.burst(drives, 1)
    with pytest.raises(InputError, match="drive"):
        st_.set_drives(drives)
    assert st_.phenotype() == before


def test_drive_max_accepted_and_bad_steps():
    st_ = _two_module_state()
    st_.burst([[7], [0]], 1)
    ph = st_.phenotype()
    assert cell_field(ph, (3, 3, 3), "sig", NEU, b=0) == 1
    assert cell_field(ph, (3, 3, 3), "sig", NEU, b=1) == 0
    for steps in (-1, 1.5, "3"):
        with pytest.raises(InputError, match="steps"):
            st_.burst([[0], [0]], steps)


# --- properties on grown random modules -----------------------------------------------------------

@st.composite
def grown_population(draw, min_b=1, max_b=3):
    activity = draw(st.sampled_from(["fired", "input"]))
    kind = draw(st.sampled_from(["cho", "cho-wrap", "codi", "codi-dense"]))
    if kind == "cho":
        preset, size = CHO, draw(st.sampled_from([(4, 4, 3), (5, 3, 3), (3, 3, 2)]))
    elif kind == "cho-wrap":
        preset = CHO.replace(wrap_x=True, wrap_y=True)
        size = draw(st.sampled_from([(4, 4, 3), (3, 5, 2), (2, 3, 2), (1, 4, 2), (3, 1, 3)]))
    elif kind == "codi":
        preset, size = CODI, draw(st.sampled_from([(8, 8, 2), (8, 4, 4)]))
    else:
        preset, size = CODI.replace(seed_lattice=(2, 2, 1)), draw(st.sampled_from([(4, 4, 3), (6, 4, 2)]))
    n_cells = size[0] * size[1] * size[2]
    n_in = draw(st.integers(0, 4))
    inputs = draw(st.lists(st.integers(0, n_cells - 1), min_size=n_in, max_size=n_in, unique=True))
    X, Y, _ = size
    inputs = [(i % X, (i // X) % Y, i // (X * Y)) for i in inputs]
    chans = draw(st.lists(st.lists(st.integers(0, n_cells - 1), min_size=1, max_size=5, unique=True),
                          min_size=0, max_size=3))
    chans = [[(i % X, (i // X) % Y, i // (X * Y)) for i in ch] for ch in chans]
    cfg = MachineConfig(size, preset, input_cells=inputs, channels=chans, drive_max=3,
                        neuron_activity=activity)
    n = draw(st.integers(min_b, max_b))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    segs = random_chromosomes(cfg, n, seed, growth_bit_probability=draw(st.sampled_from([0.15, 0.3, 0.5])),
                              seed_probability=draw(st.sampled_from([0.1, 0.3, 0.6])))
    drives = draw(st.lists(st.lists(st.lists(st.integers(0, 3), min_size=cfg.n_inputs, max_size=cfg.n_inputs),
                                    min_size=n, max_size=n), min_size=30, max_size=30))
    return cfg, segs, np.array(drives, np.int64).reshape(30, n, cfg.n_inputs)


def _with_inputs_made_neurons(cfg, pheno):
    """Make most input cells neurons so that drives matter (types are then hand-made)."""
    t = pheno.type.copy()
    g = pheno.gate.copy()
    for k, i in enumerate(cfg.input_indices):
        if k % 3 != 2:
            t[:, i] = NEURON
            g[:, i] = (k * 5 + 1) % 6
    return machine.Phenotype(t, g, pheno.acc.copy(), pheno.sig.copy())


@settings(max_examples=50, deadline=None)
@given(grown_population())
def test_signaling_equals_spec_transcription(pop):
    cfg, segs, drives = pop
    pheno = _with_inputs_made_neurons(cfg, grow(cfg, segs).phenotype)
    st_ = SignalState(cfg, pheno, segs)
    Bn = segs.shape[0]
    state = [(pheno.type[b], pheno.gate[b], pheno.acc[b].astype(np.int64), pheno.sig[b].astype(np.int64))
             for b in range(Bn)]
    for k in range(30):
        out = st_.burst(drives[k], 1)
        ph = st_.phenotype()
        for b in range(Bn):
            t, g, a, s = state[b]
            drive_cells = np.zeros(cfg.n_cells, np.int64)
            drive_cells[cfg.input_indices] = drives[k, b]
            u = [0] * cfg.n_cells
            a, s = spec_signal_step(cfg.preset, cfg.size, t, g, a, s, segs[b], drive_cells, u)
            state[b] = (t, g, a, s)
            assert np.array_equal(ph.acc[b], a), (k, b)
            assert np.array_equal(ph.sig[b], s), (k, b)
            act = spec_activity(t, s, u if cfg.neuron_activity == "input" else None)
            want = [int(act[cfg.channel_indices(c)].sum()) for c in range(cfg.n_channels)]
            assert out[b].tolist() == want, (k, b)


@settings(max_examples=30, deadline=None)
@given(grown_population(2, 4))
def test_signaling_batch_equals_per_module(pop):
    cfg, segs, drives = pop
    pheno = _with_inputs_made_neurons(cfg, grow(cfg, segs).phenotype)
    batch = SignalState(cfg, pheno, segs)
    singles = [SignalState(cfg, pheno.module(b), segs[b:b + 1]) for b in range(segs.shape[0])]
    for burst_no, (k0, k1) in enumerate([(0, 7), (7, 8), (8, 30)]):
        # a burst uses one drive vector; take the first of its range
        out = batch.burst(drives[k0], k1 - k0)
        for b, one in enumerate(singles):
            o = one.burst(drives[k0, b:b + 1], k1 - k0)
            assert np.array_equal(o[0], out[b])
    ph = batch.phenotype()
    for b, one in enumerate(singles):
        assert one.phenotype() == ph.module(b)


@settings(max_examples=10, deadline=None)
@given(st.sampled_from(["cho-song", "codi-1bit"]), st.integers(0, 2 ** 32 - 1))
def test_same_seed_same_signaling(preset, seed):
    def run():
        cfg = MachineConfig((8, 8, 2), preset, input_cells=[(0, 0, 0), (4, 4, 0)],
                            channels=[[(1, 0, 0), (0, 1, 0)], [(5, 4, 0)]])
        segs = random_chromosomes(cfg, 3, seed, seed_probability=0.9)
        st_ = SignalState(cfg, grow(cfg, segs).phenotype, segs)
        return [st_.burst(np.full((3, 2), v), 10) for v in (1, 3, 0)], st_.phenotype()
    (a, pa), (b, pb) = run(), run()
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and pa == pb


# --- neuron_activity "input": a neuron output can be negative, zero or positive ----------------

def _signed_output_case(activity):
    """N1 (gate E) fires from its drive: +1 into its E axon, -1 into its W axon.  Neuron P,
    west of the W axon, receives the -1; neuron Q, east of the E axon, the +1; neuron Z, far
    away, nothing.  Channels: P, Z, Q (each a neuron with gate N, dendrites W E S T B)."""
    size = (7, 3, 1)
    cells = {(3, 1, 0): (NEURON, E), (2, 1, 0): (AXON, E), (4, 1, 0): (AXON, W),
             (1, 1, 0): (NEURON, N), (5, 1, 0): (NEURON, N), (0, 0, 0): (NEURON, N)}
    cfg = MachineConfig(size, "cho-song", input_cells=[(3, 1, 0)],
                        channels=[[(1, 1, 0)], [(0, 0, 0)], [(5, 1, 0)]], neuron_activity=activity)
    return cfg, SignalState(cfg, make_phenotype(size, cells), np.zeros(cfg.n_cells, np.uint16))


def test_a_neuron_output_counts_its_signed_input():
    cfg, st_ = _signed_output_case("input")
    out = st_.burst([[3]], 6)[0].tolist()
    assert out[0] < 0 and out[1] == 0 and out[2] > 0
    # the interface's motor command is motor_speed * sign(sum): -5, 0 and +5
    from host.robot.interface import BrainInterface
    assert BrainInterface().motor_commands(np.array([[out[0], out[1]], [out[2], out[1]]])).tolist() == \
        [[-5, 0], [5, 0]]


def test_with_fired_activity_the_same_neurons_count_only_firings():
    cfg, st_ = _signed_output_case("fired")
    out = st_.burst([[3]], 6)[0].tolist()
    assert out[0] >= 0 and out[1] == 0 and out[2] >= 0
