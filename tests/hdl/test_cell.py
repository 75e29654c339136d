"""hdl.cell.Cell against the reference rule (emulator.local_rule), case by case.

Every own type and gate (0..5) appears equally often; everything else (own acc and sig, the
six neighbours' type, gate, sig and growth mask, the sign mask, the drive, the growth tick)
is random.  Each case checks both phases at once (``grow_next``/``changed`` against
``growth_update``, ``signal_next`` against ``signal_update``) and the ``next`` multiplexer,
and ``inp_sum`` against the reference rule's neuron input sum (``neuron_input_sum`` below:
the terms of ``signal_update``, checked against its accumulator where nothing saturates).
"""

import numpy as np
import pytest
from amaranth import Cat, Fragment
from amaranth.sim import Simulator

from machine.errors import ConfigError
from emulator.local_rule import OPP, _axon_dirs, _bits, growth_update, signal_emission, signal_update
from machine.phenotype import pack_words, unpack_words, word_bits
from machine.presets import get_preset
from hdl.cell import Cell, MAX_STAGES, NEIGHBOUR_LAYOUT, state_layout
from machine.design import RULE_STAGES

CUSTOM = get_preset("cho-song").replace(
    name="custom", wrap_x=True, growth_schedule=((True, False), (False, True), (True, True)),
    seed_lattice=(2, 1, 1), threshold=1, reset_below=-4, acc_bits=6)


def random_cases(preset, n, rng, drive_max):
    """``n`` random cases: dict of arrays (own fields, (n, 6) neighbour fields, ...)."""
    p = preset
    own_type = np.arange(n) % 4
    own_gate = (np.arange(n) // 4) % 6
    c = {
        "type": own_type, "gate": own_gate,
        "acc": rng.integers(p.acc_min, p.acc_max + 1, n),
        "sig": rng.integers(-1, 2, n),
        "sign": rng.integers(0, 64, n),
        "n_type": rng.integers(0, 4, (n, 6)),
        "n_gate": rng.integers(0, 6, (n, 6)),
        "n_sig": rng.integers(-1, 2, (n, 6)),
        "n_grow": rng.integers(0, 64, (n, 6)),
        "drive": rng.integers(0, drive_max + 1, n),
        "tick": rng.integers(0, p.growth_period, n),
        "signal": rng.integers(0, 2, n),
    }
    # a tenth of the cases with 2-bit sig values outside {-1, 0, 1} (-2): the rule is
    # arithmetic on whatever the state word holds, and so is the gateware
    odd = rng.random(n) < 0.1
    c["n_sig"][odd] = rng.integers(-2, 2, (int(odd.sum()), 6))
    # a fifth with every neighbour a neuron, axon or dendrite, to crowd the growth counts
    busy = rng.random(n) < 0.2
    c["n_type"][busy] = rng.integers(1, 4, (int(busy.sum()), 6))
    return c


def expected(preset, c):
    # growth_update takes one tick for all its cases: group the cases by tick
    n = len(c["type"])
    new_type = np.empty(n, np.int64)
    new_gate = np.empty(n, np.int64)
    for t in range(preset.growth_period):
        sel = c["tick"] == t
        if sel.any():
            nt, ng = growth_update(preset, t, c["type"][sel], c["gate"][sel], c["n_type"][sel],
                                   c["n_gate"][sel], c["n_grow"][sel])
            new_type[sel], new_gate[sel] = nt, ng
    new_acc, new_sig = signal_update(preset, c["type"], c["gate"], c["acc"], c["sig"], c["sign"],
                                     c["n_type"], c["n_gate"], c["n_sig"], c["drive"])
    ab = preset.acc_bits
    grow_word = pack_words(new_type, new_gate, c["acc"], c["sig"], ab)
    sig_word = pack_words(c["type"], c["gate"], new_acc, new_sig, ab)
    return grow_word, sig_word, (new_type != c["type"]).astype(np.int64)


def neuron_input_sum(preset, c):
    """``s = sum_d w(d) * in[d]`` over the dendrite directions, from the reference rule's
    pieces (``signal_emission``, the axon directions, the sign mask), as ``signal_update``
    computes it for a neuron."""
    n = len(c["type"])
    em = signal_emission(preset, c["n_type"].reshape(-1), c["n_gate"].reshape(-1),
                         c["n_sig"].reshape(-1)).reshape(n, 6, 6)
    inp = em[:, np.arange(6), OPP]
    if preset.sign_mask:
        weight = np.where(_bits(c["sign"]), 1, -1)
    else:
        weight = np.ones((n, 6), np.int64)
    return np.where(_axon_dirs(preset, c["gate"]), 0, weight * inp).sum(1)


def _pack_inputs(preset, cell, c, i):
    """One case as the integer value of Cat(own, sign, nbr, tick_a, tick_d, drive, signal)."""
    ab = preset.acc_bits
    own = int(pack_words(c["type"][i], c["gate"][i], c["acc"][i], c["sig"][i], ab))
    nbr = 0
    for d in range(6):
        v = (int(c["n_type"][i, d]) | int(c["n_gate"][i, d]) << 2
             | (int(c["n_sig"][i, d]) & 3) << 5 | int(c["n_grow"][i, d]) << 7)
        nbr |= v << (13 * d)
    tick_a, tick_d = preset.growth_schedule[int(c["tick"][i])]
    v = own
    off = word_bits(ab)
    v |= int(c["sign"][i]) << off
    off += 6
    v |= nbr << off
    off += 6 * 13
    v |= int(tick_a) << off
    v |= int(tick_d) << (off + 1)
    v |= int(c["drive"][i]) << (off + 2)
    v |= int(c["signal"][i]) << (off + 2 + cell.drive_bits)
    return v


def run_cell(preset, c, drive_bits, stages=0, gaps=None):
    """Every case through a ``stages``-stage cell; ``gaps``: a random generator that puts
    cycles without a valid input (random data) between the cases."""
    cell = Cell(preset, drive_bits, stages)
    assert NEIGHBOUR_LAYOUT.size == 13
    inputs = Cat(cell.own.as_value(), cell.sign, cell.nbr.as_value(), cell.tick_a, cell.tick_d,
                 cell.drive, cell.signal)
    outputs = Cat(cell.grow_next.as_value(), cell.signal_next.as_value(), cell.next.as_value(),
                  cell.changed, cell.inp_sum)
    wb = word_bits(preset.acc_bits)
    n = len(c["type"])
    values = [_pack_inputs(preset, cell, c, i) for i in range(n)]
    got = []
    bad_flags = []

    if stages == 0 and gaps is None:
        async def tb(ctx):
            ctx.set(cell.valid, 1)
            for v in values:
                ctx.set(inputs, v)
                got.append(ctx.get(outputs))
    else:
        async def tb(ctx):
            stream = []
            for v in values:
                while gaps is not None and gaps.random() < 0.3:
                    stream.append((0, int(gaps.integers(0, 1 << 62)) | values[0]))
                stream.append((1, v))
            stream += [(0, 0)] * (stages + 1)
            for valid, v in stream:
                ctx.set(cell.valid, valid)
                ctx.set(inputs, v)
                out_valid, out, changed = ctx.get(cell.out_valid), ctx.get(outputs), ctx.get(cell.changed)
                if out_valid:
                    got.append(out)
                elif changed:
                    bad_flags.append(len(got))
                await ctx.tick()

    sim = Simulator(cell)
    if stages > 0:
        sim.add_clock(1e-6)
    sim.add_testbench(tb)
    sim.run()
    assert not bad_flags, f"changed raised without out_valid after {bad_flags[:3]} results"
    assert len(got) == n
    mask = (1 << wb) - 1
    ib = len(cell.inp_sum)
    g = np.array([[o & mask, (o >> wb) & mask, (o >> 2 * wb) & mask, (o >> 3 * wb) & 1,
                   (o >> (3 * wb + 1)) & ((1 << ib) - 1)] for o in got], np.int64)
    inp_sum = np.where(g[:, 4] >= 1 << (ib - 1), g[:, 4] - (1 << ib), g[:, 4])
    return g[:, 0], g[:, 1], g[:, 2], g[:, 3], inp_sum


def describe(preset, c, i):
    return {k: (v[i].tolist() if hasattr(v[i], "tolist") else v[i]) for k, v in c.items()}


@pytest.mark.parametrize("preset,drive_bits,n,stages", [
    ("cho-song", 4, 10_000, 0),
    ("codi-1bit", 4, 10_000, 0),
    (CUSTOM, 7, 4_000, 0),
    ("cho-song", 4, 3_000, RULE_STAGES),
    ("codi-1bit", 4, 3_000, RULE_STAGES),
    (CUSTOM, 7, 2_000, 1),
    ("codi-1bit", 5, 2_000, 3),
])
def test_cell_matches_local_rule(preset, drive_bits, n, stages):
    p = get_preset(preset)
    rng = np.random.default_rng({"cho-song": 11, "codi-1bit": 13, "custom": 17}[p.name] + stages)
    c = random_cases(p, n, rng, (1 << drive_bits) - 1)
    want_grow, want_sig, want_changed = expected(p, c)
    gaps = np.random.default_rng(stages) if stages > 0 else None
    got_grow, got_sig, got_next, got_changed, got_inp = run_cell(p, c, drive_bits, stages, gaps)
    # every type and gate was exercised
    assert {(t, g) for t, g in zip(c["type"], c["gate"])} == {(t, g) for t in range(4) for g in range(6)}
    for name, got, want in (("grow_next", got_grow, want_grow), ("signal_next", got_sig, want_sig),
                            ("changed", got_changed, want_changed)):
        bad = np.flatnonzero(got != want)
        assert bad.size == 0, (f"{p.name}: {name} differs in {bad.size} of {n} cases; first: "
                               f"{describe(p, c, bad[0])}, got {unpack_words(got[bad[:1]], p.acc_bits)}, "
                               f"want {unpack_words(want[bad[:1]], p.acc_bits)}")
    want_next = np.where(c["signal"] == 1, want_sig, want_grow)
    assert np.array_equal(got_next, want_next)
    # inp_sum: the neuron's input sum, whatever the cell's type (the sweep uses it for a neuron)
    want_inp = neuron_input_sum(p, c)
    bad = np.flatnonzero(got_inp != want_inp)
    assert bad.size == 0, (f"{p.name}: inp_sum differs in {bad.size} of {n} cases; first: "
                           f"{describe(p, c, bad[0])}, got {got_inp[bad[0]]}, want {want_inp[bad[0]]}")
    # the cases were not trivial: growth happened, neurons fired and reset, accumulators saturated
    t, g, a, s = unpack_words(want_sig, p.acc_bits)
    neuron = c["type"] == 1
    assert want_changed.sum() > n // 20
    assert (s[neuron] == 1).sum() > n // 100
    assert ((c["acc"] + c["drive"] > p.acc_max) & neuron).any()


def test_neuron_input_sum_is_the_reference_rules():
    """The test's ``neuron_input_sum`` is what ``signal_update`` integrates: for a neuron
    whose accumulator neither saturates, fires nor resets, acc' = acc + s + drive."""
    for name in ("cho-song", "codi-1bit"):
        p = get_preset(name)
        c = random_cases(p, 4000, np.random.default_rng(3), 15)
        c["n_sig"] = np.clip(c["n_sig"], -1, 1)
        c["type"][:] = 1
        s = neuron_input_sum(p, c)
        new_acc, _ = signal_update(p, c["type"], c["gate"], c["acc"], c["sig"], c["sign"],
                                   c["n_type"], c["n_gate"], c["n_sig"], c["drive"])
        a = c["acc"] + s + c["drive"]
        plain = (a >= p.reset_below) & (a <= p.threshold) & (a >= p.acc_min) & (a <= p.acc_max)
        assert plain.sum() > 500 and np.array_equal(new_acc[plain], a[plain])
        # legal states: |s| is at most the number of dendrite directions; negative sums occur
        assert 3 <= np.abs(s).max() <= 6 - (2 if p.dual_axon else 1) and (s < 0).any()


@pytest.mark.parametrize("stages", range(MAX_STAGES + 1))
@pytest.mark.parametrize("preset", ["cho-song", "codi-1bit"])
def test_inp_sum_is_the_neuron_input_sum_at_every_depth(preset, stages):
    p = get_preset(preset)
    rng = np.random.default_rng(100 + stages)
    c = random_cases(p, 600, rng, 15)
    gaps = np.random.default_rng(stages) if stages > 0 else None
    *_, got = run_cell(p, c, 4, stages, gaps)
    want = neuron_input_sum(p, c)
    assert np.array_equal(got, want)
    assert (want < 0).any() and (want > 1).any()


def test_state_layout_is_the_emulator_word():
    lay = state_layout(5)
    assert lay.size == word_bits(5) == 12
    assert [(name, f.offset, f.width) for name, f in lay] == [
        ("type", 0, 2), ("gate", 2, 3), ("sig", 5, 2), ("acc", 7, 5)]


@pytest.mark.parametrize("kw,msg", [
    (dict(preset="no-such"), "unknown preset 'no-such'"),
    (dict(preset=3), "preset must be a name"),
    (dict(drive_bits=0), "drive_bits must be an integer in 1..7, not 0"),
    (dict(drive_bits=8), "drive_bits must be an integer in 1..7, not 8"),
    (dict(stages=-1), "stages must be an integer in 0..3, not -1"),
    (dict(stages=4), "stages must be an integer in 0..3, not 4"),
    (dict(stages=2.0), "stages must be an integer in 0..3, not 2.0"),
])
def test_cell_refuses_bad_parameters(kw, msg):
    with pytest.raises(ConfigError, match=msg):
        Cell(**kw)


def test_cell_parameters_are_read_only():
    c = Cell("codi-1bit", 3, 2)
    Fragment.get(c, None)
    assert c.preset.name == "codi-1bit" and c.drive_bits == 3
    assert (c.stages, c.latency, MAX_STAGES) == (2, 2, 3)
    with pytest.raises(AttributeError):
        c.preset = get_preset("cho-song")


# --- directed extremes: the widest sums the state words can make ------------------------

def extreme_cases(preset, drive_max):
    """Cases that drive every sum of the rule to its ends: all six neighbours axons holding
    the same sig (-2, -1 or +1; an axon sends its sig every way, so every ``in[d]`` is that
    sig) around a neuron, dendrite and axon of every gate; for a neuron also every
    accumulator extreme and drive 0 or ``drive_max``, and (codi-1bit) the sign masks all
    inhibitory, all excitatory and alternating.  Random cases seldom reach these: they
    need a -2 (a written sig) on every side."""
    p = preset
    rows = []
    masks = (0, 63, 0b010101) if p.sign_mask else (0,)
    for gate in range(6):
        for s in (-2, -1, 1):
            for t in (2, 3):                       # axon, dendrite: acc and drive unused
                rows.append((t, gate, 0, 0, s, 0))
            for sign in masks:
                for acc in (p.acc_min, -1, 0, p.acc_max):
                    for drive in (0, drive_max):
                        rows.append((1, gate, acc, sign, s, drive))
    n = len(rows)
    t, g, a, sign, s, drive = (np.array(v, np.int64) for v in zip(*rows))
    return {
        "type": t, "gate": g, "acc": a, "sig": np.zeros(n, np.int64), "sign": sign,
        "n_type": np.full((n, 6), 2), "n_gate": np.tile(np.arange(6), (n, 1)),
        "n_sig": np.repeat(s[:, None], 6, 1), "n_grow": np.zeros((n, 6), np.int64),
        "drive": drive, "tick": np.zeros(n, np.int64), "signal": np.arange(n) % 2,
    }


@pytest.mark.parametrize("stages", range(MAX_STAGES + 1))
@pytest.mark.parametrize("preset,drive_bits", [("cho-song", 4), ("codi-1bit", 4), (CUSTOM, 7)])
def test_extreme_sums_match_the_local_rule(preset, drive_bits, stages):
    """The neuron's weighted sum (``inp_sum``, what a channel counts under neuron_activity
    "input"), the dendrite's sum, ``acc + drive`` and the accumulator's raw sum at their
    ends, at every pipeline depth: a register or term one bit too narrow wraps only here
    (codi-1bit's sum reaches +-10 with a -2 on five sides, cho-song's -8)."""
    p = get_preset(preset)
    drive_max = (1 << drive_bits) - 1
    c = extreme_cases(p, drive_max)
    want_grow, want_sig, want_changed = expected(p, c)
    got_grow, got_sig, got_next, _, got_inp = run_cell(
        p, c, drive_bits, stages, np.random.default_rng(stages) if stages else None)
    want_inp = neuron_input_sum(p, c)
    neuron = c["type"] == 1
    # the cases reach the ends: the neuron's sum, and acc + s + drive beyond both bounds
    lo, hi = (-10, 10) if p.sign_mask else (-8, 4)
    assert (want_inp[neuron].min(), want_inp[neuron].max()) == (lo, hi)
    raw = c["acc"] + want_inp + c["drive"]
    assert raw[neuron].max() == p.acc_max + hi + drive_max and raw[neuron].min() == p.acc_min + lo
    for name, got, want in (("grow_next", got_grow, want_grow), ("signal_next", got_sig, want_sig),
                            ("next", got_next, np.where(c["signal"] == 1, want_sig, want_grow)),
                            ("inp_sum", got_inp, want_inp)):
        bad = np.flatnonzero(got != want)
        assert bad.size == 0, (f"{p.name}, {stages} stages: {name} differs in {bad.size} of "
                               f"{len(got)} cases; first: {describe(p, c, bad[0])}, got "
                               f"{got[bad[0]]}, want {want[bad[0]]}")
    # the dendrite's clamp saw both signs (its sum reaches -10 with -2 on five sides)
    _, _, _, s = unpack_words(want_sig, p.acc_bits)
    dend = c["type"] == 3
    assert set(s[dend].tolist()) == {-1, 1}
