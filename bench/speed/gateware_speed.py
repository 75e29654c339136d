"""Simulation speed of the gateware: Amaranth's simulator against Verilator, same machine.

    python bench/speed/gateware_speed.py --quick      # 8x8x8 with 1 and 4 lanes, under a minute
    python bench/speed/gateware_speed.py              # also 2 and 8 lanes, more repeats

For each configuration one machine is simulated: a random chromosome is loaded and grown
(timed once), then bursts of signaling steps are timed, each burst a separate measurement;
the figures are medians over the bursts.  The same configuration and chromosome then run on
the generated Verilog compiled with Verilator (``host.device.verilator``; the compile is
timed apart and cached), driven through the same host protocol, with longer bursts so each
measurement lasts long enough; ``verilator_speedup`` is the ratio of the two signaling
rates, measured in this process.  "Cell updates" counts simulated cell updates
(N cells per pass); the hardware does ``N / pass_period`` of them per clock cycle
(``machine.timing``), which is printed too.  The last line is a JSON object;
``pysim_cycles_per_s`` is the 8x8x8, 1-lane signaling figure.
"""

import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

import numpy as np  # noqa: E402

from machine import Design, machine_config, random_chromosomes  # noqa: E402
from hdl.machine import Machine  # noqa: E402
from host.device.sim_driver import simulate  # noqa: E402


def bench(size, lanes, preset, repeats, steps):
    cfg = machine_config(size, preset)
    segs = random_chromosomes(cfg, 1, 2024, seed_probability=0.15)[0]
    t_build = time.perf_counter()
    machine = Machine(Design(cfg, lanes))
    tm = machine.timing
    out = {"size": size, "lanes": lanes, "preset": preset, "cells": cfg.n_cells,
           "pass_period": tm.pass_period, "hw_cell_updates_per_cycle": round(tm.cell_updates_per_cycle(), 3)}
    runs = []

    async def tb(ctx, drv):
        out["build_s"] = round(time.perf_counter() - t_build, 3)
        await drv.load_genotype(ctx, segs)
        t = time.perf_counter()
        r = await drv.grow(ctx)
        dt = time.perf_counter() - t
        out["grow_ticks"] = r.result.ticks
        out["grow_cycles_per_s"] = round(r.cycles / dt)
        drives = np.ones(cfg.n_inputs, np.int64)
        for _ in range(repeats):
            t = time.perf_counter()
            r = await drv.signal(ctx, drives, steps)
            runs.append((r.cycles, time.perf_counter() - t))

    simulate(machine, tb)
    rates = [c / dt for c, dt in runs]
    cps = statistics.median(rates)
    out["signal_cycles_per_s"] = round(cps)
    out["signal_cycles_per_s_runs"] = [round(r) for r in rates]
    out["cell_updates_per_s"] = round(cps * tm.cell_updates_per_cycle())
    out.update(bench_verilator(cfg, lanes, segs, repeats, steps * 100))
    out["verilator_speedup"] = round(out["verilator_cycles_per_s"] / cps, 1)
    return out


def bench_verilator(cfg, lanes, segs, repeats, steps):
    from host.device.protocol import Protocol
    from host.device.verilator import VerilatorTransport, _load, build_library
    t = time.perf_counter()
    lib = _load(build_library(Design(cfg, lanes)))
    out = {"verilator_build_s": round(time.perf_counter() - t, 2)}
    proto = Protocol(Design(cfg, lanes))
    tr = VerilatorTransport(lib)
    tr.transact(proto.load_genotype(segs))
    tr.transact(proto.grow())
    req = proto.signal(np.ones(cfg.n_inputs, np.int64), steps)
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        _, acc, done = tr.transact(req)
        rates.append((done - acc) / (time.perf_counter() - t))
    tr.close()
    out["verilator_cycles_per_s"] = round(statistics.median(rates))
    out["verilator_cycles_per_s_runs"] = [round(r) for r in rates]
    return out


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="8x8x8 with 1 and 4 lanes only (under a minute)")
    ap.add_argument("--preset", default="cho-song")
    args = ap.parse_args(argv)
    if args.quick:
        plan, repeats, steps = [1, 4], 5, 4
    else:
        plan, repeats, steps = [1, 2, 4, 8], 7, 4
    results = []
    t0 = time.perf_counter()
    for lanes in plan:
        r = bench("8x8x8", lanes, args.preset, repeats, steps)
        results.append(r)
        print(f"8x8x8 {args.preset}, {lanes} lane{'s' if lanes > 1 else ' '}: "
              f"{r['signal_cycles_per_s']:>6} cycles/s signaling (median of {repeats}), "
              f"{r['grow_cycles_per_s']:>6} cycles/s growing, "
              f"{r['cell_updates_per_s']:>7} cell updates/s simulated; hardware "
              f"{r['hw_cell_updates_per_cycle']} cell updates/cycle (pass {r['pass_period']} cycles)")
        print(f"    verilator: {r['verilator_cycles_per_s']:>9} cycles/s signaling (median of {repeats}; "
              f"build {r['verilator_build_s']} s) = {r['verilator_speedup']}x Amaranth's simulator")
    by_lanes = {r["lanes"]: r for r in results}
    summary = {
        "bench": "gateware",
        "simulators": "amaranth pysim, verilator",
        "python": benchlib.machine_info()["python"],
        "quick": args.quick,
        "pysim_cycles_per_s": by_lanes[1]["signal_cycles_per_s"],
        "pysim_cell_updates_per_s": by_lanes[1]["cell_updates_per_s"],
        "pysim_cycles_per_s_4_lanes": by_lanes[4]["signal_cycles_per_s"],
        "pysim_cell_updates_per_s_4_lanes": by_lanes[4]["cell_updates_per_s"],
        "verilator_cycles_per_s": by_lanes[1]["verilator_cycles_per_s"],
        "verilator_speedup": by_lanes[1]["verilator_speedup"],
        "verilator_cycles_per_s_4_lanes": by_lanes[4]["verilator_cycles_per_s"],
        "verilator_speedup_4_lanes": by_lanes[4]["verilator_speedup"],
        "wall_s": round(time.perf_counter() - t0, 1),
        "configs": results,
    }
    benchlib.print_result(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
