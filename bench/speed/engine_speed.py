"""CoDi speed, compiled engine and numpy golden model side by side: cell updates per second.

Workloads (one process, one thread; the figures of both models are measured in the same run
on the same chromosomes):

- ``batch``: 100 modules of 8x8x8, cho-song (the evolution experiment's shape);
- ``24``: one 24x24x24 module, codi-1bit (the CBM's module);
- ``16``: one 16x16x16 module, codi-1bit;
- ``batch_codi``: 100 modules of 8x8x8, codi-1bit.

The engine's signaling is the state ``engine.SignalState`` picks: the bit-parallel one
(``engine.bitplane``) for codi-1bit, the byte kernel for cho-song (its signals are -1/0/1);
for codi-1bit the byte kernel (``kernel="bytes"``, the previous engine) is timed too
(``bytes``), so the bit kernel's gain over it is measured in the same run, and, where
numba has more than one thread (``NUMBA_NUM_THREADS``), the bit state with its chunks of
modules on the threads (``threads``: ``BitSignalState(parallel=True)``, as ``engine.brain``
runs it; one module is one chunk, so only the batches can gain).

Inputs are the x = 0 face (all driven with 1, so no module's neurons rest and the bit
kernel skips no chunk as quiet: these are its dense rates), the channel is the top face; every timed
burst has as many cell updates as the batch's (more steps for the single modules).  A signaling
cell update is one cell of the box (blank or not) for one step; a growth cell update is one
cell for one tick of its own module (``sum over modules of N * ticks``: a module that stops
early is not counted for the ticks it does not run).  The JSON's ``load_avg_1min`` is the
machine's load before and after the run (other jobs share the cores).  Figures are medians of several
repeats, with warm kernels (compile time excluded, reported apart as ``jit_compile_s``: the
first-run compile with an empty cache, measured in a fresh process).  Before timing, the
engine is checked bit-identical to the golden model on each benchmarked workload (growth
result, channel sums and phenotype after the burst).  The last line printed is a JSON object.

    python bench/speed/engine_speed.py [--quick] [--pin CPU]
"""

import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

import numba  # noqa: E402
import numpy as np  # noqa: E402

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator  # noqa: E402
from machine import MachineConfig, random_chromosomes  # noqa: E402
from machine.presets import EARLIER_SEED_PROBABILITY  # noqa: E402
# ------------------------------------------------------------------------------------------

import engine  # noqa: E402
from engine.signaling import ByteSignalState  # noqa: E402
from engine.bitplane import BitSignalState  # noqa: E402

WORKLOADS = (("batch", "cho-song", "8x8x8", 100), ("24", "codi-1bit", "24x24x24", 1),
             ("16", "codi-1bit", "16x16x16", 1), ("batch_codi", "codi-1bit", "8x8x8", 100))
#: a timing sample lasts at least this long (short calls are timed in groups)
MIN_SAMPLE_S = 0.005

_COLD = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import engine
from machine import MachineConfig, random_chromosomes
out = {"import_s": time.perf_counter() - t0}
for preset in sys.argv[1:]:
    cfg = MachineConfig((4, 4, 4), preset, input_cells=[(0, 0, 0)], channels=[[(3, 3, 3)]])
    segs = random_chromosomes(cfg, 2, 0)
    t = time.perf_counter()
    res = engine.grow(cfg, segs)
    engine.SignalState(cfg, res.phenotype, segs).burst(np.ones((2, 1), np.int64), 2)
    out[preset] = time.perf_counter() - t
print(json.dumps(out))
"""


def jit_times(cache_dir=None):
    """First call of each preset's kernels in a fresh process (cho-song first, then
    codi-1bit, which shares the signaling kernel): seconds, and the process's import time."""
    out = benchlib.run_python(_COLD, "cho-song", "codi-1bit", numba_cache_dir=cache_dir)
    return json.loads(out.strip().splitlines()[-1])


def _check_identical(cfg, segs, drives, steps):
    """The engine equals the golden model on this workload (growth, one burst)."""
    want, got = emulator.grow(cfg, segs), engine.grow(cfg, segs)
    assert got.phenotype == want.phenotype, "growth phenotype differs from the golden model"
    assert np.array_equal(got.ticks, want.ticks) and np.array_equal(got.stable, want.stable)
    g = emulator.SignalState(cfg, want.phenotype, segs)
    e = engine.SignalState(cfg, want.phenotype, segs)
    sg, se = g.burst(drives, steps), e.burst(drives, steps)
    assert np.array_equal(se, sg), "channel sums differ from the golden model"
    assert e.phenotype() == g.phenotype(), "state after the burst differs from the golden model"
    return want, int(np.abs(sg).sum())


def bench(preset, size, batch, steps, repeats, golden=True, seed=0):
    cfg = MachineConfig(size, preset)
    X, Y, Z = cfg.size
    face = [(0, y, z) for z in range(Z) for y in range(Y)]
    top = [(x, y, Z - 1) for y in range(Y) for x in range(X)]
    cfg = cfg.replace(input_cells=face, channels=[top])
    # a fixed workload: cho-song at the seed probability of the published figures (0.05, its
    # default until docs/results.md measured 0.2), codi-1bit at its preset's (ATR) value
    p = EARLIER_SEED_PROBABILITY.get(cfg.preset.name)
    segs = random_chromosomes(cfg, batch, np.random.default_rng(seed), seed_probability=p)
    drives = np.ones((batch, cfg.n_inputs), np.int64)
    res, activity = _check_identical(cfg, segs, drives, steps)
    N = cfg.n_cells
    growth_work = int(N * res.ticks.sum())           # each module's own ticks
    signal_work = N * batch * steps
    out = {"growth_ticks_mean": float(res.ticks.mean()), "growth_ticks_max": int(res.ticks.max()),
           "neurons_mean": float(res.phenotype.counts()["neurons"].mean()),
           "nonblank_fraction": float((res.phenotype.type != 0).mean()), "channel_activity": activity}
    models = [("engine", engine.grow, engine.SignalState)]
    if not cfg.preset.dual_axon:
        models.append(("bytes", engine.grow, ByteSignalState))
        if numba.get_num_threads() > 1:
            models.append(("threads", engine.grow,
                           lambda *a: BitSignalState(*a, parallel=True)))
    if golden:
        models.append(("golden", emulator.grow, emulator.SignalState))
    for name, grow, make in models:
        t_grow = benchlib.median_time(lambda: grow(cfg, segs), repeats, MIN_SAMPLE_S)
        st = make(cfg, res.phenotype, segs)
        st.burst(drives, 1)
        t_sig = benchlib.median_time(lambda: st.burst(drives, steps), repeats, MIN_SAMPLE_S)
        t_setup = benchlib.median_time(lambda: make(cfg, res.phenotype, segs),
                                       max(3, repeats // 4), MIN_SAMPLE_S)
        out[name] = {"growth_s": t_grow, "growth_cups": growth_work / t_grow,
                     "signal_s": t_sig, "signal_cups": signal_work / t_sig, "signal_setup_s": t_setup}
    return out


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats and steps (about a minute)")
    ap.add_argument("--pin", type=int, default=None, metavar="CPU", help="run on this CPU only")
    args = ap.parse_args(argv)
    if args.pin is not None:
        os.sched_setaffinity(0, {args.pin})
    load_before = os.getloadavg()[0]                 # the machine is shared: say how busy
    repeats = 15 if args.quick else 41
    steps = 500 if args.quick else 2000
    with tempfile.TemporaryDirectory() as tmp:
        cold = jit_times(tmp)                        # empty cache: compiles
        warm = jit_times(tmp)                        # the same cache: loads
    print(f"first-run JIT compile: cho-song {cold['cho-song']:.2f} s, codi-1bit (after cho-song) "
          f"{cold['codi-1bit']:.2f} s; from the cache {warm['cho-song'] + warm['codi-1bit']:.2f} s")
    results = {}
    for key, preset, size, batch in WORKLOADS:
        # the same number of cell updates per timed burst for every workload (the batch's),
        # so that the small boxes are not timed on sub-millisecond bursts
        n = MachineConfig(size, preset).n_cells * batch
        wsteps = max(steps, round(steps * 51200 / n))
        r = results[key] = bench(preset, size, batch, wsteps, repeats)
        r["steps"] = wsteps
        e, g = r["engine"], r["golden"]
        print(f"{preset} {size} x {batch}: {r['nonblank_fraction']:.0%} non-blank, "
              f"{r['neurons_mean']:.1f} neurons/module, growth {r['growth_ticks_mean']:.1f} ticks "
              f"(max {r['growth_ticks_max']})")
        print(f"  engine: growth {e['growth_s'] * 1e3:.3f} ms = {e['growth_cups']:.3g} cell updates/s; "
              f"signaling {r['steps']} steps {e['signal_s'] * 1e3:.2f} ms = {e['signal_cups']:.3g} "
              f"cell updates/s (setup {e['signal_setup_s'] * 1e3:.1f} ms)")
        print(f"  golden: growth {g['growth_s'] * 1e3:.3f} ms = {g['growth_cups']:.3g} cell updates/s; "
              f"signaling {r['steps']} steps {g['signal_s'] * 1e3:.2f} ms = {g['signal_cups']:.3g} "
              f"cell updates/s (setup {g['signal_setup_s'] * 1e3:.1f} ms)")
        if "bytes" in r:
            y = r["bytes"]
            print(f"  bytes:  signaling {r['steps']} steps {y['signal_s'] * 1e3:.2f} ms = "
                  f"{y['signal_cups']:.3g} cell updates/s (the byte kernel; bits / bytes "
                  f"{e['signal_cups'] / y['signal_cups']:.2f}x)")
        if "threads" in r:
            y = r["threads"]
            print(f"  threads: signaling {r['steps']} steps {y['signal_s'] * 1e3:.2f} ms = "
                  f"{y['signal_cups']:.3g} cell updates/s on {numba.get_num_threads()} threads "
                  f"({y['signal_cups'] / e['signal_cups']:.2f}x one thread)")
        print(f"  engine / golden: growth {e['growth_cups'] / g['growth_cups']:.1f}x, "
              f"signaling {e['signal_cups'] / g['signal_cups']:.1f}x")
    out = {}
    for key in results:
        e, g = results[key]["engine"], results[key]["golden"]
        out[f"signal_cups_{key}"] = round(e["signal_cups"])
        if key not in ("16", "batch_codi"):
            out[f"growth_cups_{key}"] = round(e["growth_cups"])
    for key in results:
        e, g = results[key]["engine"], results[key]["golden"]
        out[f"golden_signal_cups_{key}"] = round(g["signal_cups"])
        out[f"golden_growth_cups_{key}"] = round(g["growth_cups"])
    for key in results:
        if "bytes" in results[key]:
            y = results[key]["bytes"]
            out[f"bytes_signal_cups_{key}"] = round(y["signal_cups"])
            out[f"bits_over_bytes_{key}"] = round(results[key]["engine"]["signal_cups"] / y["signal_cups"], 2)
    for key in results:
        if "threads" in results[key]:
            out[f"threads_signal_cups_{key}"] = round(results[key]["threads"]["signal_cups"])
    for key in results:
        e, g = results[key]["engine"], results[key]["golden"]
        out[f"signal_speedup_{key}"] = round(e["signal_cups"] / g["signal_cups"], 2)
        out[f"growth_speedup_{key}"] = round(e["growth_cups"] / g["growth_cups"], 2)
    out["growth_cups_16"] = round(results["16"]["engine"]["growth_cups"])
    out["growth_cups_batch_codi"] = round(results["batch_codi"]["engine"]["growth_cups"])
    out["numba_threads"] = numba.get_num_threads()
    out["load_avg_1min"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    out["jit_compile_s"] = round(cold["cho-song"] + cold["codi-1bit"], 2)
    out["jit_compile_s_cho_song"] = round(cold["cho-song"], 2)
    out["jit_compile_s_codi_1bit"] = round(cold["codi-1bit"], 2)
    out["jit_cache_load_s"] = round(warm["cho-song"] + warm["codi-1bit"], 2)
    out["identical_to_golden"] = True
    out["repeats"] = repeats
    out["signal_steps"] = {key: results[key]["steps"] for key in results}
    benchlib.print_result(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
