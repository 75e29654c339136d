"""Run one robot with a chromosome on the emulator and plot its run.

Writes ``trajectory.png`` (the world, the path, the start and a crash or lap mark, like the
paper's Fig. 14), ``activations.png`` (the input activations and the wheel speeds over time,
like Figs. 11 and 13) and ``trace.json`` (every sample's pose, sensor values, scaled inputs,
channel sums, motor commands and fitness) into ``--out``.
"""

import dataclasses
import os

from machine import Chromosome, Design
from machine.checks import check_int
from machine.errors import CbmError, ChromosomeError, ConfigError
from machine.files import check_output_folder, read_json
from host.robot.interface import BrainInterface
from host.device import check_device, get_backend
from host.robot.episode import EpisodeParams
from host.plots.record import FILES, replay
from host.robot.world import DEFAULT_WORLD, load_world, world_names


def configure(p):
    p.add_argument("chromosome", help="chromosome file (.json or .npz)")
    p.add_argument("--world", default=None,
                   help=f"packaged world ({', '.join(world_names())}) or a world .json file "
                        f"(default {DEFAULT_WORLD}, or the run's world with --params RUN/config.json)")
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
    if isinstance(d, dict) and d.get("format") == "cbm-evolution":
        from host.evolution.experiment import EvolutionConfig
        run = EvolutionConfig.from_dict(d, path)         # the whole run configuration checked
        return run.episode, run.world.to_dict()
    try:
        return EpisodeParams.from_dict(d), None
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    except (TypeError, ValueError) as e:      # a value of the wrong kind deep inside
        raise ConfigError(f"{path}: {' '.join(str(e).split())[:160]}") from None


def main(args):
    # every argument and input file is checked before --out is created or touched
    check_int(args.seed, "--seed", lo=0)
    if args.samples is not None:
        check_int(args.samples, "--samples", 1, 10_000_000)
    check_device(args.device)
    check_output_folder(args.out, "--out")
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
    try:
        segments = chrom.check_config(cfg)
    except CbmError as e:
        raise ChromosomeError(f"{args.chromosome}: {e}") from None
    backend = get_backend(args.device, args.lanes)
    if args.lanes is not None:
        Design(cfg, args.lanes)                # refuse bad lanes before anything is written
    os.makedirs(args.out, exist_ok=True)
    res = replay(segments, world, args.seed, params, args.out, backend=backend,
                 extra={"chromosome": os.path.abspath(args.chromosome), "device": args.device})
    T = params.trials.trials
    print(f"world {world.name}, seed {args.seed}, device {args.device}"
          f"{', no noise' if args.no_noise else ''}: {T} trial{'s' if T > 1 else ''}, "
          f"mean fitness {float(res.fitness[0]):.4f}, laps {round(float(res.lap_rate[0]) * T)}/{T}, "
          f"crashes {round(float(res.crash_rate[0]) * T)}/{T}, {int(res.samples[0])} samples "
          f"(growth {int(res.growth_ticks[0])} ticks)")
    print("wrote " + ", ".join(os.path.join(args.out, f) for f in FILES))
    return 0
