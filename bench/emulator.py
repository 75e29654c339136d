"""Emulator speed: cell updates per second for growth and signaling.

Workloads: a batch of 100 modules of 8x8x8 (cho-song, the evolution experiment's shape)
and one 24x24x24 module (codi-1bit, the CBM's module).  A growth cell update is one cell
of one module for one tick (the batch runs until its slowest module stops, and every
module's cells are updated on every tick it runs); a signaling cell update is one cell for
one step.  Figures are medians of several runs.  The last line printed is a JSON object.

    python bench/emulator.py [--quick]
"""

import argparse
import json
import os
import statistics
import sys
import time

# the repository first: this script's own name would otherwise shadow the ``emulator`` package
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np

from emulator import MachineConfig, random_chromosomes, grow, SignalState


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def bench(preset, size, batch, steps, repeats, seed=0):
    cfg = MachineConfig(size, preset)
    X, Y, Z = cfg.size
    face = [(0, y, z) for z in range(Z) for y in range(Y)]
    top = [(x, y, Z - 1) for y in range(Y) for x in range(X)]
    cfg = cfg.replace(input_cells=face, channels=[top])
    segs = random_chromosomes(cfg, batch, np.random.default_rng(seed))
    res = grow(cfg, segs)
    ticks = int(res.ticks.max())
    t_grow = _median_time(lambda: grow(cfg, segs), repeats)
    drives = np.ones((batch, cfg.n_inputs), np.int64)

    def signal():
        st = SignalState(cfg, res.phenotype, segs)
        st.burst(drives, steps)

    st = SignalState(cfg, res.phenotype, segs)
    t_setup = _median_time(lambda: SignalState(cfg, res.phenotype, segs), repeats)
    t_sig = _median_time(lambda: st.burst(drives, steps), repeats)
    cells = cfg.n_cells * batch
    return {
        "growth_ticks": ticks,
        "growth_s": t_grow,
        "growth_cups": cells * ticks / t_grow,
        "signal_steps": steps,
        "signal_s": t_sig,
        "signal_cups": cells * steps / t_sig,
        "signal_setup_s": t_setup,
        "neurons_mean": float(res.phenotype.counts()["neurons"].mean()),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (well under a minute)")
    args = ap.parse_args(argv)
    repeats = 21 if args.quick else 51
    steps = 500 if args.quick else 2000
    b = bench("cho-song", "8x8x8", 100, steps, repeats)
    print(f"cho-song 8x8x8 x 100 modules: growth {b['growth_ticks']} ticks in {b['growth_s'] * 1e3:.2f} ms "
          f"= {b['growth_cups']:.3g} cell updates/s; signaling {steps} steps in {b['signal_s'] * 1e3:.1f} ms "
          f"= {b['signal_cups']:.3g} cell updates/s (setup {b['signal_setup_s'] * 1e3:.1f} ms, "
          f"{b['neurons_mean']:.1f} neurons/module)")
    s = bench("codi-1bit", "24x24x24", 1, steps, repeats)
    print(f"codi-1bit 24x24x24 x 1 module: growth {s['growth_ticks']} ticks in {s['growth_s'] * 1e3:.2f} ms "
          f"= {s['growth_cups']:.3g} cell updates/s; signaling {steps} steps in {s['signal_s'] * 1e3:.1f} ms "
          f"= {s['signal_cups']:.3g} cell updates/s ({s['neurons_mean']:.0f} neurons)")
    out = {
        "signal_cups_batch": round(b["signal_cups"]),
        "growth_cups_batch": round(b["growth_cups"]),
        "signal_cups_single": round(s["signal_cups"]),
        "growth_cups_single": round(s["growth_cups"]),
        "repeats": repeats,
        "signal_steps": steps,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
