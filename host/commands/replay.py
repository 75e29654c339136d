"""Run one robot with a chromosome on the emulator and plot its run.

Writes ``trajectory.png`` (the world, the path, the start and a crash or lap mark, like the
paper's Fig. 14), ``activations.png`` (the input activations and the wheel speeds over time,
like Figs. 11 and 13) and ``trace.json`` (every sample's pose, sensor values, scaled inputs,
channel sums, motor commands and fitness) into ``--out``.
"""

import dataclasses
import os

from machine import Chromosome, Design
from machine.errors import CbmError, ConfigError
from machine.files import read_json
from host.robot.interface import BrainInterface
from host.device import get_backend
from host.robot.episode import EpisodeParams
from host.robot.record import replay
from host.robot.world import DEFAULT_WORLD, load_world


def configure(p):
    p.add_argument("chromosome", help="chromosome file (.json or .npz)")
    p.add_argument("--world", default=None,
                   help=f"packaged world name or world .json file (default {DEFAULT_WORLD}, or the "
                        f"run's world with --params RUN/config.json)")
    p.add_argument("--seed", type=int, default=0, help="the robot's noise seed (default 0)")
    p.add_argument("--samples", type=int, default=None,
                   help="maximum number of sensor samples (default: the parameters' max_samples)")
    p.add_argument("--out", default="replay", help="output folder (default ./replay)")
    p.add_argument("--no-noise", action="store_true", help="switch sensor and motor noise off")
    p.add_argument("--device", default="engine",
                   help="where the CoDi machine runs: engine (the compiled model, default), emulator "
                        "(the numpy golden model), sim (Amaranth simulation of the gateware) or "
                        "verilator (the generated Verilog); same results")
    p.add_argument("--lanes", type=int, default=None,
                   help="cell-rule lanes of the sim/verilator machine (default 4, 2 or 1, whichever divides X)")
    p.add_argument("--params", default=None,
                   help="episode parameters JSON (interface, robot, max_samples), or an evolution "
                        "run's config.json (its episode parameters and world); default: the "
                        "documented defaults")


def _load_params(path):
    """``(EpisodeParams, world dict or None)`` from a parameters file or a run's config.json."""
    if path is None:
        return EpisodeParams(), None
    d = read_json(path, "parameters")
    world = None
    if isinstance(d, dict) and d.get("format") == "cbm-evolution":
        d, world = d.get("episode", {}), d.get("world")
    try:
        return EpisodeParams.from_dict(d), world
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None


def main(args):
    params, run_world = _load_params(args.params)
    if args.samples is not None:
        params = dataclasses.replace(params, max_samples=args.samples)
    if args.no_noise:
        params = dataclasses.replace(
            params, robot=dataclasses.replace(params.robot, sensor_noise=False, motor_noise=False))
    if args.world is None and run_world is not None:
        from host.robot.world import World
        world = World.from_dict(run_world, f"{args.params} world")
    else:
        world = load_world(args.world or DEFAULT_WORLD)
    chrom = Chromosome.load(args.chromosome)
    cfg = BrainInterface(params.interface).config
    segments = chrom.check_config(cfg)
    backend = get_backend(args.device, args.lanes)
    if args.lanes is not None:
        Design(cfg, args.lanes)                # refuse bad lanes before anything is written
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise CbmError(f"--out {args.out} exists and is not a folder")
    os.makedirs(args.out, exist_ok=True)
    res = replay(segments, world, args.seed, params, args.out, backend=backend,
                 extra={"chromosome": os.path.abspath(args.chromosome), "device": args.device})
    fit, lap, crashed, n = float(res.fitness[0]), bool(res.lap[0]), bool(res.crashed[0]), int(res.samples[0])
    end = "lap completed" if lap else "crashed" if crashed else "sample limit reached"
    print(f"world {world.name}, seed {args.seed}, device {args.device}"
          f"{', no noise' if args.no_noise else ''}: "
          f"fitness {fit:.4f}, {end} after {n} samples "
          f"(growth {int(res.growth_ticks[0])} ticks)")
    print("wrote " + ", ".join(os.path.join(args.out, f) for f in
                               ("trajectory.png", "activations.png", "module.png", "trace.json")))
    return 0
