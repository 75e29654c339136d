"""Grow one random module on the emulator and print its statistics."""

import numpy as np

from machine import MachineConfig, random_chromosomes
from emulator import grow, SignalState
from machine.checks import check_int
from machine.config import DEFAULT_PRESET, DEFAULT_SIZE
from machine.geometry import parse_size
from machine.presets import preset_names


def configure(p):
    p.add_argument("--preset", default=DEFAULT_PRESET, choices=preset_names())
    p.add_argument("--size", default=DEFAULT_SIZE, help=f"box size XxYxZ (default {DEFAULT_SIZE})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=32, help="signaling steps to run")
    p.add_argument("--png", metavar="FILE", help="also draw the grown module (z slices) into FILE")


def main(args):
    check_int(args.seed, "--seed", lo=0)
    check_int(args.steps, "--steps", 0, 1 << 20)
    parse_size(args.size, "--size")
    if args.png:
        from host.plots.figures import check_figure_path
        check_figure_path(args.png, "--png")
    cfg = MachineConfig(args.size, args.preset, input_cells=[(0, 0, 0)], channels=[[(0, 0, 0)]])
    X, Y, Z = cfg.size
    cells = [(x, y, z) for z in range(Z) for y in range(Y) for x in range(X)]
    cfg = cfg.replace(input_cells=cells, channels=[cells])
    segs = random_chromosomes(cfg, 1, np.random.default_rng(args.seed))
    res = grow(cfg, segs)
    counts = {k: int(v[0]) for k, v in res.phenotype.counts().items()}
    print(f"preset {cfg.preset.name}, box {X}x{Y}x{Z} ({cfg.n_cells} cells), seed {args.seed}")
    print(f"growth: {int(res.ticks[0])} ticks, {'stable' if res.stable[0] else 'stopped at the tick limit'}")
    print(f"cells: {counts['neurons']} neurons, {counts['axons']} axons, "
          f"{counts['dendrites']} dendrites, {counts['blank']} blank")
    st = SignalState(cfg, res.phenotype, segs)
    activity = st.burst(np.ones((1, cfg.n_inputs), np.int64), args.steps)
    print(f"signaling: {args.steps} steps with every neuron driven by 1: total activity "
          f"{int(activity[0, 0])} over {counts['neurons']} neurons")
    if args.png:
        from host.plots.figures import plot_module
        plot_module(res.phenotype, cfg.size, args.png,
                    title=f"{X}x{Y}x{Z} {cfg.preset.name}, seed {args.seed}: grown in {int(res.ticks[0])} ticks")
        print(f"wrote {args.png}")
    return 0
