"""The whole machine against the golden model (emulator.grow, emulator.SignalState).

For random chromosomes: LOAD_GENOTYPE, GROW (ticks, stability and the whole phenotype),
STATUS, READ_PHENOTYPE, then bursts of signaling steps with changing random drives (at least
30 steps per chromosome); after every command the whole phenotype memory and (READ_OUTPUTS)
the channel sums are compared, and every command's cycle count with ``machine.timing``
(``done`` must rise exactly in the predicted cycle).  See ``gateware_check.check_machine``.

The default run uses fixed seeds (a few minutes); ``-m slow`` runs at least 1000 random
chromosomes over many random configurations.
"""

import zlib

import numpy as np
import pytest

from machine import MachineConfig
from machine.errors import ChromosomeError, ConfigError
from machine.presets import get_preset
from hdl.machine import Machine
from machine import face_centre_io, machine_config
from host.device.protocol import Protocol
from host.device.sim_driver import peek_phenotype, simulate

from gateware_check import check_machine, chromosomes_for, make_config
from machine import Design

CUSTOM = get_preset("codi-1bit").replace(
    name="custom", wrap_y=False, growth_schedule=((True, False), (False, True)),
    seed_lattice=(2, 2, 1), threshold=1, reset_below=-6, acc_bits=6, seed_probability=0.4)

# (size, preset, lanes, chromosomes, extra configuration)
CI_CASES = [
    ((4, 4, 4), "cho-song", 1, 2, {}),
    ((4, 4, 4), "codi-1bit", 1, 2, {}),
    ((6, 4, 5), "cho-song", 2, 2, {}),
    ((6, 4, 5), "codi-1bit", 3, 1, {}),
    ((8, 8, 8), "codi-1bit", 4, 1, {}),
    ((8, 8, 8), "cho-song", 4, 1, {}),
    ((5, 3, 2), CUSTOM, 1, 2, {"drive_max": 127}),
    ((6, 3, 4), "codi-1bit", 6, 2, {"max_growth_ticks": 6, "drive_max": 3}),
]


def _id(case):
    size, preset, lanes, n, extra = case
    name = preset if isinstance(preset, str) else preset.name
    return f"{'x'.join(map(str, size))}-{name}-L{lanes}" + "".join(f"-{k}{v}" for k, v in extra.items())


@pytest.mark.parametrize("case", CI_CASES, ids=_id)
def test_machine_matches_golden_model(case):
    size, preset, lanes, n, extra = case
    rng = np.random.default_rng(zlib.crc32(_id(case).encode()))
    cfg = make_config(size, preset, rng, **extra)
    chroms = np.concatenate([chromosomes_for(cfg, 1, rng, dense=bool(i % 2)) for i in range(n)])
    stats = check_machine(Design(cfg, lanes), chroms, rng, bursts=10, steps=(3, 4))
    assert all(s["steps"] >= 30 for s in stats)
    # the run exercised the machine: something grew and something was active
    assert sum(s["neurons"] for s in stats) > 0
    if extra.get("max_growth_ticks"):
        assert any(not s["stable"] for s in stats), "the tick limit was never reached"


# neuron_activity "input": (size, preset, lanes)
INPUT_CASES = [
    ((4, 4, 4), "cho-song", 1),
    ((4, 4, 4), "codi-1bit", 4),
    ((6, 4, 5), "cho-song", 3),
    ((6, 4, 5), "codi-1bit", 2),
    ((8, 4, 4), "codi-1bit", 4),
    ((6, 3, 4), "cho-song", 6),
]


@pytest.mark.parametrize("size,preset,lanes", INPUT_CASES,
                         ids=[f"{'x'.join(map(str, s))}-{p}-L{l}" for s, p, l in INPUT_CASES])
def test_machine_counts_neuron_input_like_the_golden_model(monkeypatch, size, preset, lanes):
    """neuron_activity "input": a channel's neurons add their signed input sum.  Besides
    random channels, one channel holds exactly the neurons that chromosome 0 grows (growth
    does not depend on the I/O layout), so its sum is negative when their inputs are, which
    the firing rule (>= 0) cannot give; the golden model's outputs are recorded to check
    that this happened and that the two rules differ on the run."""
    import gateware_check
    from emulator import SignalState, grow
    from machine.phenotype import NEURON

    rng = np.random.default_rng(zlib.crc32(f"input-{size}-{preset}-{lanes}".encode()))
    base = make_config(size, preset, rng).replace(neuron_activity="input")
    chroms = np.concatenate([chromosomes_for(base, 1, rng, dense=True) for _ in range(2)])
    X, Y, Z = size
    idx = np.flatnonzero(grow(base, chroms[0]).phenotype.type[0] == NEURON)
    assert idx.size > 0
    neurons = [(int(i % X), int(i // X % Y), int(i // (X * Y))) for i in idx]
    cfg = base.replace(channels=list(base.channels) + [neurons])

    seen = []          # (input-rule sums, firing-rule sums) of every burst, golden model

    class Recording(SignalState):
        def __init__(self, config, phenotype, segments):
            super().__init__(config, phenotype, segments)
            self._fired = SignalState(config.replace(neuron_activity="fired"), phenotype, segments)

        def burst(self, drives, steps):
            out = super().burst(drives, steps)
            seen.append((out[0].copy(), self._fired.burst(drives, steps)[0]))
            return out

    monkeypatch.setattr(gateware_check, "SignalState", Recording)
    stats = check_machine(Design(cfg, lanes), chroms, rng, bursts=10, steps=(3, 4))
    assert all(s["steps"] >= 30 for s in stats) and len(seen) == 20
    got = np.array([a for a, _ in seen])
    fired = np.array([f for _, f in seen])
    assert (got != fired).any(), "the input and firing rules agree on this run"
    # chromosome 0's neuron channel went negative: some neuron's input was negative
    assert got[:10, -1].min() < 0, got[:10, -1].tolist()


def test_machine_activity_is_nontrivial():
    """A dense chromosome in a small closed box: outputs must be non-zero somewhere."""
    rng = np.random.default_rng(5)
    cfg = make_config((4, 4, 3), "cho-song", rng, n_inputs=48, n_channels=2, channel_cells=24)
    chroms = chromosomes_for(cfg, 1, rng, dense=True)
    stats = check_machine(Design(cfg, 2), chroms, rng, bursts=8, steps=(4, 4))
    assert stats[0]["activity"] > 0


# --- bad input --------------------------------------------------------------------------

def test_lanes_must_divide_x():
    cfg = MachineConfig("6x4x2")
    with pytest.raises(ConfigError, match=r"lanes \(4\) must divide the box's X size \(6\)"):
        Machine(Design(cfg, 4))


@pytest.mark.parametrize("lanes", [0, -1, 1.5, True, "2"])
def test_lanes_must_be_a_positive_integer(lanes):
    with pytest.raises(ConfigError, match="lanes must be a positive integer"):
        Machine(Design(MachineConfig("4x4x4"), lanes))


def test_config_must_be_a_machine_config():
    with pytest.raises(ConfigError, match="config must be a MachineConfig, not dict"):
        Machine(Design({"size": "4x4x4"}, 1))


def test_size_zero_unknown_preset_and_outside_cell_are_refused():
    with pytest.raises(ConfigError, match="size must be positive in every dimension, not 0x4x4"):
        machine_config("0x4x4")
    with pytest.raises(ConfigError, match="unknown preset 'nope'"):
        machine_config("4x4x4", "nope")
    with pytest.raises(ConfigError, match=r"input_cells\[1\] \(4, 0, 0\) is outside the 4x4x4 box"):
        machine_config("4x4x4", input_cells=[(0, 0, 0), (4, 0, 0)])


def test_chromosome_of_the_wrong_size_is_refused_at_load():
    proto = Protocol(Design(machine_config("4x4x4"), 2))
    with pytest.raises(ChromosomeError, match="chromosome has 63 segments but the 4x4x4 box has 64 cells"):
        proto.load_genotype(np.zeros(63, np.uint16))
    with pytest.raises(ChromosomeError, match="wider than the segment width of 7 bits"):
        proto.load_genotype(np.full(64, 200, np.uint16))


def test_too_large_channel_is_refused():
    from machine.protocol import MAX_CHANNEL_CELLS, channel_bits
    assert MAX_CHANNEL_CELLS == 32768
    cells = [(x, y, z) for z in range(33) for y in range(33) for x in range(33)]
    ok = MachineConfig("33x33x33", channels=[cells[:32768]])
    assert channel_bits(ok) == 32
    cfg = ok.replace(channels=[cells[:32769]])
    with pytest.raises(ConfigError, match=r"channels\[0\] has 32769 cells; a channel may have at most 32768"):
        Machine(Design(cfg, 1))


@pytest.mark.parametrize("preset,amax,limit", [("cho-song", 4, 8191), ("codi-1bit", 5, 6553)])
def test_too_large_channel_is_refused_when_neurons_count_their_input(preset, amax, limit):
    # a neuron adds up to its number of dendrite directions a step: 4 (two axon directions)
    # or 5, and twice that in the first step after a written sig of -2; the channel's sum
    # over MAX_STEPS steps must still fit a signed 32-bit word
    from machine.protocol import MAX_STEPS, activity_max, channel_bits, max_channel_cells
    cells = [(x, y, z) for z in range(21) for y in range(21) for x in range(21)]
    ok = MachineConfig("21x21x21", preset, channels=[cells[:limit]], neuron_activity="input")
    assert activity_max(ok) == amax and max_channel_cells(ok) == limit
    assert activity_max(ok.replace(neuron_activity="fired")) == 1
    burst = (MAX_STEPS + 1) * amax
    assert channel_bits(ok) == 32 and burst * limit < 1 << 31 <= burst * (limit + 1)
    assert channel_bits(ok.replace(channels=[cells[:1]])) == burst.bit_length() + 1
    cfg = ok.replace(channels=[cells[:1], cells[:limit + 1]])
    with pytest.raises(ConfigError, match=rf"^channels\[1\] has {limit + 1} cells; a channel may have "
                       rf"at most {limit} so that its sum fits a 32-bit response word "
                       rf"\(neuron_activity 'input': a cell adds up to \+-{amax} a step, \+-{2 * amax} in "
                       rf"the first after WRITE_PHENOTYPE\)$"):
        Machine(Design(cfg, 1))


@pytest.mark.parametrize("preset", ["cho-song", "codi-1bit"])
def test_the_channel_bound_holds_the_golden_models_first_step_after_a_written_sig(preset):
    """The bound behind ``channel_bits`` and ``max_channel_cells``, from the golden model: a
    neuron's one-step input exceeds ``activity_max`` when its inputs hold a written sig of
    -2 (but never twice it), and stays within it once the rule has clipped every sig."""
    from emulator import SignalState, grow
    from machine.protocol import activity_max
    from machine.phenotype import NEURON
    cfg = MachineConfig("8x8x8", preset, neuron_activity="input")
    a, rng = activity_max(cfg), np.random.default_rng(5)
    X, Y, _ = cfg.size
    first, later = 0, 0
    for _ in range(24):
        segs = chromosomes_for(cfg, 1, rng)
        ph = grow(cfg, segs).phenotype
        ph.sig[...] = np.where(rng.random(ph.sig.shape) < 0.8, -2, 1)
        neurons = [(int(i % X), int(i // X % Y), int(i // (X * Y)))
                   for i in np.flatnonzero(ph.type[0] == NEURON)[:64]]
        if not neurons:
            continue
        st = SignalState(cfg.replace(channels=[[c] for c in neurons]), ph, segs)
        drives = np.zeros((1, cfg.n_inputs), np.int64)
        first = max(first, int(np.abs(st.burst(drives, 1)).max()))
        later = max(later, int(np.abs(st.burst(drives, 3)).max()))
    assert a < first <= 2 * a and later <= 3 * a


def test_machine_elaborates_once():
    from amaranth import Fragment
    m = Machine(Design(machine_config("2x2x2"), 1))
    Fragment.get(m, None)
    with pytest.raises(RuntimeError, match="a Machine elaborates once"):
        Fragment.get(m, None)


def test_machine_parameters_are_read_only():
    m = Machine(Design(machine_config("4x2x2"), 2))
    from amaranth import Fragment
    Fragment.get(m, None)
    assert m.lanes == 2 and m.words == 8 and m.config.size == (4, 2, 2)
    with pytest.raises(AttributeError):
        m.lanes = 1


def test_face_centre_io():
    inputs, channels, names = face_centre_io((8, 6, 4))
    assert inputs == [(0, 3, 2), (7, 3, 2), (4, 0, 2), (4, 5, 2)]
    assert channels == [[(4, 3, 3)], [(4, 3, 0)]] and names == ["left", "right"]
    inputs, channels, names = face_centre_io((1, 1, 1))
    assert inputs == [(0, 0, 0)] and channels == [[(0, 0, 0)]] and names == ["left"]


# --- slow: at least 1000 random chromosomes -------------------------------------------

def _random_geometry(rng):
    while True:
        size = tuple(int(v) for v in rng.integers(1, 9, 3))
        if 4 <= np.prod(size) <= 160:
            break
    divisors = [d for d in range(1, size[0] + 1) if size[0] % d == 0]
    lanes = int(rng.choice(divisors))
    preset = ["cho-song", "codi-1bit", CUSTOM][int(rng.integers(0, 3))]
    return size, preset, lanes


@pytest.mark.slow
@pytest.mark.parametrize("block", range(30))
def test_machine_random_slow(block):
    """30 blocks x 40 chromosomes = 1200 random cases, each block a random configuration."""
    rng = np.random.default_rng(1000 + block)
    size, preset, lanes = _random_geometry(rng)
    extra = {}
    if rng.random() < 0.3:
        extra["max_growth_ticks"] = int(rng.integers(1, 12))
    extra["drive_max"] = int(rng.choice([1, 3, 15, 127]))
    cfg = make_config(size, preset, rng, n_inputs=int(rng.integers(1, 30)),
                      n_channels=int(rng.integers(0, 4)), **extra)
    chroms = np.concatenate([chromosomes_for(cfg, 1, rng, dense=bool(i % 2)) for i in range(40)])
    check_machine(Design(cfg, lanes), chroms, rng, bursts=4, steps=(0, 6), readback=block % 5 == 0)


@pytest.mark.parametrize("read_stages,rule_stages", [(1, 1), (3, 3), (2, 0)])
def test_the_pipeline_depth_is_two_parameters(read_stages, rule_stages):
    """A design's read_stages and rule_stages change the gateware and the timing model
    together: the machine still matches the golden model, cycle for cycle."""
    rng = np.random.default_rng(40 + 4 * read_stages + rule_stages)
    cfg = make_config((4, 3, 2), "codi-1bit", rng)
    design = Design(cfg, 2, read_stages=read_stages, rule_stages=rule_stages)
    assert design.timing.pass_period == 12 + 6 + read_stages + rule_stages + 3
    check_machine(design, chromosomes_for(cfg, 1, rng, dense=True), rng, bursts=4, steps=(1, 3))


# --- directed: extreme neuron input sums through the whole machine ----------------------

def _extreme_cases(preset):
    """(gate, sign mask, acc, drive) of the centre neuron: the sum at both ends (codi-1bit:
    +-10 from five inhibitory / excitatory sides of -2; cho-song: -8), the accumulator
    and the drive at theirs."""
    p = get_preset(preset)
    if p.sign_mask:
        return [(0, 0, p.acc_min, 15), (5, 63, p.acc_min, 0), (2, 0, p.acc_max, 15),
                (3, 63, p.acc_max, 0)]
    return [(0, 0, p.acc_min, 15), (3, 0, p.acc_max, 0), (4, 0, p.acc_min, 0)]


@pytest.mark.parametrize("activity", ["fired", "input"])
@pytest.mark.parametrize("preset", ["cho-song", "codi-1bit"])
def test_extreme_neuron_input_sums_reach_the_channels(preset, activity):
    """A neuron in the centre of a 3x3x3 box, its six neighbours axons holding sig -2 (a
    written state; an axon sends it every way) whose parent is the neuron, the accumulator
    and drive at their ends:
    a 2-step burst's phenotype and channel sums (the neuron alone, and it with its
    neighbours) equal the golden model's, under both neuron activity rules (under "input"
    the channel adds the neuron's sum of +-10 / -8: the lane's registers must hold it)."""
    from emulator import SignalState
    from machine.phenotype import AXON, NEURON, Phenotype
    p = get_preset(preset)
    centre = (1, 1, 1)
    nbrs = [(2, 1, 1), (0, 1, 1), (1, 2, 1), (1, 0, 1), (1, 1, 2), (1, 1, 0)]     # nbr(c, d)
    cfg = MachineConfig((3, 3, 3), preset, input_cells=[centre], channels=[[centre], [centre] + nbrs],
                        neuron_activity=activity)
    N, c = cfg.n_cells, cfg.box.index(*centre)
    mach = Machine(Design(cfg, 3))
    seen, want = [], []
    plans = []
    for gate, sign, acc, drive in _extreme_cases(preset):
        t, g = np.zeros(N, np.uint8), np.zeros(N, np.uint8)
        a, s = np.zeros(N, np.int8), np.zeros(N, np.int8)
        for d, nb in enumerate(nbrs):
            i = cfg.box.index(*nb)
            t[i], g[i], s[i] = AXON, d ^ 1, -2          # the parent: the centre
        t[c], g[c], a[c] = NEURON, gate, acc
        pheno = Phenotype(t[None], g[None], a[None], s[None])
        segs = np.zeros(N, np.uint16)
        segs[c] = sign << 7 if p.sign_mask else 0
        plans.append((segs, pheno.words(p.acc_bits)[0], drive))
        st = SignalState(cfg, pheno, segs[None])
        out = st.burst(np.array([[drive]]), 2)[0]
        want.append((out.tolist(), st.phenotype().words(p.acc_bits)[0].tolist()))

    async def tb(ctx, drv):
        for segs, words, drive in plans:
            await drv.load_genotype(ctx, segs)
            await drv.write_phenotype(ctx, words)
            await drv.signal(ctx, [drive], 2)
            out = (await drv.read_outputs(ctx)).result
            seen.append((out.tolist(), peek_phenotype(ctx, mach).tolist()))

    simulate(mach, tb)
    for k, (got, exp) in enumerate(zip(seen, want)):
        assert got[1] == exp[1], f"case {k}: phenotype after the burst"
        assert got[0] == exp[0], f"case {k}: outputs {got[0]}, model {exp[0]}"
    # the rule reached its ends: with "input" the neuron's sums; with "fired" a firing
    first = [o[0] for o, _ in want]
    if activity == "input":
        assert min(first) == (-10 if p.sign_mask else -8) and (not p.sign_mask or max(first) == 10)
    else:
        assert max(first) >= 1


def test_a_written_minus_2_on_an_axon_ring_matches_the_golden_model():
    """Two axons across codi-1bit's x wrap, each the other's parent, both written with sig
    -2: after a step the golden model, the local rule and the gateware hold -1 in both (an
    axon's copy is clamped to -1..1, docs/model.md: the rule leaves a sig in -1..1, which
    the channel width assumes).  Found by this test: the local rule and the gateware used
    to copy the -2, and the ring kept it forever."""
    from emulator import SignalState
    from emulator.local_rule import reference_signal_step
    from machine.phenotype import AXON, Phenotype
    cfg = MachineConfig((2, 1, 1), "codi-1bit", channels=[[(0, 0, 0), (1, 0, 0)]])
    pheno = Phenotype(np.full((1, 2), AXON, np.uint8), np.array([[1, 0]], np.uint8),
                      np.zeros((1, 2), np.int8), np.full((1, 2), -2, np.int8))
    segs = np.zeros((1, 2), np.uint16)
    words = pheno.words()[0]
    local = reference_signal_step(cfg, pheno, segs, np.zeros(2, np.int64)).sig[0].tolist()
    st = SignalState(cfg, pheno, segs)
    want = st.burst(np.zeros((1, 0), np.int64), 1)[0].tolist()
    mach = Machine(Design(cfg, 1))
    seen = {}

    async def tb(ctx, drv):
        await drv.write_phenotype(ctx, words)
        await drv.signal(ctx, [], 1)
        seen["out"] = (await drv.read_outputs(ctx)).result.tolist()

    simulate(mach, tb)
    assert local == [-1, -1]                       # the local rule clamps too
    assert seen["out"] == want, (seen["out"], want)
