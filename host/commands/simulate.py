"""Run a chromosome through the gateware in Amaranth's simulator.

    cbm simulate CHROMOSOME [--lanes 2] [--steps 16] [--drives 1,0,1,1] [--vcd run.vcd]

Builds the machine for the chromosome's box and preset (``--size``/``--preset``, if given,
must match it) with the default face-centre I/O layout unless ``--input``/``--channel`` say
otherwise; loads the chromosome, grows it, runs ``--bursts`` bursts of ``--steps``
signaling steps with ``--drives`` (one value per input cell, or one value for all), and
prints the growth ticks, each burst's channel sums and the cycles each command took.  The
same run on the golden model (``emulator``) is compared with the machine: a mismatch is
reported and exits with status 1.  ``--vcd FILE`` writes a waveform of the host interface
(GTKWave, Surfer); it slows the simulation several times.
"""

import time

import numpy as np

from machine import Chromosome
from emulator import SignalState, grow
from machine.errors import InputError
from machine.files import atomic_output, check_output_file
from host.commands.options import add_machine_options, config_from_args, parse_lanes
from host.device.protocol import Protocol
from machine import Design


def configure(p):
    p.add_argument("chromosome", help="chromosome file (.json or .npz)")
    p.add_argument("--size", default=None, help="box size XxYxZ (default: the chromosome's)")
    add_machine_options(p, size_default=None, preset_default=None)
    p.add_argument("--steps", default="16", help="signaling steps per burst (default 16)")
    p.add_argument("--bursts", default="1", help="number of bursts (default 1)")
    p.add_argument("--drives", default="1",
                   help="drive of each input cell, comma-separated, or one value for all (default 1)")
    p.add_argument("--vcd", default=None, metavar="FILE", help="write a waveform (VCD) to FILE")


def _ints(text, name):
    try:
        return [int(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{name} must be comma-separated integers, not {text!r}") from None


def main(args):
    from hdl.machine import Machine  # Amaranth is imported only when needed
    from host.device.sim_driver import peek_phenotype, simulate

    chrom = Chromosome.load(args.chromosome)
    if args.preset is None:
        args.preset = chrom.preset
    cfg = config_from_args(args, args.size if args.size is not None else chrom.size)
    segs = chrom.check_config(cfg)
    lanes = parse_lanes(args.lanes)
    (steps,) = _ints(args.steps, "--steps") or [None]
    (bursts,) = _ints(args.bursts, "--bursts") or [None]
    if steps is None or bursts is None or bursts < 1:
        raise InputError("--steps and --bursts must be integers (bursts at least 1)")
    drives = _ints(args.drives, "--drives")
    if len(drives) == 1 and cfg.n_inputs != 1:
        drives = drives * cfg.n_inputs
    request = Protocol(Design(cfg, lanes)).signal(drives, steps)   # validates lanes, drives, steps
    if args.vcd:
        check_output_file(args.vcd, "--vcd", error=InputError)
    machine = Machine(Design(cfg, lanes))
    X, Y, Z = cfg.size
    print(f"{args.chromosome}: {X}x{Y}x{Z} {cfg.preset.name}; machine with {lanes} "
          f"lane{'s' if lanes > 1 else ''}, {cfg.n_inputs} inputs, {cfg.n_channels} channels")

    # the golden model's run
    g = grow(cfg, segs)
    st = SignalState(cfg, g.phenotype, segs[None])
    want_out = [st.burst(np.array(drives)[None], steps)[0] for _ in range(bursts)]
    want_pheno = st.phenotype().words(cfg.preset.acc_bits)[0]

    log = {}

    async def run(ctx, drv):
        r = await drv.load_genotype(ctx, segs)
        log["load"] = r.cycles
        log["grow"] = await drv.grow(ctx)
        log["bursts"] = []
        for _ in range(bursts):
            s = await drv.run(ctx, request)
            o = await drv.read_outputs(ctx)
            log["bursts"].append((s.cycles, o.result))
        log["pheno"] = peek_phenotype(ctx, machine)
        log["cycles"] = drv.cycle

    t0 = time.perf_counter()
    if args.vcd:
        with atomic_output(args.vcd) as tmp:    # the waveform appears whole, or not at all
            simulate(machine, run, vcd=tmp)
    else:
        simulate(machine, run)
    dt = time.perf_counter() - t0

    gr = log["grow"]
    print(f"growth: {gr.result.ticks} ticks, "
          f"{'stable' if gr.result.stable else 'stopped at the tick limit'} ({gr.cycles} cycles)")
    names = cfg.channel_names
    mismatch = []
    if (gr.result.ticks, gr.result.stable) != (int(g.ticks[0]), bool(g.stable[0])):
        mismatch.append("growth ticks")
    for b, (cycles, out) in enumerate(log["bursts"]):
        vals = ", ".join(f"{n}={int(v)}" for n, v in zip(names, out)) or "(no channels)"
        print(f"burst {b}: {steps} steps, drives {drives}: {vals} ({cycles} cycles)")
        if not np.array_equal(out, want_out[b]):
            mismatch.append(f"burst {b} outputs (model {want_out[b].tolist()})")
    if not np.array_equal(log["pheno"], want_pheno):
        mismatch.append(f"final phenotype ({int((log['pheno'] != want_pheno).sum())} cells)")
    print(f"simulated {log['cycles']} cycles in {dt:.2f} s ({log['cycles'] / dt:.0f} cycles/s)")
    if args.vcd:
        print(f"waveform: {args.vcd}")
    if mismatch:
        print(f"golden model: MISMATCH in {'; '.join(mismatch)}")
        return 1
    print("golden model: match (ticks, outputs, phenotype)")
    return 0
