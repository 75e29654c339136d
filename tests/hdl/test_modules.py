"""Several modules on one chip (``hdl.modules.ModuleArray``), in Amaranth's simulator.

The host sends one stream of commands for three modules without waiting for answers (with
random gaps in its words and random back-pressure on the responses); the answers must come
in the order sent, each module must give what the golden model gives for its own chromosome
(growth, channel sums, phenotype), its STATUS the timing model's cycle counts, and the
modules' bursts must overlap.  Also: MODULE's answers and refusals, and bad parameters."""

import numpy as np
import pytest
from amaranth.sim import Simulator
from amaranth import Cat

from emulator import SignalState, grow
from machine import protocol as proto
from hdl.modules import ModuleArray
from host.device.protocol import Protocol
from machine import Design, MachineConfig
from machine.errors import ConfigError
from gateware_check import chromosomes_for


def _run(array, words, n_packets, rng, gaps=True, max_cycles=30_000, slow_host=0.25):
    """Offer ``words`` back to back (with random gaps) and collect ``n_packets`` response
    packets (not taking a word with probability ``slow_host``); returns ``(packets, cycles,
    most modules busy at once)``."""
    sim = Simulator(array)
    sim.add_clock(1e-8)
    out = {}

    async def tb(ctx):
        cmd = Cat(array.cmd.payload, array.cmd.valid)
        busy = Cat(mach.busy for mach in getattr(array, "machines", [array]))
        packets, cur, i, cycle, most = [], [], 0, 0, 0

        def offer():
            on = i < len(words) and not (gaps and rng.random() < 0.2)
            ctx.set(cmd, (words[i] | 1 << 32) if on else 0)
            return on

        def take():
            on = not (gaps and rng.random() < slow_host)
            ctx.set(array.rsp.ready, int(on))
            return on

        offered, taking = offer(), take()
        async for _, _, ready, rvalid, rdata, busy_now in ctx.tick().sample(
                array.cmd.ready, array.rsp.valid, array.rsp.payload.as_value(), busy):
            cycle += 1
            most = max(most, bin(busy_now).count("1"))
            if offered and ready:
                i += 1
            if rvalid and taking:
                cur.append(rdata & 0xFFFFFFFF)
                if rdata >> 32:
                    packets.append(cur)
                    cur = []
                    if len(packets) == n_packets:
                        break
            assert cycle < max_cycles, f"{len(packets)} of {n_packets} answers in {cycle} cycles"
            offered, taking = offer(), take()
        out.update(packets=packets, cycles=cycle, most=most)

    sim.add_testbench(tb)
    sim.run()
    return out["packets"], out["cycles"], out["most"]


@pytest.mark.parametrize("preset,lanes", [("cho-song", 2), ("codi-1bit", 1)])
def test_three_modules_overlap_and_each_matches_the_golden_model(preset, lanes):
    cfg = MachineConfig("4x4x4", preset)
    design = Design(cfg, lanes)
    K = 3
    array = ModuleArray(design, K)
    p, timing, rng = Protocol(design), design.timing, np.random.default_rng(11)
    segs = chromosomes_for(cfg, K, rng)
    drives = rng.integers(0, cfg.drive_max + 1, (K, cfg.n_inputs))
    steps = [7, 5, 6]
    reqs = []                                        # (module or None, request)
    sel = lambda k: reqs.append((None, p.module(k)))
    for k in range(K):
        sel(k)
        reqs.append((k, p.load_genotype(segs[k])))
    for k in range(K):
        sel(k)
        reqs.append((k, p.grow()))
    for k in range(K):
        sel(k)
        reqs.append((k, p.signal(drives[k], steps[k])))
    for k in range(K):
        sel(k)
        reqs += [(k, p.status()), (k, p.read_outputs()), (k, p.read_phenotype())]
    reqs.append((None, p.raw(proto.OP_MODULE, K, ack_opcode=proto.OP_ERROR)))   # refused
    reqs.append((K - 1, p.read_outputs()))            # still module K - 1
    words = [w for _, r in reqs for w in r.words]
    packets, cycles, most = _run(array, words, len(reqs), rng)

    results = [r.decode(pk) for (_, r), pk in zip(reqs, packets)]
    # MODULE answers: the count for a good k, the refusal for k = K
    mods = [(r, res) for (k, r), res in zip(reqs, results) if k is None]
    assert all(res == K for r, res in mods[:-1])
    assert mods[-1][1] == K << 8 | proto.OP_MODULE
    got = {}
    for (k, r), res in zip(reqs, results):
        if k is not None:
            got.setdefault(k, []).append((r.name, res))
    for k in range(K):
        g = grow(cfg, segs[k][None])
        st = SignalState(cfg, g.phenotype, segs[k][None])
        out = st.burst(drives[k][None], steps[k])[0]
        names = [n for n, _ in got[k]]
        res = dict(got[k][:-1] if k == K - 1 else got[k])
        assert names[:6] == ["load_genotype", "grow", "signal", "status", "read_outputs",
                             "read_phenotype"]
        gr = res["grow"]
        assert (gr.ticks, gr.stable) == (int(g.ticks[0]), bool(g.stable[0])), f"module {k}"
        assert np.array_equal(res["read_outputs"], out), f"module {k} outputs"
        assert np.array_equal(res["read_phenotype"], st.phenotype().words(cfg.preset.acc_bits)[0]), \
            f"module {k} phenotype"
        s = res["status"]                          # the SIGNAL's cycles, as on a lone machine
        assert s.last_done - s.last_accepted - s.last_waits == timing.signal(steps[k]), f"module {k}"
    assert np.array_equal(got[K - 1][-1][1], SignalState(
        cfg, grow(cfg, segs[K - 1][None]).phenotype, segs[K - 1][None]).burst(
            drives[K - 1][None], steps[K - 1])[0])
    assert most == K                               # every module busy in the same cycle


def test_module_answers_and_a_lone_machine_refuses_module():
    from hdl.machine import Machine
    cfg = MachineConfig("4x4x4")
    design = Design(cfg, 1)
    p, rng = Protocol(design), np.random.default_rng(3)
    reqs = [p.info(), p.module(1), p.info(), p.raw(proto.OP_MODULE, 2, ack_opcode=proto.OP_ERROR),
            p.raw(proto.OP_MODULE, 255, ack_opcode=proto.OP_ERROR), p.status()]
    words = [w for r in reqs for w in r.words]
    packets, _, _ = _run(ModuleArray(design, 2), words, len(reqs), rng)
    res = [r.decode(pk) for r, pk in zip(reqs, packets)]
    assert res[0] == res[2] == list(proto.info_words(design))
    assert res[1] == 2 and res[3] == 2 << 8 | proto.OP_MODULE and res[4] == 2 << 8 | proto.OP_MODULE
    # a lone machine answers MODULE as an unknown command: no count
    packets, _, _ = _run(Machine(design), p.module(0).words, 1, rng)
    assert packets == [[proto.OP_ERROR << 24 | proto.OP_MODULE]]


def test_one_module_is_a_machine_with_module_zero():
    cfg = MachineConfig("4x4x4")
    design = Design(cfg, 2)
    p, rng = Protocol(design), np.random.default_rng(4)
    segs = chromosomes_for(cfg, 1, rng)[0]
    reqs = [p.load_genotype(segs), p.grow(), p.module(0), p.read_phenotype()]
    packets, _, _ = _run(ModuleArray(design, 1), [w for r in reqs for w in r.words], 4, rng)
    res = [r.decode(pk) for r, pk in zip(reqs, packets)]
    g = grow(cfg, segs[None])
    assert res[2] == 1
    assert np.array_equal(res[3], g.phenotype.words(cfg.preset.acc_bits)[0])


@pytest.mark.parametrize("kw,msg", [
    ({"modules": 0}, "modules must be an integer in 1..256, not 0"),
    ({"modules": 257}, "modules must be an integer in 1..256, not 257"),
    ({"modules": 2.0}, "modules must be an integer in 1..256, not 2.0"),
    ({"modules": 2, "order_depth": 1}, "order_depth must be an integer in 2..1024, not 1"),
])
def test_bad_parameters_are_refused(kw, msg):
    design = Design(MachineConfig("4x4x4"), 1)
    with pytest.raises(ConfigError, match=f"^{msg}$"):
        ModuleArray(design, **kw)


def test_a_bad_design_is_refused_with_the_machines_message():
    with pytest.raises(ConfigError, match="the machine needs a machine.Design, not str"):
        ModuleArray("4x4x4", 2)


def test_a_full_order_queue_holds_the_commands_back():
    # two entries only and a host that rarely takes a word: the queue fills, and every
    # command must still be answered, in order
    cfg = MachineConfig("4x4x4")
    design = Design(cfg, 2)
    p, rng = Protocol(design), np.random.default_rng(6)
    reqs = []
    for k in [0, 1, 2, 1, 0, 2, 2, 0, 1, 0]:
        reqs += [p.module(k), p.status(), p.info()]
    packets, _, _ = _run(ModuleArray(design, 3, order_depth=2), [w for r in reqs for w in r.words],
                         len(reqs), rng, slow_host=0.9)
    res = [r.decode(pk) for r, pk in zip(reqs, packets)]
    assert res[0::3] == [3] * 10 and all(r == list(proto.info_words(design)) for r in res[2::3])


def test_a_module_takes_its_data_words_without_bubbles():
    # a host that offers every word at once: the register in front of each module passes
    # one word a cycle, so the module waits for none (STATUS waits 0, the model's count)
    cfg = MachineConfig("4x4x4")
    design = Design(cfg, 2)
    p, timing, rng = Protocol(design), design.timing, np.random.default_rng(8)
    segs = chromosomes_for(cfg, 1, rng)[0]
    words = grow(cfg, segs[None]).phenotype.words(cfg.preset.acc_bits)[0]
    reqs = [p.module(1), p.load_genotype(segs), p.status(), p.write_phenotype(words), p.status()]
    packets, _, _ = _run(ModuleArray(design, 2), [w for r in reqs for w in r.words], len(reqs),
                         rng, gaps=False)
    res = [r.decode(pk) for r, pk in zip(reqs, packets)]
    for st, want in ((res[2], timing.load_genotype()), (res[4], timing.write_phenotype())):
        assert st.last_waits == 0 and st.last_done - st.last_accepted == want


def test_done_strobes_when_each_module_finishes():
    """``done`` of the array and of each module: a command's module raises it exactly in
    the cycle the timing model gives after the command word was accepted, also while its
    acknowledge waits behind another module's in the order queue (module 2's short burst
    ends during module 1's long one); the array's ``done`` is high in exactly the cycles
    some module's is (MODULE, answered by the array itself, raises none)."""
    cfg = MachineConfig("4x2x2")
    design = Design(cfg, 2)
    K, p, timing = 3, Protocol(design), design.timing
    array = ModuleArray(design, K)
    rounds = [[(1, p.signal([], 9), timing.signal(9)), (2, p.signal([], 2), timing.signal(2)),
               (0, p.signal([], 5), timing.signal(5))],
              [(0, p.grow(), timing.grow(1)), (2, p.signal([], 4), timing.signal(4)),
               (1, p.signal([], 1), timing.signal(1))]]
    want = {k: [] for k in range(K)}
    seen = {"array": [], **{k: [] for k in range(K)}}

    async def tb(ctx):
        ctx.set(array.rsp.ready, 1)
        cycle = 0
        dones = Cat(array.done, *(mach.done for mach in array.machines))
        for jobs in rounds:
            words, owner = [], []                # each word, and (module, model cycles) of a header
            for k, req, cycles in jobs:
                words += p.module(k).words + req.words
                owner += [None] + [(k, cycles)] + [None] * (len(req.words) - 1)
            i, packets = 0, 0
            ctx.set(Cat(array.cmd.payload, array.cmd.valid), words[0] | 1 << 32)
            while packets < 2 * len(jobs):
                _, _, ready, rvalid, rlast, d = await ctx.tick().sample(
                    array.cmd.ready, array.rsp.valid, array.rsp.payload.last, dones)
                if i < len(words) and ready:
                    if owner[i] is not None:
                        want[owner[i][0]].append(cycle + owner[i][1])
                    i += 1
                    ctx.set(Cat(array.cmd.payload, array.cmd.valid),
                            words[i] | 1 << 32 if i < len(words) else 0)
                for j, key in enumerate(["array", *range(K)]):
                    if d >> j & 1:
                        seen[key].append(cycle)
                packets += rvalid & rlast
                cycle += 1
                assert cycle < 5000

    sim = Simulator(array)
    sim.add_clock(1e-8)
    sim.add_testbench(tb)
    sim.run()
    for k in range(K):
        assert seen[k] == want[k], (k, seen[k], want[k])
    assert seen["array"] == sorted(c for k in range(K) for c in want[k])
    # module 2 finished its first burst before module 1, whose answer came first
    assert want[2][0] < want[1][0] and want[1][0] != want[0][0]
