"""Shared checks of the gateware against the golden model (used by several test modules).

``check_machine(design, chromosomes, ...)`` builds one ``Machine``, and for each
chromosome loads it, grows it and runs bursts of signaling steps with random drives; after
every command it compares the machine with ``emulator.grow`` / ``emulator.SignalState``
(whole phenotype memory, ticks, channel sums) and the command's cycle count with
``machine.timing``.  Any difference raises ``AssertionError`` naming the command.
"""

import numpy as np

from machine import MachineConfig, random_chromosomes
from emulator import SignalState, grow
from machine.presets import EARLIER_SEED_PROBABILITY, get_preset
from hdl.machine import Machine
from host.device.sim_driver import peek_phenotype, simulate


def random_io(size, rng, n_inputs, n_channels, channel_cells, extra_inputs=()):
    """Random distinct input cells (plus ``extra_inputs``) and random channels."""
    X, Y, Z = size
    N = X * Y * Z
    cells = [(i % X, (i // X) % Y, i // (X * Y)) for i in range(N)]
    extra = [tuple(int(v) for v in c) for c in extra_inputs]
    rest = [c for c in cells if c not in set(extra)]
    k = min(n_inputs, len(rest))
    picked = [rest[i] for i in rng.choice(len(rest), k, replace=False)] if k else []
    inputs = extra + picked
    channels = []
    for _ in range(n_channels):
        n = int(min(channel_cells, N))
        channels.append([cells[i] for i in rng.choice(N, n, replace=False)])
    return inputs, channels


def lattice_cells(size, preset):
    sx, sy, sz = get_preset(preset).seed_lattice
    X, Y, Z = size
    return [(x, y, z) for z in range(0, Z, sz) for y in range(0, Y, sy) for x in range(0, X, sx)]


def make_config(size, preset, rng, n_inputs=None, n_channels=3, channel_cells=None,
                max_growth_ticks=256, drive_max=15):
    """A configuration with many inputs (all seed-lattice cells when few) and channels."""
    X, Y, Z = size
    N = X * Y * Z
    lat = lattice_cells(size, preset)
    extra = lat if len(lat) <= 24 else []
    if n_inputs is None:
        n_inputs = max(1, N // 6)
    if channel_cells is None:
        channel_cells = max(1, N // 8)
    inputs, channels = random_io(size, rng, n_inputs, n_channels, channel_cells, extra)
    return MachineConfig(size, preset, input_cells=inputs, channels=channels,
                         max_growth_ticks=max_growth_ticks, drive_max=drive_max)


class Mismatch(AssertionError):
    pass


def _expect(cond, what):
    if not cond:
        raise Mismatch(what)


def check_machine(design, chromosomes, rng, bursts=10, steps=(1, 5), readback=True,
                  vcd=None, log=None):
    """Run every chromosome through one machine built for ``design``; returns a list of
    per-chromosome stats."""
    cfg = design.config
    mach = Machine(design)
    timing = mach.timing
    ab = cfg.preset.acc_bits
    stats = []
    rng = np.random.default_rng(rng)
    plans = []
    for segs in chromosomes:
        plan = []
        for _ in range(bursts):
            drives = rng.integers(0, cfg.drive_max + 1, cfg.n_inputs)
            # some bursts with all drives off or all at the maximum
            r = rng.random()
            if r < 0.1:
                drives[:] = 0
            elif r < 0.2:
                drives[:] = cfg.drive_max
            plan.append((drives, int(rng.integers(steps[0], steps[1] + 1))))
        plans.append(plan)

    async def tb(ctx, drv):
        r = await drv.info(ctx)
        _expect(r.result == drv.protocol.expected_info(), f"INFO {r.result}")
        _expect(r.cycles == timing.info(), f"INFO took {r.cycles} cycles, model {timing.info()}")
        for n, (segs, plan) in enumerate(zip(chromosomes, plans)):
            tag = f"chromosome {n}"
            r = await drv.load_genotype(ctx, segs)
            _expect(r.cycles == timing.load_genotype(),
                    f"{tag}: LOAD_GENOTYPE took {r.cycles} cycles, model {timing.load_genotype()}")
            _expect(_peek_geno(ctx, mach) == [int(v) for v in segs], f"{tag}: genotype memory")

            g = grow(cfg, segs)
            ticks, stable = int(g.ticks[0]), bool(g.stable[0])
            r = await drv.grow(ctx)
            grow_r = r
            _expect((r.result.ticks, r.result.stable) == (ticks, stable),
                    f"{tag}: GROW gave {r.result}, model ticks={ticks} stable={stable}")
            _expect(r.cycles == timing.grow(ticks),
                    f"{tag}: GROW took {r.cycles} cycles, model {timing.grow(ticks)}")
            want = g.phenotype.words(ab)[0]
            got = peek_phenotype(ctx, mach)
            _expect(np.array_equal(got, want),
                    f"{tag}: phenotype after GROW differs in {int((got != want).sum())} cells")

            r = await drv.status(ctx)
            _expect((r.result.ticks, r.result.stable, r.result.grown) == (ticks, stable, True),
                    f"{tag}: STATUS {r.result}")
            _expect(r.result.cycles == r.accepted, f"{tag}: STATUS cycle counter "
                    f"{r.result.cycles}, accepted in cycle {r.accepted}")
            _expect(r.cycles == timing.status(), f"{tag}: STATUS took {r.cycles} cycles")
            # the cycle counter latched when GROW was accepted and when its done rose
            _expect((r.result.last_accepted, r.result.last_done, r.result.last_waits)
                    == (grow_r.accepted, grow_r.done, 0),
                    f"{tag}: STATUS reports GROW at {r.result.last_accepted}..{r.result.last_done}, "
                    f"seen {grow_r.accepted}..{grow_r.done}")

            if readback:
                r = await drv.read_phenotype(ctx)
                _expect(np.array_equal(r.result, want), f"{tag}: READ_PHENOTYPE after GROW")
                _expect(r.cycles == timing.read_phenotype(),
                        f"{tag}: READ_PHENOTYPE took {r.cycles} cycles")

            st = SignalState(cfg, g.phenotype, segs[None])
            total_steps = 0
            for b, (drives, k) in enumerate(plan):
                want_out = st.burst(drives[None], k)[0]
                r = await drv.signal(ctx, drives, k)
                _expect(r.cycles == timing.signal(k),
                        f"{tag} burst {b}: SIGNAL {k} took {r.cycles} cycles, model {timing.signal(k)}")
                want = st.phenotype().words(ab)[0]
                got = peek_phenotype(ctx, mach)
                _expect(np.array_equal(got, want), f"{tag} burst {b}: phenotype after SIGNAL "
                        f"differs in {int((got != want).sum())} cells")
                r = await drv.read_outputs(ctx)
                _expect(np.array_equal(r.result, want_out),
                        f"{tag} burst {b}: outputs {r.result.tolist()}, model {want_out.tolist()}")
                _expect(r.cycles == timing.read_outputs(), f"{tag}: READ_OUTPUTS took {r.cycles}")
                _expect(np.array_equal(peek_phenotype(ctx, mach), want),
                        f"{tag} burst {b}: phenotype after READ_OUTPUTS")
                total_steps += k
            if readback:
                r = await drv.read_phenotype(ctx)
                _expect(np.array_equal(r.result, st.phenotype().words(ab)[0]),
                        f"{tag}: READ_PHENOTYPE after signaling")
            stats.append({"ticks": ticks, "stable": stable, "steps": total_steps,
                          "neurons": int((g.phenotype.type == 1).sum()),
                          "activity": int(np.abs(st.phenotype().sig).sum())})
        if log is not None:
            log["cycles"] = drv.cycle

    simulate(mach, tb, vcd=vcd)
    return stats


def _peek_geno(ctx, mach):
    from amaranth import Value
    L = mach.lanes
    bits = mach.config.preset.segment_bits
    out = []
    for i in range(mach.words):
        r = ctx.get(Value.cast(mach.geno_mem.data[i]))
        out.extend((r >> (l * bits)) & ((1 << bits) - 1) for l in range(L))
    return out


#: cho-song's neuron seed probability before docs/results.md measured 0.2 for the robot
#: experiment: the gateware tests (and bench/verify/mutations.py's check that they catch planted
#: bugs) were validated on modules drawn with it, so a preset carrying cho-song's default
#: draws with this value here and the tests keep their workload
VALIDATED_SEED_PROBABILITY = EARLIER_SEED_PROBABILITY["cho-song"]


def _seed_probability(cfg):
    p = cfg.preset.seed_probability
    return VALIDATED_SEED_PROBABILITY if p == get_preset("cho-song").seed_probability else p


def chromosomes_for(cfg, n, rng, dense=False):
    """Random chromosomes; ``dense``: more seeds and growth bits (busier phenotypes)."""
    p = _seed_probability(cfg)
    kw = dict(seed_probability=p)
    if dense:
        kw = dict(seed_probability=min(1.0, p * 3 + 0.1), growth_bit_probability=0.3)
    return random_chromosomes(cfg, n, rng, **kw)


async def slow_transaction(ctx, mach, request, rng, p_valid=0.5, p_ready=0.4):
    """Send a request with random gaps and random back-pressure; returns the packet."""
    words = list(request.words)
    i = 0
    packet = []
    offering = False
    while True:
        if not offering and i < len(words) and rng.random() < p_valid:
            ctx.set(mach.cmd.payload, words[i])
            ctx.set(mach.cmd.valid, 1)
            offering = True
        ready = int(rng.random() < p_ready)
        ctx.set(mach.rsp.ready, ready)
        _, _, c_ready, r_valid, r_payload = await ctx.tick().sample(
            mach.cmd.ready, mach.rsp.valid, mach.rsp.payload.as_value())
        if offering and c_ready:
            i += 1
            offering = False
            ctx.set(mach.cmd.valid, 0)
        if r_valid and ready:
            packet.append(r_payload & 0xFFFFFFFF)
            if r_payload >> 32:
                ctx.set(mach.rsp.ready, 0)
                return request.decode(packet)
