"""A brain at scale on the compiled engine: growth time, memory per module, brain steps/s.

    python bench/speed/brain_speed.py --quick                 # 100 8x8x8 and 64 24x24x24 modules
    python bench/speed/brain_speed.py [--modules 256,1024,4096] [--fan-in 4] [--brain-steps 5]
                                      [--driven]

Each brain is random: ``M`` codi-1bit modules of 24x24x24 (the CBM's module; ``--size``
for another), random chromosomes, the robot layout's 4 input cells (side-face centres) and
2 output channels (top and bottom face centres) a module, and a random connection table: every input cell of every module fed by a channel
of a module drawn at random (fan-in 4 a module, ``--fan-in``), spike mode.  Such a brain is
quiet: one external input feeds module 0 alone, the random modules pass little on, and
after a few brain steps about one cell in a million is active.  ``--driven`` feeds every
module's first input cell from the external input instead, at drive_max every brain step,
so that every module is active.  The bit kernel skips a chunk of modules that is quiet (every sig 0, every neuron
at rest: ``engine._bitkernels``), so a quiet brain runs faster than an active one, whose
rate is the kernel's dense one; ``active_cells`` (the share of cells whose
sig is not 0 after the timed steps) and ``active_neurons`` (neurons whose acc is not 0) say
which kind of brain a figure is of.  One brain step
is one signaling step of every module (``--steps``), the CBM's run mode.  Figures, one
process (numba's threads as configured), each measured once per brain (the brains are big),
after a small brain of the same preset has compiled the kernels (not counted):

- ``grow_s``: ``engine.brain.BrainState`` built (every module grown, the signaling state
  set up), and its growth cell updates per second;
- ``bytes_per_module`` / ``bytes_per_cell``: the process's resident memory growth for the
  brain (resident memory before and after: genotype, state and the connection table);
- ``brain_steps_per_s`` and ``cell_updates_per_s`` (``M * N * steps`` per brain step:
  the effective rate, a skipped quiet cell counted as updated, which its result is),
  with their ratios to the CBM's 300 brain steps/s and 1.3e11 cell updates/s (timed after
  one untimed brain step), and the machine's load (``load_avg_1min``: other jobs share it).

The 32,768-module brain of the issue is extrapolated from these (time and memory grow
linearly in ``M``) unless it fits: the last line, JSON, says which.
"""

import os
import resource
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

import numpy as np  # noqa: E402

from machine import MachineConfig, random_chromosomes  # noqa: E402
from machine.brain import Brain, BrainModule, Connection, ExternalInput, ExternalOutput  # noqa: E402
from machine.config import face_centre_io  # noqa: E402
from engine.bitplane import BitSignalState  # noqa: E402

#: the CBM's run mode (shared/spec/brain.md)
CBM_STEPS_PER_S = 300
CBM_UPDATES_PER_S = 1.3e11
CBM_MODULES = 32768
#: chromosomes drawn at once (the generator holds 48 bytes a cell while drawing)
CHROMOSOME_CHUNK = 256


def _rss_bytes():
    """The process's resident memory now (Linux ``/proc/self/statm``; elsewhere its peak)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def random_brain(size, preset, modules, fan_in, steps, seed, driven=False):
    """``modules`` random modules of one configuration, each input fed by a random
    module's random channel; external input 0 feeds module 0's first input (``driven``:
    every module's), output 0 reads module 0's first channel."""
    rng = np.random.default_rng(seed)
    inputs, channels, names = face_centre_io(size)
    cfg = MachineConfig(size, preset, input_cells=inputs[:fan_in], channels=channels,
                        channel_names=names)
    mods = []
    for k in range(0, modules, CHROMOSOME_CHUNK):          # chunks: the generator's floats
        segs = random_chromosomes(cfg, min(CHROMOSOME_CHUNK, modules - k),
                                  np.random.default_rng([seed, k]))
        mods += [BrainModule(f"m{k + m}", cfg, segs[m]) for m in range(segs.shape[0])]
    fed = (lambda m, i: i == 0) if driven else (lambda m, i: (m, i) == (0, 0))
    conns = [Connection(int(rng.integers(modules)), int(rng.integers(cfg.n_channels)), m, i)
             for m in range(modules) for i in range(cfg.n_inputs) if not fed(m, i)]
    x = tuple((m, 0) for m in range(modules)) if driven else ((0, 0),)
    return Brain(mods, conns, [ExternalInput("x", x)], [ExternalOutput("y", 0, 0)], steps=steps)


def activity(state):
    """``(active cells, active neurons)``: the shares of cells whose sig is not 0 and of
    neurons whose acc is not 0, over every module of ``state`` (an ``engine.brain``
    state)."""
    cells = sig_on = neurons = acc_on = 0
    for g in state.groups:
        s = g.state
        if isinstance(s, BitSignalState):
            on, n, acc = s.activity()
            sig_on, neurons, acc_on = sig_on + on, neurons + n, acc_on + acc
        else:
            ph = s.phenotype()
            sig_on += int(np.count_nonzero(ph.sig))
            is_n = ph.type == 3
            neurons += int(is_n.sum())
            acc_on += int(np.count_nonzero(ph.acc[is_n]))
        cells += s.n_modules * g.config.n_cells
    return sig_on / cells, acc_on / max(neurons, 1)


def measure(size, preset, modules, fan_in, steps, brain_steps, seed, driven=False):
    import numba
    import engine.brain as eb

    rss0 = _rss_bytes()
    brain = random_brain(size, preset, modules, fan_in, steps, seed, driven)
    dt_grow, state = benchlib.timed(eb.BrainState, brain)
    rss1 = _rss_bytes()
    ticks = sum(int(np.asarray(g.ticks).sum()) for g in state.groups)
    state_bytes = sum(g.state.nbytes() for g in state.groups if hasattr(g.state, "nbytes"))
    N = brain.modules[0].config.n_cells
    ext = np.full(1, brain.modules[0].config.drive_max if driven else 1, np.int64)
    state.step(ext)                                           # first call: caches warm
    dt_run, _ = benchlib.timed(lambda: [state.step(ext) for _ in range(brain_steps)])
    per_s = brain_steps / dt_run
    active_cells, active_neurons = activity(state)
    updates = per_s * modules * N * steps
    grown = rss1 - rss0
    return {"size": "x".join(map(str, size)), "preset": preset, "modules": modules,
            "cells_per_module": N, "fan_in": fan_in, "steps": steps,
            "grow_s": round(dt_grow, 3), "growth_updates_per_s": N * ticks / dt_grow,
            "bytes_per_module": grown / modules, "bytes_per_cell": grown / (modules * N),
            "state_bytes_per_module": state_bytes / modules, "threads": numba.get_num_threads(),
            "brain_steps": brain_steps, "brain_steps_per_s": per_s, "cell_updates_per_s": updates,
            "driven": bool(driven), "active_cells": active_cells, "active_neurons": active_neurons,
            "load_avg_1min": round(os.getloadavg()[0], 2),
            "vs_cbm_steps": per_s / CBM_STEPS_PER_S, "vs_cbm_updates": updates / CBM_UPDATES_PER_S}


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="100 8x8x8 and 64 24x24x24 modules")
    ap.add_argument("--modules", default="256,1024,4096", help="brain sizes to measure")
    ap.add_argument("--size", default="24x24x24", help="module size (default 24x24x24)")
    ap.add_argument("--preset", default="codi-1bit")
    ap.add_argument("--fan-in", type=int, default=4, help="input cells a module (default 4)")
    ap.add_argument("--steps", type=int, default=1, help="signaling steps per brain step")
    ap.add_argument("--brain-steps", type=int, default=5, help="brain steps timed")
    ap.add_argument("--driven", action="store_true",
                    help="every module's first input driven at drive_max (an active brain)")
    args = ap.parse_args(argv)
    from machine.geometry import parse_size

    if args.quick:
        runs = [((8, 8, 8), "cho-song", 100), ((24, 24, 24), args.preset, 64)]
    else:
        runs = [(parse_size(args.size), args.preset, int(m)) for m in args.modules.split(",")]
    results = []
    for preset in sorted({p for _, p, _ in runs}):               # the kernels compiled
        measure((4, 4, 4), preset, 2, args.fan_in, args.steps, 1, seed=0)
    for size, preset, m in runs:
        r = measure(size, preset, m, args.fan_in, args.steps, args.brain_steps, seed=1,
                    driven=args.driven)
        results.append(r)
        print(f"{m:>6} x {r['size']} {preset}: grown in {r['grow_s']:.2f} s "
              f"({r['growth_updates_per_s']:.2e} updates/s), {r['bytes_per_module'] / 1e6:.3f} MB "
              f"a module ({r['bytes_per_cell']:.2f} B a cell; signaling state "
              f"{r['state_bytes_per_module'] / 1e6:.3f} MB), {r['threads']} threads: "
              f"{r['brain_steps_per_s']:.2f} brain "
              f"steps/s = {r['cell_updates_per_s']:.2e} cell updates/s "
              f"({r['vs_cbm_steps']:.3f} x the CBM's steps/s, {r['vs_cbm_updates']:.4f} x its updates/s; "
              f"{'driven, ' if r['driven'] else ''}active cells {r['active_cells']:.2e}, "
              f"neurons {r['active_neurons']:.2e}; load {r['load_avg_1min']})")
        sys.stdout.flush()
    big = [r for r in results if r["cells_per_module"] == 24 ** 3]
    extrapolated = None
    if big:
        r = max(big, key=lambda r: r["modules"])
        k = CBM_MODULES / r["modules"]
        extrapolated = {"modules": CBM_MODULES, "from_modules": r["modules"],
                        "grow_s": r["grow_s"] * k, "memory_bytes": r["bytes_per_module"] * CBM_MODULES,
                        "brain_steps_per_s": r["brain_steps_per_s"] / k}
        print(f"{CBM_MODULES} modules, extrapolated linearly from {r['modules']}: grown in "
              f"{extrapolated['grow_s']:.0f} s, {extrapolated['memory_bytes'] / 1e9:.1f} GB, "
              f"{extrapolated['brain_steps_per_s']:.2f} brain steps/s (targets: 120 s, 4 GB, 30/s)")
    benchlib.print_result({"runs": results, "cbm_scale_extrapolated": extrapolated})
    return 0


if __name__ == "__main__":
    sys.exit(main())
