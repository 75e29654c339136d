"""Run the paper's evolution experiment (Cho & Song 2000) and write a run folder.

Defaults are the paper's settings: population 100, the better half breeding, one-point
crossover, segment mutation, the default world; 30 generations.  ``--resume DIR``
continues an interrupted run exactly; results do not depend on ``--workers`` or ``--dask``.
"""

import os

from machine.errors import ConfigError
from machine.presets import preset_names
from host.robot.interface import InterfaceParams
from host.robot.trials import TrialParams
from machine.config import NeuronActivity
from host.device import DEVICES
from host.robot.episode import EpisodeParams
from host.evolution.champion import run_champion
from host.evolution.experiment import EvolutionConfig, run_evolution
from host.evolution.ga import GAParams, SELECTIONS
from host.evolution.runfolder import GENERATION_FOLDERS, RunFolder, RunFolderError
from host.robot.world import DEFAULT_WORLD, world_names
from host.evolution.cluster import DEFAULT_TIMEOUT
from host.evolution.experiment import check_dask_timeout
from machine.geometry import parse_size

#: option -> (where it lives in EvolutionConfig.to_dict(), default)
RESULT_OPTIONS = {
    "generations": (("generations",), 30),
    "population": (("ga", "population"), GAParams.population),
    "seed": (("seed",), 0),
    "mutation_rate": (("ga", "mutation_rate"), GAParams.mutation_rate),
    "crossover_rate": (("ga", "crossover_rate"), GAParams.crossover_rate),
    "elites": (("ga", "elites"), GAParams.elites),
    "max_samples": (("episode", "max_samples"), EpisodeParams.max_samples),
    "burst_steps": (("episode", "interface", "burst_steps"), InterfaceParams.burst_steps),
    "output_size": (("episode", "interface", "output_size"), InterfaceParams.output_size),
    "size": (("episode", "interface", "size"), "8x8x8"),
    "preset": (("episode", "interface", "preset"), InterfaceParams.preset),
    "world": (("world", "name"), DEFAULT_WORLD),
    "neuron_activity": (("episode", "interface", "neuron_activity"), InterfaceParams.neuron_activity),
    "trials": (("episode", "trials", "trials"), TrialParams.trials),
    "selection": (("ga", "selection"), GAParams.selection),
    "tournament_size": (("ga", "tournament_size"), GAParams.tournament_size),
    "seed_probability": (("ga", "seed_probability"), GAParams.seed_probability),
}
#: recorded only when not the default (GAParams.to_dict), so older run folders stay valid
_OMITTED_WHEN_DEFAULT = {"selection", "tournament_size"}


def configure(p):
    g = p.add_argument_group("experiment (recorded in the run folder)")
    g.add_argument("--generations", type=int, help="generations to run (default 30)")
    g.add_argument("--population", type=int, help="population size (default 100)")
    g.add_argument("--seed", type=int, help="run seed (default 0)")
    g.add_argument("--world", help=f"packaged world ({', '.join(world_names())}) or a world .json "
                                   f"file (default {DEFAULT_WORLD})")
    g.add_argument("--mutation-rate", type=float, help=f"per-segment mutation probability "
                   f"(default {GAParams.mutation_rate})")
    g.add_argument("--crossover-rate", type=float, help=f"pair crossover probability "
                   f"(default {GAParams.crossover_rate})")
    g.add_argument("--elites", type=int, help=f"best individuals kept unchanged (default {GAParams.elites})")
    g.add_argument("--selection", choices=SELECTIONS,
                   help=f"who breeds: half (the better half, each parent copied equally often: "
                        f"the paper's) or tournament (the best of --tournament-size random "
                        f"individuals, for each child) (default {GAParams.selection})")
    g.add_argument("--tournament-size", type=int, help=f"individuals per tournament "
                   f"(default {GAParams.tournament_size})")
    g.add_argument("--seed-probability", type=float,
                   help="probability that a random segment (generation 0, mutation) seeds a "
                        "neuron (default the preset's: 0.2 for cho-song)")
    g.add_argument("--max-samples", type=int, help=f"sensor samples per evaluation "
                   f"(default {EpisodeParams.max_samples})")
    g.add_argument("--burst-steps", type=int, help=f"signaling steps per sensor sample "
                   f"(default {InterfaceParams.burst_steps})")
    g.add_argument("--output-size", type=int, help=f"side of each wheel's square of output cells, "
                   f"centred on the top (left wheel) and bottom (right wheel) faces "
                   f"(default {InterfaceParams.output_size})")
    g.add_argument("--size", help="CoDi box XxYxZ (default 8x8x8)")
    g.add_argument("--preset", choices=preset_names(), help="CoDi preset (default cho-song)")
    g.add_argument("--neuron-activity", choices=[a.value for a in NeuronActivity],
                   help=f"what an output neuron gives its wheel: input (its signed input: -5, 0 "
                        f"or +5) or fired (+1 a firing: 0 or +5) "
                        f"(default {InterfaceParams.neuron_activity})")
    g.add_argument("--trials", type=int, help=f"trials per individual, from jittered start poses "
                   f"(default {TrialParams.trials})")
    r = p.add_argument_group("run")
    r.add_argument("--out", help="run folder to create (default runs/seed-S)")
    r.add_argument("--resume", metavar="DIR", help="continue the interrupted run in DIR")
    r.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the number of CPUs)")
    r.add_argument("--dask", metavar="ADDRESS", help="evaluate on this Dask scheduler instead")
    r.add_argument("--dask-timeout", metavar="SECONDS", type=float, default=DEFAULT_TIMEOUT,
                   help=f"how long the Dask scheduler may take to answer (default {DEFAULT_TIMEOUT:g})")
    r.add_argument("--device", default="engine",
                   help=f"where the CoDi machine runs: {', '.join(DEVICES)} (same results; default engine, "
                        f"the compiled model; emulator is the numpy golden model)")
    r.add_argument("--lanes", type=int, default=None,
                   help="cell-rule lanes of the sim/verilator machine (default 4, 2 or 1, whichever divides X)")
    r.add_argument("--no-progress", action="store_true", help="no progress display")


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def _given(args):
    return {k: getattr(args, k) for k in RESULT_OPTIONS if getattr(args, k) is not None}


def build_config(args):
    if args.size is not None:
        parse_size(args.size, "--size")
    v = {k: (_given(args).get(k, default)) for k, (_, default) in RESULT_OPTIONS.items()}
    iface = InterfaceParams(size=v["size"], preset=v["preset"], burst_steps=v["burst_steps"],
                            output_size=v["output_size"], neuron_activity=v["neuron_activity"])
    episode = EpisodeParams(interface=iface, max_samples=v["max_samples"],
                            trials=TrialParams(trials=v["trials"]))
    ga = GAParams(population=v["population"], mutation_rate=v["mutation_rate"],
                  crossover_rate=v["crossover_rate"], elites=v["elites"], selection=v["selection"],
                  tournament_size=v["tournament_size"], seed_probability=v["seed_probability"])
    return EvolutionConfig(episode, ga, v["world"], v["generations"], v["seed"])


def _recorded(doc, k):
    """Option ``k``'s value in a configuration's JSON form (its default where the form
    leaves it out)."""
    path, default = RESULT_OPTIONS[k]
    if k in _OMITTED_WHEN_DEFAULT:
        return _get(doc, path[:-1]).get(path[-1], default)
    return _get(doc, path)


def _check_resume(args):
    """Options given with --resume must agree with the run's recorded configuration."""
    given = _given(args)
    if not given:
        return
    folder = RunFolder(args.resume)
    stored = EvolutionConfig.from_dict(folder.read_config(), folder.file("config.json")).to_dict()
    new = build_config(args).to_dict()
    for k in given:
        try:
            old_v = _recorded(stored, k)
        except (KeyError, TypeError, AttributeError):
            raise RunFolderError(f"{args.resume}/config.json is not an evolution configuration") from None
        new_v = _recorded(new, k)
        if old_v != new_v:
            opt = "--" + k.replace("_", "-")
            raise RunFolderError(f"{args.resume} was run with {opt} {old_v}, not {given[k]}; "
                                 f"resume it without {opt} or start a new run with --out")


def _written(folder, rels):
    """The files a run wrote, for the final message: every name, the runs of best/ and of
    champions/ files each joined into one entry where the first of them was written."""
    names = list(rels)
    for sub in GENERATION_FOLDERS:
        group = [r for r in names if r.startswith(sub + os.sep)]
        if len(group) > 1:
            at = names.index(group[0])
            names = [r for r in names if r not in group]
            names.insert(at, f"{group[0]} .. {os.path.basename(group[-1])} ({len(group)} files)")
    return f"wrote in {folder}: " + ", ".join(names)


def main(args):
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise ConfigError(f"--workers must be at least 1, not {workers}")
    if args.dask:
        check_dask_timeout(args.dask_timeout)
    if args.resume:
        if args.out:
            raise ConfigError("give either --out (a new run) or --resume (an old one), not both")
        _check_resume(args)
        folder, config = args.resume, None
    else:
        config = build_config(args)
        folder = args.out or os.path.join("runs", f"seed-{config.seed}")
    written = []
    rows = run_evolution(folder, config, resume=bool(args.resume), workers=workers, dask=args.dask,
                         device=args.device, progress=not args.no_progress, lanes=args.lanes,
                         dask_timeout=args.dask_timeout, written=written)
    first = next((r["generation"] for r in rows if r["laps"] > 0), None)
    last = rows[-1]
    print(f"run folder {folder}: {len(rows)} generations, best fitness {last['best']:.3f} "
          f"(mean {last['mean']:.3f}) in the last one; "
          + (f"first lap in generation {first}" if first is not None else "no lap"))
    champ = run_champion(rows)
    if champ is not None:
        print(f"best.json: the champion of generation {champ['generation']} (individual "
              f"{champ['champion_index']}, validation fitness {champ['champion_validation']:.3f}): "
              f"laps {champ['champion_laps_sighted']:.0%} of fresh trials sighted, "
              f"{champ['champion_laps_blind']:.0%} blind")
    print(_written(folder, written))
    return 0
