"""Run the paper's evolution experiment (Cho & Song 2000) and write a run folder.

Defaults are the paper's settings: population 100, the better half breeding, one-point
crossover, segment mutation, the default world; 30 generations.  ``--resume DIR``
continues an interrupted run exactly; results do not depend on ``--workers`` or ``--dask``.
``--brain FILE --module NAME`` evolves one module of a brain in place, the others fixed
(docs/brain.md, "Evolution in place"); the run folder records the brain.
"""

import os

from machine.brain import Brain
from machine.errors import ConfigError
from machine.params import json_value
from host.device import DEVICES
from host.evolution.champion import run_champion
from host.evolution.experiment import EvolutionConfig, row_count, run_evolution
from host.evolution.runfolder import GENERATION_FOLDERS, RunFolder, RunFolderError
from host.evolution.cluster import DEFAULT_TIMEOUT
from host.evolution.experiment import check_brain_device, check_dask_timeout
from host.robot.brain_controller import BrainSite
from host.commands.options import (add_lanes_option, add_param_options, device_from_args,
                                   param_options, params_from_options)

#: the options that set the experiment: every parameter of ``EvolutionConfig`` (and of the
#: parameter classes inside it) declared with ``option=True``, as ``(dest, path, spec, owner)``
RESULT_OPTIONS = param_options(EvolutionConfig)


def configure(p):
    add_param_options(p.add_argument_group("experiment (recorded in the run folder)"),
                      EvolutionConfig)
    b = p.add_argument_group("evolution in place (recorded in the run folder)")
    b.add_argument("--brain", metavar="FILE",
                   help="evolve one module of this cbm-brain file, the others fixed; the robot "
                        "feeds its external inputs <face>_<square> and drives its wheels from "
                        "its outputs left and right (docs/brain.md)")
    b.add_argument("--module", metavar="NAME", help="the module of --brain to evolve")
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


def _brain_site(args):
    """The ``BrainSite`` of ``--brain`` and ``--module`` (None without them)."""
    if args.brain is None and args.module is None:
        return None
    if args.module is None:
        raise ConfigError("--brain needs --module NAME: the module of the brain to evolve")
    if args.brain is None:
        raise ConfigError("--module needs --brain FILE: the brain the module is evolved in")
    return BrainSite(Brain.load(args.brain), args.module)


def build_config(args):
    """The run's configuration from the options; for evolution in place the interface
    takes what the options leave out of it from the module (``BrainSite.interface_fields``)
    and the configuration checks the brain against it."""
    given = _given(args)
    site = _brain_site(args)
    if site is not None:
        for name, value in site.interface_fields().items():
            given.setdefault(("episode", "interface", name), value)
        given[("brain",)] = site
    return params_from_options(EvolutionConfig, given)


def _recorded(doc, path, owner):
    """The JSON value at ``path`` in a configuration's JSON form (the parameter's default
    where the form leaves it out)."""
    for k in path[:-1]:
        doc = doc[k]
    if path[-1] in doc:
        return doc[path[-1]]
    return json_value(owner.default_of(path[-1]))


def _shown(value):
    """A recorded value as a message quotes it (a world by its name, worlds by theirs)."""
    if isinstance(value, list) and all(isinstance(v, dict) and "name" in v for v in value):
        return ",".join(v["name"] for v in value) or "none"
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
        if args.brain is not None or args.module is not None:
            raise ConfigError(f"--brain and --module start a new run; {args.resume} records its "
                              f"own brain (if any): resume it without them")
        _check_resume(args)
        folder, config = args.resume, None
    else:
        config = build_config(args)
        check_brain_device(config.brain, device)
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
    if champ is not None and row_count(champ, "champion_laps_sighted") is not None:
        print(f"best.json: the champion of generation {champ['generation']} (individual "
              f"{champ['champion_index']}, validation fitness {champ['champion_validation']:.3f} "
              f"over {champ['champion_validation_trials']} trials) lapped fresh trials sighted "
              f"{row_count(champ, 'champion_laps_sighted')} and blind "
              f"{row_count(champ, 'champion_laps_blind')}")
    if config is not None and config.brain is not None:
        m = config.brain.module
        print(f"module {m} of {args.brain} evolved in place: cbm brain set {args.brain} --module {m} "
              f"--chromosome {os.path.join(folder, 'best.json')} -o NEW writes it into a copy")
    print(_written(folder, written))
    return 0
