"""Run the paper's evolution experiment (Cho & Song 2000) and write a run folder.

Defaults are the paper's settings: population 100, the better half breeding, one-point
crossover, segment mutation, the default world; 30 generations.  ``--resume DIR``
continues an interrupted run exactly; results do not depend on ``--workers`` or ``--dask``.
"""

import os

from machine.errors import ConfigError
from machine.params import json_value
from host.device import DEVICES
from host.evolution.champion import run_champion
from host.evolution.champion import VALIDATION_TRIALS
from host.evolution.experiment import SENSING_TRIALS, EvolutionConfig, run_evolution
from host.evolution.runfolder import GENERATION_FOLDERS, RunFolder, RunFolderError
from host.evolution.cluster import DEFAULT_TIMEOUT
from host.evolution.experiment import check_dask_timeout
from host.commands.options import (add_lanes_option, add_param_options, device_from_args,
                                   param_options, params_from_options)

#: the options that set the experiment: every parameter of ``EvolutionConfig`` (and of the
#: parameter classes inside it) declared with ``option=True``, as ``(dest, path, spec, owner)``
RESULT_OPTIONS = param_options(EvolutionConfig)


def configure(p):
    add_param_options(p.add_argument_group("experiment (recorded in the run folder)"),
                      EvolutionConfig)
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
    add_lanes_option(r)
    r.add_argument("--no-progress", action="store_true", help="no progress display")


def _given(args):
    """``{path: value}`` of the experiment options given on the command line."""
    return {path: getattr(args, dest) for dest, path, _, _ in RESULT_OPTIONS
            if getattr(args, dest) is not None}


def build_config(args):
    return params_from_options(EvolutionConfig, _given(args))


def _recorded(doc, path, owner):
    """The JSON value at ``path`` in a configuration's JSON form (the parameter's default
    where the form leaves it out)."""
    for k in path[:-1]:
        doc = doc[k]
    if path[-1] in doc:
        return doc[path[-1]]
    return json_value(owner.default_of(path[-1]))


def _shown(value):
    """A recorded value as a message quotes it (a world by its name)."""
    return value["name"] if isinstance(value, dict) and "name" in value else value


def _check_resume(args):
    """Options given with --resume must agree with the run's recorded configuration."""
    given = _given(args)
    if not given:
        return
    folder = RunFolder(args.resume)
    stored = EvolutionConfig.from_dict(folder.read_config(), folder.file("config.json")).to_dict()
    new = build_config(args).to_dict()
    for dest, path, _, owner in RESULT_OPTIONS:
        if path not in given:
            continue
        try:
            old_v = _recorded(stored, path, owner)
        except (KeyError, TypeError, AttributeError):
            raise RunFolderError(f"{args.resume}/config.json is not an evolution configuration") from None
        if old_v != _recorded(new, path, owner):
            opt = "--" + dest.replace("_", "-")
            raise RunFolderError(f"{args.resume} was run with {opt} {_shown(old_v)}, not "
                                 f"{given[path]}; resume it without {opt} or start a new run "
                                 f"with --out")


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
    device = device_from_args(args)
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
                         device=device, progress=not args.no_progress,
                         dask_timeout=args.dask_timeout, written=written)
    first = next((r["generation"] for r in rows if r["laps"] > 0), None)
    last = rows[-1]
    print(f"run folder {folder}: {len(rows)} generations, best fitness {last['best']:.3f} "
          f"(mean {last['mean']:.3f}) in the last one; "
          + (f"first lap in generation {first}" if first is not None else "no lap"))
    champ = run_champion(rows)
    if champ is not None:
        n = SENSING_TRIALS
        sighted, blind = (round(champ[k] * n) for k in ("champion_laps_sighted", "champion_laps_blind"))
        print(f"best.json: the champion of generation {champ['generation']} (individual "
              f"{champ['champion_index']}, validation fitness {champ['champion_validation']:.3f} "
              f"over {VALIDATION_TRIALS} trials): it lapped {sighted} of {n} fresh trials sighted "
              f"and {blind} of {n} blind (a quick check: bench/studies/reproduce.py measures on more)")
    print(_written(folder, written))
    return 0
