"""The resident brain (``hdl.resident`` in a ``ModuleArray(..., resident=True)``), in
Amaranth's simulator: random brains of one configuration (both presets, feedback loops,
fan-in, both modes, external inputs) grown on the array's modules, their table loaded
and run in BRAIN_RUNs against the golden model (``emulator.brain``): every channel's value
per brain step and every module's final state; every command's cycles against the timing
model (all three terms of the brain step's formula taken); a slow host; a new table;
refused tables and runs and what follows them; bad parameters."""

import numpy as np
import pytest
from amaranth import Cat
from amaranth.sim import Simulator

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator.brain as golden
# ------------------------------------------------------------------------------------------
from brain_cases import random_brain_dict, random_inputs
from hdl.modules import ModuleArray
from host.device.protocol import Protocol
from host.device.resident import brain_table
from host.device.sim_driver import MachineDriver
from machine import Design, MachineConfig, random_chromosomes
from machine import protocol as proto
from machine.brain import Brain
from machine.errors import ConfigError, InputError
from machine.protocol import Feed, brain_entry

#: ``random_brain_dict(seed, 3, 3, one_config=True)`` whose every module is active and
#: whose connections carry activity: 2 (three 2x2x2 cho-song, both modes, self-loops, 8
#: connections into 12 input cells), 31 (two 2x2x3 codi-1bit, both modes, a self-loop),
#: 36 (two 2x2x2 cho-song, neuron activity "input")
SEEDS = (2, 31, 36)


def _brain(seed):
    return Brain.from_dict(random_brain_dict(seed, 3, 3, one_config=True))


def _simulate(array, body):
    """Run ``await body(ctx, driver)`` against ``array`` (every command at full rate)."""
    sim = Simulator(array)
    sim.add_clock(1e-8)
    driver = MachineDriver(array)

    async def tb(ctx):
        await body(ctx, driver)

    sim.add_testbench(tb)
    sim.run()


class _Host:
    """Runs requests through the driver, checking each one's cycles against the model."""

    def __init__(self, ctx, driver, design):
        self.ctx, self.driver, self.p, self.t = ctx, driver, Protocol(design), design.timing

    async def __call__(self, req, cycles=None):
        r = await self.driver.run(self.ctx, req, max_cycles=200_000)
        if cycles is not None:
            assert r.cycles == cycles, f"{req.name}: {r.cycles} cycles, the model says {cycles}"
        self.last = r
        return r.result

    async def brain_status(self, of=None):
        """BRAIN_STATUS after the brain command ``of`` (default the last command): the
        accept and done cycles the testbench saw it take (the array's counter and the
        testbench's count cycles from the same start), no waits on a host at full rate;
        its own cycles the model's."""
        r = self.last if of is None else of
        st = await self(self.p.brain_status(), self.t.brain_status())
        assert (st.last_accepted, st.last_done, st.last_waits) == (r.accepted, r.done, 0)
        assert st.cycles == self.last.accepted
        return st

    async def grow(self, brain):
        p, t = self.p, self.t
        for k, mod in enumerate(brain.modules):
            await self(p.module(k))
            await self(p.load_genotype(mod.segments), t.load_genotype())
            g = await self(p.grow())
            assert (await self(p.status())).ticks == g.ticks

    async def states(self, brain):
        out = []
        for k in range(len(brain.modules)):
            await self(self.p.module(k))
            out.append(await self(self.p.read_phenotype(), self.t.read_phenotype()))
        return out


def _words(phenotypes, brain):
    return [ph.words(m.config.preset.acc_bits)[0] for ph, m in zip(phenotypes, brain.modules)]


@pytest.mark.parametrize("seed", SEEDS)
def test_random_brains_run_resident_as_on_the_golden_model_cycle_for_cycle(seed):
    brain = _brain(seed)
    cfg = brain.modules[0].config
    K, E, n = len(brain.modules), len(brain.inputs), 6
    design = Design(cfg, 2 if cfg.size[0] % 2 == 0 else 1)
    ext = random_inputs(brain, n, np.random.default_rng(seed))
    g = golden.BrainState(brain)
    want = golden.run_brain(brain, ext, n, channels=True, state=g)
    want_flat = np.concatenate(want.channels, 1)
    got = {}

    async def body(ctx, driver):
        h = _Host(ctx, driver, design)
        p, t = h.p, h.t
        await h.grow(brain)
        await h(p.brain_table(K, brain.steps, brain_table(brain), E), t.brain_table(K))
        await h.brain_status()
        # two runs continue one brain: 4 steps, then 2
        a = await h(p.brain_run(K, ext[:4]), t.brain_run(4, K, E, brain.steps))
        await h.brain_status()
        b = await h(p.brain_run(K, ext[4:]), t.brain_run(2, K, E, brain.steps))
        run = h.last
        await h(p.module(1))                # a brain status whatever came between
        await h(p.read_outputs())
        first = await h.brain_status(run)
        again = await h(p.brain_status())
        assert (again.last_accepted, again.last_done) == (first.last_accepted, first.last_done)
        got["values"] = np.concatenate([a, b])
        got["states"] = await h.states(brain)
        assert (await h(p.brain_run(K, ext[:0]), 1)).shape == (0, K * cfg.n_channels)   # at once
        await h.brain_status()              # timed too, right after a BRAIN_STATUS

    _simulate(ModuleArray(design, K, resident=True), body)
    np.testing.assert_array_equal(got["values"], want_flat)
    assert (want_flat != 0).any()
    for s, w in zip(got["states"], _words(g.phenotypes(), brain)):
        np.testing.assert_array_equal(s, w)


def _stream(array, words, n_packets, rng, slow_host=0.3, max_cycles=100_000):
    """Offer ``words`` with random gaps and take answers with random back-pressure; the
    ``n_packets`` response packets."""
    sim = Simulator(array)
    sim.add_clock(1e-8)
    out = []

    async def tb(ctx):
        cmd = Cat(array.cmd.payload, array.cmd.valid)
        cur, i, cycle = [], 0, 0
        offer = lambda: i < len(words) and rng.random() > 0.3
        on = offer()
        ctx.set(cmd, (words[i] | 1 << 32) if on else 0)
        take = rng.random() > slow_host
        ctx.set(array.rsp.ready, int(take))
        async for _, _, ready, rvalid, rdata in ctx.tick().sample(
                array.cmd.ready, array.rsp.valid, array.rsp.payload.as_value()):
            cycle += 1
            if on and ready:
                i += 1
            if rvalid and take:
                cur.append(rdata & 0xFFFFFFFF)
                if rdata >> 32:
                    out.append(cur)
                    cur = []
                    if len(out) == n_packets:
                        break
            assert cycle < max_cycles
            on = offer()
            ctx.set(cmd, (words[i] | 1 << 32) if on else 0)
            take = rng.random() > slow_host
            ctx.set(array.rsp.ready, int(take))

    sim.add_testbench(tb)
    sim.run()
    return out


def test_a_slow_host_gets_the_same_brain():
    """Gaps between the host's words (drives included) and answers taken late: the same
    values and states (the modules wait, nothing is lost or taken twice), and BRAIN_STATUS
    counts every cycle the host kept the unit waiting: ``done - accepted - waits`` is the
    model's count for the table and the run."""
    brain = _brain(SEEDS[0])
    cfg = brain.modules[0].config
    K, E, n = len(brain.modules), len(brain.inputs), 4
    design = Design(cfg, 1)
    p, rng = Protocol(design), np.random.default_rng(5)
    ext = random_inputs(brain, n, rng)
    g = golden.BrainState(brain)
    want = np.concatenate(golden.run_brain(brain, ext, n, channels=True, state=g).channels, 1)
    reqs = []
    for k, mod in enumerate(brain.modules):
        reqs += [p.module(k), p.load_genotype(mod.segments), p.grow()]
    reqs += [p.brain_table(K, brain.steps, brain_table(brain), E), p.brain_status(),
             p.brain_run(K, ext), p.brain_status()]
    for k in range(K):
        reqs += [p.module(k), p.read_phenotype()]
    packets = _stream(ModuleArray(design, K, resident=True), [w for r in reqs for w in r.words],
                      len(reqs), rng)
    res = [r.decode(pk) for r, pk in zip(reqs, packets)]
    np.testing.assert_array_equal(res[3 * K + 2], want)
    for s, w in zip(res[3 * K + 5::2], _words(g.phenotypes(), brain)):
        np.testing.assert_array_equal(s, w)
    t = design.timing
    for st, cycles in ((res[3 * K + 1], t.brain_table(K)),
                       (res[3 * K + 3], t.brain_run(n, K, E, brain.steps))):
        assert st.last_waits > 0                       # the slow host did keep it waiting
        assert st.last_done - st.last_accepted - st.last_waits == cycles


def test_a_new_table_starts_from_zero_values():
    """BRAIN_TABLE zeroes the previous values: the first brain step after it sees 0 from
    every connection (the modules' states carry on)."""
    brain = _brain(SEEDS[0])
    cfg = brain.modules[0].config
    K, E = len(brain.modules), len(brain.inputs)
    design = Design(cfg, 2)
    ext = random_inputs(brain, 6, np.random.default_rng(9))
    g = golden.BrainState(brain)
    a = golden.run_brain(brain, ext[:3], 3, channels=True, state=g)
    g.values = [np.zeros_like(v) for v in g.values]
    b = golden.run_brain(brain, ext[3:], 3, channels=True, state=g)
    want = np.concatenate([np.concatenate(a.channels, 1), np.concatenate(b.channels, 1)])
    got = []

    async def body(ctx, driver):
        h = _Host(ctx, driver, design)
        p, t = h.p, h.t
        await h.grow(brain)
        table = p.brain_table(K, brain.steps, brain_table(brain), E)
        await h(table, t.brain_table(K))
        got.append(await h(p.brain_run(K, ext[:3])))
        await h(table, t.brain_table(K))
        got.append(await h(p.brain_run(K, ext[3:]), t.brain_run(3, K, E, brain.steps)))

    _simulate(ModuleArray(design, K, resident=True), body)
    np.testing.assert_array_equal(np.concatenate(got), want)
    # the restart matters here: without it the fourth step differs
    g2 = golden.BrainState(brain)
    assert not np.array_equal(np.concatenate(golden.run_brain(brain, ext, 6, channels=True,
                                                              state=g2).channels, 1), want)


def _fed_brain(spec, K, steps, rng):
    """A brain of ``K`` modules of ``spec``: input 0 of module 0 an external input, every
    other input cell fed by a random channel (spike or clamp)."""
    cfg = MachineConfig.from_dict(spec)
    segs = random_chromosomes(cfg, K, rng, seed_probability=0.8)
    mods = [{"name": f"m{k}", **spec, "chromosome": {"segments": [int(v) for v in segs[k]]}}
            for k in range(K)]
    conns = []
    for k in range(K):
        for i in range(cfg.n_inputs):
            if (k, i) != (0, 0):
                src = int(rng.integers(K))
                conns.append({"from": {"module": f"m{src}", "channel": f"c{int(rng.integers(cfg.n_channels))}"},
                              "to": {"module": f"m{k}", "input": i},
                              "mode": "clamp" if rng.random() < 0.5 else "spike"})
    return Brain.from_dict({"format": "cbm-brain", "version": 1, "steps": steps, "modules": mods,
                            "connections": conns,
                            "inputs": [{"name": "x", "to": [{"module": "m0", "input": 0}]}],
                            "outputs": []})


_FOUR_IN = {"size": [2, 2, 1], "input_cells": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
            "channels": [[[0, 0, 0], [1, 1, 0]]], "channel_names": ["c0"], "drive_max": 3}
_ONE_IN = {"size": [2, 2, 1], "input_cells": [[0, 0, 0]],
           "channels": [[[0, 0, 0]], [[1, 1, 0]]], "channel_names": ["c0", "c1"], "drive_max": 3}


@pytest.mark.parametrize("spec,K,steps,term", [
    (_FOUR_IN, 4, 1, 0),       # the dispatch outlasts a burst: K*A + (K-1)*Q
    (_ONE_IN, 3, 2, 1),        # READ_OUTPUTS outlasts the stagger: A + B + (K-1)*Q
    (_FOUR_IN, 3, 3, 2),       # the stagger outlasts READ_OUTPUTS: K*A + B
])
def test_each_term_of_the_brain_step_formula(spec, K, steps, term):
    """Three small arrays, each where another term of ``Timing.brain_step``'s max is the
    largest: the run takes exactly the model's cycles, and gives the golden model's values."""
    rng = np.random.default_rng(K * 10 + steps)
    brain = _fed_brain(spec, K, steps, rng)
    cfg = brain.modules[0].config
    design = Design(cfg, 2)
    t = design.timing
    A, B, Q = cfg.n_inputs + 1, steps * t.pass_period, cfg.n_channels + 3
    terms = [K * A + (K - 1) * Q, A + B + (K - 1) * Q, K * A + B]
    assert max(terms) == terms[term] and terms.count(max(terms)) == 1
    assert t.brain_step(K, 1, steps) == 1 + Q + terms[term] + K * cfg.n_channels
    ext = random_inputs(brain, 5, rng)
    want = np.concatenate(golden.run_brain(brain, ext, 5, channels=True).channels, 1)
    got = []

    async def body(ctx, driver):
        h = _Host(ctx, driver, design)
        await h.grow(brain)
        await h(h.p.brain_table(K, steps, brain_table(brain), 1), t.brain_table(K))
        got.append(await h(h.p.brain_run(K, ext), t.brain_run(5, K, 1, steps)))

    _simulate(ModuleArray(design, K, resident=True), body)
    np.testing.assert_array_equal(got[0], want)


def test_refused_tables_and_runs():
    """A bad table word is refused with its index (and the table is not used: a run after
    it is refused, its drive words still taken); a run before any table is refused; every
    command after a refusal is answered as usual."""
    cfg = MachineConfig("2x2x1", input_cells=[(0, 0, 0), (1, 1, 0)], channels=[[(0, 0, 0)]],
                        drive_max=3)
    design = Design(cfg, 1)
    K, p = 2, Protocol(design)
    spike = lambda src, lvl=1: brain_entry(Feed.SPIKE, src, lvl)
    good = [brain_entry(Feed.EXTERNAL, 0), spike(1), brain_entry(Feed.CLAMP, 0), brain_entry(Feed.NONE)]

    def table(E, steps, entries):
        return p.raw(proto.OP_BRAIN_TABLE, E, [steps] + entries, ack_opcode=proto.OP_ERROR)

    def refused(index):
        return index << 8 | proto.OP_BRAIN_TABLE

    cases = [
        (table(1, 0, good), refused(0)),                                   # no signaling steps
        (table(1, 3, [good[0], spike(1, 4)] + good[2:]), refused(2)),      # a level over drive_max
        (table(1, 3, good[:2] + [spike(2)] + good[3:]), refused(3)),       # channel K*C
        (table(1, 3, good[:3] + [brain_entry(Feed.CLAMP, 7)]), refused(4)),
        (table(1, 3, good[:3] + [brain_entry(Feed.EXTERNAL, 1)]), refused(4)),  # input E
        (table(5, 3, good), refused(0xFFFF)),                              # E above K * n_in
        (table(1, 0, good[:1] + [spike(9, 9)] * 3), refused(0)),           # the first bad word
    ]
    seen = []

    async def body(ctx, driver):
        h = _Host(ctx, driver, design)
        run_refused = p.raw(proto.OP_BRAIN_RUN, 2, ack_opcode=proto.OP_ERROR)
        seen.append(await h(run_refused))                                   # no table yet
        seen.append(await h(p.info()))
        for req, _ in cases:
            seen.append(await h(req, 2 + K * cfg.n_inputs))
        # the last table (E = 1) was refused: a run takes its 2 drive words, then refuses
        seen.append(await h(p.raw(proto.OP_BRAIN_RUN, 2, [1, 1], ack_opcode=proto.OP_ERROR)))
        seen.append(await h(p.info()))
        seen.append(await h(p.brain_table(K, 3, good, 1), t_table))
        seen.append(await h(p.brain_run(K, [[1], [0]])))

    t_table = design.timing.brain_table(K)
    _simulate(ModuleArray(design, K, resident=True), body)
    assert seen[0] == proto.OP_BRAIN_RUN and seen[1] == proto.info_words(design)
    assert seen[2:2 + len(cases)] == [r for _, r in cases]
    assert seen[-4] == proto.OP_BRAIN_RUN and seen[-3] == proto.info_words(design)
    assert seen[-2] == 0 and seen[-1].shape == (2, K * cfg.n_channels)


def test_a_plain_array_answers_brain_commands_as_unknown():
    design = Design(MachineConfig("2x2x1"), 1)
    p = Protocol(design)
    seen = []

    async def body(ctx, driver):
        h = _Host(ctx, driver, design)
        seen.append(await h(p.raw(proto.OP_BRAIN_RUN, 0, ack_opcode=proto.OP_ERROR)))
        seen.append(await h(p.raw(proto.OP_BRAIN_STATUS, ack_opcode=proto.OP_ERROR)))

    _simulate(ModuleArray(design, 2), body)
    assert seen == [proto.OP_BRAIN_RUN, proto.OP_BRAIN_STATUS]


def test_bad_parameters_and_encodings_are_refused():
    design = Design(MachineConfig("2x2x1"), 1)
    with pytest.raises(ConfigError, match="^resident must be True or False, not 1$"):
        ModuleArray(design, 2, resident=1)
    cells = [(x, y, z) for z in range(5) for y in range(8) for x in range(8)]
    wide = MachineConfig("8x8x5", channels=[[c] for c in cells[:257]])
    with pytest.raises(ConfigError, match="^a resident array of 256 modules of 257 channels has "
                                          "65792 channels; at most 65536$"):
        ModuleArray(Design(wide, 1), 256, resident=True)
    p = Protocol(Design(MachineConfig("2x2x1", input_cells=[(0, 0, 0)], channels=[[(0, 0, 0)]],
                                      drive_max=1), 1))
    with pytest.raises(InputError, match="^a brain table of 2 modules of 1 input cells has 2 "
                                         "entries, not 1$"):
        p.brain_table(2, 3, [0], 0)
    with pytest.raises(InputError, match=r"^brain table entry 1 \(0x00020001\) is not an entry "
                                         r"of this table \(spike, source 2, level 0\)$"):
        p.brain_table(2, 3, [0, brain_entry(Feed.SPIKE, 2, 0)], 0)
    with pytest.raises(InputError, match="^steps must be an integer in 1..65535, not 0$"):
        p.brain_table(2, 0, [0, 0], 0)
    with pytest.raises(InputError, match=r"^brain drives must be in 0..1$"):
        p.brain_run(2, [[2]])
