"""hdl.controller: the command state machine, seen through the machine's host streams.

Stream behaviour (a host that pauses between words and holds ``rsp.ready`` low), the answer
to an unknown opcode, ``busy``/``done``, the cycle counter, and the corner cases of the
commands (a burst of 0 steps, growing an all-zero genotype).
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from emulator import grow
from machine import protocol as proto
from hdl.machine import Machine
from host.device.protocol import Protocol
from machine.protocol import GrowAck
from host.device.sim_driver import peek_phenotype, simulate
from machine import Design, machine_config, random_chromosomes

from gateware_check import chromosomes_for, slow_transaction


def test_a_pausing_host_gets_the_same_answers():
    rng = np.random.default_rng(3)
    cfg = machine_config("4x4x2", "cho-song")
    cfg = cfg.replace(input_cells=[(x, y, 1) for x in range(4) for y in range(4)],
                      channels=[[(x, 0, 0) for x in range(4)], [(1, 1, 1), (2, 2, 1)]])
    segs = random_chromosomes(cfg, 1, rng, seed_probability=0.4)[0]
    mach = Machine(Design(cfg, 2))
    p = Protocol(mach.design)
    fast, slow = {}, {}

    async def session(ctx, run, out):
        out["info"] = await run(p.info())
        await run(p.load_genotype(segs))
        out["grow"] = await run(p.grow())
        out["pheno"] = await run(p.read_phenotype())
        await run(p.signal(np.full(cfg.n_inputs, 5), 6))
        out["outputs"] = await run(p.read_outputs())
        out["pheno2"] = await run(p.read_phenotype())
        st = await run(p.status())
        out["status"] = (st.ticks, st.stable, st.grown)

    async def tb(ctx, drv):
        async def run_fast(req):
            return (await drv.run(ctx, req)).result
        await session(ctx, run_fast, fast)

        async def run_slow(req):
            return await slow_transaction(ctx, mach, req, rng)
        await session(ctx, run_slow, slow)

    simulate(mach, tb)
    g = grow(cfg, segs)
    assert fast["grow"] == GrowAck(int(g.ticks[0]), bool(g.stable[0]))
    assert np.array_equal(fast["pheno"], g.phenotype.words()[0])
    for k in fast:
        a, b = fast[k], slow[k]
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, k
    assert np.abs(fast["outputs"]).sum() > 0


def test_unknown_opcode_gets_an_error_acknowledge():
    mach = Machine(Design(machine_config("2x2x2"), 1))
    p = Protocol(mach.design)
    seen = {}

    async def tb(ctx, drv):
        r = await drv.run(ctx, p.raw(0x7E, 5, ack_opcode=proto.OP_ERROR))
        seen["err"] = (r.packet, r.cycles)
        r = await drv.run(ctx, p.raw(0x00, ack_opcode=proto.OP_ERROR))
        seen["zero"] = r.packet
        r = await drv.info(ctx)                       # still answers afterwards
        seen["info"] = r.result

    simulate(mach, tb)
    assert seen["err"] == ([0xFF00007E], mach.timing.unknown())
    assert seen["zero"] == [0xFF000000]
    assert seen["info"] == Protocol(mach.design).expected_info()


def test_busy_and_done():
    mach = Machine(Design(machine_config("4x2x2"), 1))
    trace = []

    async def tb(ctx, drv):
        ctx.set(mach.rsp.ready, 1)
        ctx.set(mach.cmd.payload, proto.command_word(proto.OP_GROW))
        ctx.set(mach.cmd.valid, 1)
        for _ in range(mach.timing.grow(1) + 4):
            _, _, ready, busy, done = await ctx.tick().sample(mach.cmd.ready, mach.busy, mach.done)
            trace.append((ready, busy, done))
            if ready:
                ctx.set(mach.cmd.valid, 0)

    simulate(mach, tb)
    # a zero genotype grows nothing: one tick, stable
    accept = next(i for i, t in enumerate(trace) if t[0])
    done = [i for i, t in enumerate(trace) if t[2]]
    assert done == [accept + mach.timing.grow(1)]                  # one strobe, on time
    busy = [i for i, t in enumerate(trace) if t[1]]
    assert busy == list(range(accept + 1, done[0]))


def test_cycle_counter_counts_cycles_since_reset():
    mach = Machine(Design(machine_config("2x2x2"), 2))
    seen = []

    async def tb(ctx, drv):
        await drv.tick(ctx, 37)
        for _ in range(3):
            r = await drv.status(ctx)
            seen.append((r.result.cycles, r.accepted))
            await drv.tick(ctx, 5)

    simulate(mach, tb)
    assert seen[0] == (37, 37)
    assert all(c == a for c, a in seen)


def test_zero_step_burst_and_outputs_cleared():
    cfg = machine_config("4x4x4", "cho-song")
    cfg = cfg.replace(input_cells=[(x, y, z) for z in range(4) for y in range(4) for x in range(4)],
                      channels=[[(x, y, 2) for y in range(4) for x in range(4)]])
    segs = random_chromosomes(cfg, 1, 9, seed_probability=0.5)[0]
    mach = Machine(Design(cfg, 4))
    seen = {}

    async def tb(ctx, drv):
        await drv.load_genotype(ctx, segs)
        await drv.grow(ctx)
        await drv.signal(ctx, np.full(cfg.n_inputs, 7), 8)
        seen["busy"] = (await drv.read_outputs(ctx)).result
        before = peek_phenotype(ctx, mach)
        r = await drv.signal(ctx, np.zeros(cfg.n_inputs, int), 0)
        seen["k0"] = r.cycles
        seen["same"] = np.array_equal(before, peek_phenotype(ctx, mach))
        seen["zero"] = (await drv.read_outputs(ctx)).result

    simulate(mach, tb)
    assert seen["busy"][0] != 0
    assert seen["k0"] == mach.timing.signal(0) == cfg.n_inputs + 2
    assert seen["same"] and seen["zero"].tolist() == [0]


def test_status_grown_flag_and_growing_a_zero_genotype():
    cfg = machine_config("4x4x2", "codi-1bit")
    mach = Machine(Design(cfg, 2))
    seen = []

    async def tb(ctx, drv):
        seen.append((await drv.status(ctx)).result)
        r = await drv.grow(ctx)                      # the genotype memory starts all zero
        seen.append(r.result)
        seen.append((await drv.status(ctx)).result)
        await drv.load_genotype(ctx, np.zeros(cfg.n_cells, np.uint16))
        seen.append((await drv.status(ctx)).result)

    simulate(mach, tb)
    assert (seen[0].grown, seen[0].ticks) == (False, 0)
    assert seen[1] == GrowAck(4, True)          # one whole period of 4 ticks
    assert (seen[2].ticks, seen[2].stable, seen[2].grown) == (4, True, True)
    assert seen[3].grown is False


@pytest.mark.parametrize("activity", ["fired", "input"])
def test_grow_after_signal_leaves_the_last_bursts_sums(activity):
    """SIGNAL, GROW, READ_OUTPUTS (and GROW after GROW, a new genotype, a burst after the
    GROW): every answer equals the golden model's device (``EmulatorDevice``: READ_OUTPUTS
    gives the last burst's sums, a GROW changes none of them, its acc and sig end at 0).
    No other test reads the channels after a growth pass."""
    from host.device.emulator import EmulatorDevice
    rng = np.random.default_rng(12)
    cfg = machine_config("4x4x2", "cho-song")
    cells = [(x, y, z) for z in range(2) for y in range(4) for x in range(4)]
    cfg = cfg.replace(input_cells=cells[::2], channels=[cells, cells[1::3], [(1, 1, 0), (2, 2, 1)]],
                      neuron_activity=activity)
    segs = chromosomes_for(cfg, 2, rng, dense=True)
    d = [rng.integers(1, cfg.drive_max + 1, cfg.n_inputs) for _ in range(3)]
    script = [("load_genotype", segs[0]), ("grow",), ("signal", d[0], 5), ("read_outputs",),
              ("grow",), ("read_outputs",), ("read_phenotype",), ("grow",), ("read_outputs",),
              ("signal", d[1], 3), ("grow",), ("read_outputs",), ("load_genotype", segs[1]),
              ("grow",), ("read_outputs",), ("signal", d[2], 4), ("read_outputs",),
              ("read_phenotype",)]
    mach = Machine(Design(cfg, 2))
    got = []

    async def tb(ctx, drv):
        for name, *args in script:
            r = await getattr(drv, name)(ctx, *args)
            got.append(r.result)

    simulate(mach, tb)
    emu = EmulatorDevice(mach.design, 1)
    for (name, *args), g in zip(script, got):
        w = getattr(emu, name)(*[a if isinstance(a, int) else np.asarray(a)[None] for a in args])
        if name == "grow":
            assert (g.ticks, g.stable) == (int(w[0][0]), bool(w[1][0]))
        elif name in ("read_outputs", "read_phenotype"):
            assert np.array_equal(g, w[0]), (name, g.tolist(), w[0].tolist())
    # the sums after the GROWs were the bursts' own, and not zero
    outs = [g for (name, *_), g in zip(script, got) if name == "read_outputs"]
    assert np.abs(outs[0]).sum() > 0 and np.abs(outs[3]).sum() > 0
    assert np.array_equal(outs[0], outs[1]) and np.array_equal(outs[0], outs[2])


async def _counted(ctx, mach, request, cycle):
    """Send ``request`` and collect its packet, looking at every cycle (no sleeping on the
    machine's own counter): ``(packet, accepted, done, cycle)``, cycles counted here."""
    words, i, packet, accepted, done = list(request.words), 0, [], None, None
    ctx.set(mach.rsp.ready, 1)
    ctx.set(mach.cmd.payload, words[0])
    ctx.set(mach.cmd.valid, 1)
    while True:
        _, _, ready, rvalid, rdata, rdone = await ctx.tick().sample(
            mach.cmd.ready, mach.rsp.valid, mach.rsp.payload.as_value(), mach.done)
        if i < len(words) and ready:
            accepted = cycle if i == 0 else accepted
            i += 1
            ctx.set(mach.cmd.payload, words[i] if i < len(words) else 0)
            ctx.set(mach.cmd.valid, i < len(words))
        if rdone and done is None:
            done = cycle
        cycle += 1
        if rvalid:
            packet.append(rdata & 0xFFFFFFFF)
            if rdata >> 32:
                return packet, accepted, done, cycle


def test_status_upper_halves_past_2_to_the_32_cycles():
    """STATUS's upper halves (cycles[47:32], and accepted[47:32] | done[47:32] << 16 of the
    command before) with the cycle counter preset (test-only ``counter_init``) so that a
    GROW is accepted below ``H << 32 + 2**32`` and done above it: every field equals the
    preset plus the cycles counted by the testbench."""
    cfg = machine_config("2x2x2")
    p = Protocol(Design(cfg, 1))
    H = 0x1234
    seen = {}

    def build(init):
        mach = Machine(Design(cfg, 1), counter_init=init)

        async def tb(ctx):
            cycle = 0
            for name in ("status", "grow", "status", "info", "status"):
                req = getattr(p, name)()
                packet, acc, done, cycle = await _counted(ctx, mach, req, cycle)
                seen.setdefault(init, []).append((name, req.decode(packet), acc, done))
            await ctx.tick().repeat(3)
        return mach, tb

    # the GROW (the second command) is accepted 3 cycles before the low half wraps
    probe, tb = build(0)
    sim = Simulator(probe)
    sim.add_clock(1e-8)
    sim.add_testbench(tb)
    sim.run()
    grow_at = seen[0][1][2]
    init = (H << 32) + (1 << 32) - 3 - grow_at
    mach, tb = build(init)
    sim = Simulator(mach)
    sim.add_clock(1e-8)
    sim.add_testbench(tb)
    sim.run()
    runs = seen[init]
    assert [(n, a, d) for n, _, a, d in runs] == [(n, a, d) for n, _, a, d in seen[0]]
    for k in (2, 4):                                    # each STATUS after a command
        _, st, acc, _ = runs[k]
        _, _, prev_acc, prev_done = runs[k - 1]
        assert st.cycles == init + acc, (hex(st.cycles), hex(init + acc))
        assert (st.last_accepted, st.last_done) == (init + prev_acc, init + prev_done)
        assert st.cycles >> 32 == H + 1
    g = runs[1]
    assert (init + g[2]) >> 32 == H and (init + g[3]) >> 32 == H + 1    # the GROW straddles
    assert runs[0][1].cycles == init + runs[0][2] and runs[0][1].cycles >> 32 == H


@pytest.mark.parametrize("bad", [-1, 1 << 48, 1.0, True])
def test_counter_init_is_checked(bad):
    from machine.errors import ConfigError
    with pytest.raises(ConfigError, match="counter_init must be an integer in 0..281474976710655"):
        Machine(Design(machine_config("2x2x2"), 1), counter_init=bad)
