"""Run one robot with a chromosome on the emulator and plot its run.

Writes ``trajectory.png`` (the world, the path, the start and a crash or lap mark, like the
paper's Fig. 14), ``activations.png`` (the input activations and the wheel speeds over time,
like Figs. 11 and 13) and ``trace.json`` (every sample's pose, sensor values, scaled inputs,
channel sums, motor commands and fitness) into ``--out``.
"""

import dataclasses
import os

from machine import Chromosome
from machine.checks import check_int
from machine.errors import CbmError, ChromosomeError, ConfigError
from machine.files import check_output_folder, read_json
from host.evolution.rates import LapCount
from host.robot.interface import BrainInterface
from host.device import DeviceKind, get_backend, probe_device
from host.robot.brain_controller import BrainBackend
from host.commands.options import add_lanes_option, device_from_args
from host.robot.episode import EpisodeParams
from host.plots.record import FILES, replay
from host.robot.world import DEFAULT_WORLD, load_world, world_names
from host.evolution.runfolder import CONFIG_FILE_BYTES

#: the most bytes a --params file takes: episode parameters, or a run's config.json (which
#: holds them and a world: the larger)
PARAMETERS_FILE_BYTES = CONFIG_FILE_BYTES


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
                        "(the numpy golden model), sim (Amaranth simulation of the gateware), "
                        "verilator (the generated Verilog) or serial:PORT[@BAUD] (a board built "
                        "by cbm build); same results")
    add_lanes_option(p)
    p.add_argument("--params", default=None,
                   help="episode parameters JSON (interface, robot, max_samples), or an evolution "
                        "run's config.json (its episode parameters and world; for a module "
                        "evolved in a brain, the brain too); default: the documented defaults")


def _load_params(path):
    """``(EpisodeParams, world dict or None, BrainSite or None)`` from a parameters file or
    a run's config.json (a run in place: its brain, the chromosome the evolved module's)."""
    if path is None:
        return EpisodeParams(), None, None
    d = read_json(path, "parameters", limit=PARAMETERS_FILE_BYTES)
    if isinstance(d, dict) and d.get("format") == "cbm-evolution":
        from host.evolution.experiment import EvolutionConfig
        run = EvolutionConfig.from_dict(d, path)         # the whole run configuration checked
        return run.episode, run.world.to_dict(), run.brain
    try:
        return EpisodeParams.from_dict(d), None, None
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    except (TypeError, ValueError) as e:      # a value of the wrong kind deep inside
        raise ConfigError(f"{path}: {' '.join(str(e).split())[:160]}") from None


def main(args):
    # every argument and input file is checked before --out is created or touched
    check_int(args.seed, "--seed", lo=0)
    if args.samples is not None:
        check_int(args.samples, "--samples", 1, 10_000_000)
    device = device_from_args(args)
    check_output_folder(args.out, "--out")
    params, run_world, brain = _load_params(args.params)
    if brain is not None and device.kind is not DeviceKind.ENGINE:
        raise ConfigError(f"{args.params} evolved module {brain.module} in a brain, which runs on "
                          f"the engine device, not --device {device.name}")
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
    # lanes the box cannot take are refused, and a serial port must open and hold this
    # machine, before --out is made (replay makes it once the trials have run)
    probe_device(device, device.design(cfg))
    extra = {"chromosome": os.path.abspath(args.chromosome), "device": args.device}
    if brain is None:
        backend = get_backend(device)
    else:                      # the chromosome in the brain's evolved module, the rest fixed
        backend = BrainBackend(brain, params.interface)
        extra["brain"] = {"module": brain.module, "digest": brain.digest}
    res = replay(segments, world, args.seed, params, args.out, backend=backend, extra=extra)
    T = params.trials.trials
    print(f"world {world.name}, seed {args.seed}, device {args.device}"
          f"{', no noise' if args.no_noise else ''}: {T} trial{'s' if T > 1 else ''}, "
          f"mean fitness {float(res.fitness[0]):.4f}, laps {LapCount.from_rate(float(res.lap_rate[0]), T)}, "
          f"crashes {round(float(res.crash_rate[0]) * T)}/{T}, {int(res.samples[0])} samples "
          f"(growth {int(res.growth_ticks[0])} ticks)")
    print("wrote " + ", ".join(os.path.join(args.out, f) for f in FILES))
    return 0
