"""The paper's evolution experiment: configuration, parallel evaluation, generation loop.

A run is fully described by an ``EvolutionConfig`` (episode parameters, GA parameters, the
world, the number of generations, the seed).  Robot k of generation g is evaluated with the
noise seed ``SeedSequence([seed, g, k])`` and its result depends on nothing else, so the run
gives the same result whatever the number of workers, the evaluation back end (a process
pool or a Dask cluster) or interruptions: a resumed run reloads the checkpointed population
and continues with the same seeds.
"""

import ctypes
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
import multiprocessing

import numpy as np

from machine import Chromosome
from machine.chromosome import validate_segments
from machine.errors import ChromosomeError, ConfigError
from host.device import DeviceKind, DeviceSpec, get_backend, probe_device
from host.robot.brain_controller import BrainBackend, BrainSite
from host.robot.episode import EpisodeParams, evaluate_trials
from host.robot.interface import InterfaceParams
from machine.presets import EARLIER_SEED_PROBABILITY, get_preset
from host.robot.trials import check_trials
from .champion import (VALIDATION_TRIAL, VALIDATION_TRIALS, Champion, candidates, choose,
                       run_champion)
from .cluster import DEFAULT_TIMEOUT, DaskEvaluator
from .ga import GAParams, initial_population, next_generation, screen_pool, screened
from .progress import Progress
from .rates import LapCount
from .runfolder import (CONFIG_FILE_BYTES, MAX_GENERATIONS, RunFolder, RunFolderError,
                        config_digest, config_text)
from host.robot.world import DEFAULT_WORLD, World, WorldError, load_world, world_names
from machine.checks import check_int, check_number
from machine.params import Params, checker, integer, nested, param

__all__ = ["EvolutionConfig", "robot_seed", "evaluate_chunk", "evaluate_population", "run_evolution",
           "choose_champion", "sensing_check", "is_check_generation", "run_result",
           "SerialEvaluator", "PoolEvaluator", "DaskEvaluator", "make_evaluator", "CONFIG_FORMAT",
           "SENSING_TRIALS", "rate_fields", "row_count"]

CONFIG_FORMAT = "cbm-evolution"
#: 2: ``ga.seed_probability`` recorded (version 1 left it to the preset, whose cho-song value
#: was then 0.05: a version-1 configuration reads as that, so old runs resume exactly)
CONFIG_VERSION = 2


@checker(int)
def _seed(v, name, obj):
    s = check_int(v, name, lo=0)
    if s >= 2 ** 63:
        raise ConfigError(f"{name} must be below 2**63, not {s!r}")
    return s


@checker(str)
def _world(v, name, obj):
    return load_world(v)


@checker(str)
def _worlds(v, name, obj):
    """The further worlds of a mixed run: ``"octagon,square"`` (names or world files), or
    worlds and their JSON forms; each named once, the run's world included."""
    if isinstance(v, str):
        v = [w.strip() for w in v.split(",")]
    if not isinstance(v, (list, tuple)):
        raise ConfigError(f"{name} must be a list of worlds")
    try:
        worlds = tuple(World.from_dict(w, f"{name}[{i}]") if isinstance(w, dict) else load_world(w)
                       for i, w in enumerate(v))
    except WorldError as e:
        raise WorldError(f"{name}: {e}") from None
    names = [w.name for w in worlds]
    if obj.world.name in names:
        raise ConfigError(f"{name} names {obj.world.name!r}, the run's world, which takes the first "
                          f"turn without being named")
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise ConfigError(f"{name} names {twice!r} twice")
    return worlds


def _brain(v, name, obj):
    if v is None or isinstance(v, BrainSite):
        return v
    if isinstance(v, dict):
        return BrainSite.from_dict(v, name)
    raise ConfigError(f"{name} must be a brain site (module, digest, brain)")


@dataclass(frozen=True)
class EvolutionConfig(Params):
    """Everything that determines a run's results (workers and back ends do not)."""

    KIND = "evolution"

    episode: EpisodeParams = param(None, "the evaluation", nested(EpisodeParams),
                                   factory=EpisodeParams)
    ga: GAParams = param(None, "the genetic algorithm", nested(GAParams), factory=GAParams)
    world: World = param(None, f"packaged world ({', '.join(world_names())}) or a world .json "
                         f"file", _world, default_text=DEFAULT_WORLD)
    generations: int = param(30, "generations to run", integer(1, MAX_GENERATIONS))
    seed: int = param(0, "run seed", _seed)
    #: evolution in place (``host.robot.brain_controller``): the brain and its module whose
    #: chromosome evolves, the other modules fixed; None: the robot's one module on its own
    brain: BrainSite = param(None, "the brain a module is evolved in", _brain, option=False)
    #: a mixed run (``trial_worlds``): further worlds the trials take turns in
    worlds: tuple = param((), "further worlds the trials take turns in, e.g. octagon,square: "
                          "trial t of an individual runs in the (t mod n)-th of the world and "
                          "these (n in all)", _worlds, default_text="none")

    def _check(self):
        for world in self.trial_worlds:                    # the start jitter must keep off the walls
            check_trials(world, self.episode.trials)
        n, T = len(self.trial_worlds), self.episode.trials.trials
        if n > T:
            raise ConfigError(f"worlds: {n} worlds take turns over the {T} trials of an individual, "
                              f"so {n - T} would score nobody; name at most {T - 1} with trials {T}")
        if self.brain is not None:
            self.brain.check(self.episode.interface)
        if self.ga.seed_probability is None:              # recorded as a number, not "the preset's"
            preset = get_preset(self.episode.interface.preset)
            object.__setattr__(self, "ga", replace(self.ga, seed_probability=preset.seed_probability))

    def _omitted(self):
        return (("brain",) if self.brain is None else ()) + (("worlds",) if not self.worlds else ())

    @property
    def trial_worlds(self):
        """The worlds the trials take turns in: trial t of an individual runs in the
        ``t % len``-th; ``(world,)`` unless the run is mixed."""
        return (self.world, *self.worlds)

    def to_dict(self):
        return {"format": CONFIG_FORMAT, "version": CONFIG_VERSION, **super().to_dict()}

    @classmethod
    def from_dict(cls, d, source="config.json"):
        """A configuration from its JSON form; every error names ``source``."""
        if not isinstance(d, dict) or d.get("format") != CONFIG_FORMAT:
            raise ConfigError(f"{source} is not an evolution configuration")
        v = d.get("version")
        if not isinstance(v, int) or isinstance(v, bool) or v not in (1, CONFIG_VERSION):
            raise ConfigError(f"{source}: unsupported configuration version {v!r}")
        missing = [k for k in ("episode", "ga", "world", "generations", "seed") if k not in d]
        if missing:
            raise ConfigError(f"{source} lacks {missing[0]!r}")
        if v == 1 and isinstance(d["ga"], dict) and isinstance(d["episode"], dict):
            preset = (d["episode"].get("interface") or {}).get("preset", InterfaceParams.preset)
            if "seed_probability" not in d["ga"] and preset in EARLIER_SEED_PROBABILITY:
                d = {**d, "ga": {**d["ga"], "seed_probability": EARLIER_SEED_PROBABILITY[preset]}}
        world = World.from_dict(d["world"], f"{source} world")
        brain = BrainSite.from_dict(d["brain"], f"{source} brain") if "brain" in d else None
        worlds = d.get("worlds", [])
        if not isinstance(worlds, list):
            raise ConfigError(f"{source}: worlds must be a list of worlds")
        worlds = tuple(World.from_dict(w, f"{source} worlds[{i}]") for i, w in enumerate(worlds))
        try:
            return cls(EpisodeParams.from_dict(d["episode"]), GAParams.from_dict(d["ga"]),
                       world, d["generations"], d["seed"], brain, worlds)
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None
        except (TypeError, ValueError) as e:       # a value of the wrong kind deep inside
            raise ConfigError(f"{source}: {' '.join(str(e).split())[:160]}") from None

    @property
    def machine_config(self):
        from host.robot.interface import BrainInterface
        return BrainInterface(self.episode.interface).config


def robot_seed(seed, generation, index):
    """The noise seed of robot ``index`` in ``generation``."""
    return np.random.SeedSequence([int(seed), int(generation), int(index)])


def robot_backend(device, brain, params: EpisodeParams):
    """The robot loop's back end: the device's, or for evolution in place (``brain`` a
    ``BrainSite``) the brain's on the compiled engine."""
    if brain is None:
        return get_backend(device)
    return BrainBackend(brain, params.interface)


def check_brain_device(brain, device):
    """Evolution in place runs on the compiled engine (``brain_controller``): refuse another
    device in one line."""
    device = DeviceSpec.parse(device)
    if brain is not None and device.kind is not DeviceKind.ENGINE:
        raise ConfigError(f"a module evolved in a brain runs on the engine device, not --device "
                          f"{device.name}")
    return device


def evaluate_chunk(segments, world_dicts, episode_dict, seed, generation, indices,
                   device=DeviceSpec(), trials=None, first_trial=0, brain_dict=None, blind=False):
    """Evaluate some individuals of a generation (runs in a worker process or on Dask):
    each one's fitness is the mean over its trials, ``episode.trials`` of them from trial 0
    unless ``trials`` / ``first_trial`` say otherwise, in the worlds ``world_dicts`` (the
    JSON forms of the run's ``trial_worlds``); ``device`` is a ``DeviceSpec``;
    ``brain_dict`` the JSON form of the ``BrainSite`` of a run in place (None: none);
    ``blind``: every sensor forced to "far" (the sensing check)."""
    world = [World.from_dict(w, "world") for w in world_dicts]
    params = EpisodeParams.from_dict(episode_dict)
    brain = None if brain_dict is None else BrainSite.from_dict(brain_dict)
    res = evaluate_trials(np.asarray(segments), world, params, seed, generation, indices,
                          backend=robot_backend(device, brain, params), trials=trials,
                          first_trial=first_trial, blind=blind)
    return {"fitness": res.fitness, "lap": res.lap, "lap_rate": res.lap_rate,
            "crash_rate": res.crash_rate, "samples": res.samples, "growth_ticks": res.growth_ticks,
            "neurons": res.neurons}


#: the sensing check of a generation's champion: its lap rate over this many fresh trials
#: (start poses and noise never used in the evolution nor in choosing it: trial numbers from
#: ``FRESH_TRIAL``) with its sensors and blinded, at the check generations.  50: a rate's
#: 95 % interval is then at most 27 points wide (on 10 trials, 57)
SENSING_TRIALS = 50
SENSING_EVERY = 5
FRESH_TRIAL = 1_000_000


def is_check_generation(generation, generations):
    """Whether ``generation`` (of ``generations``) chooses a champion and checks it: the
    first, every ``SENSING_EVERY``-th (numbers 4, 9, 14, ...: the last of a run of 5, 10,
    15, ... generations, so a longer run holds every shorter one's checks) and the last."""
    return generation == 0 or (generation + 1) % SENSING_EVERY == 0 or generation == generations - 1


def sensing_check(config, segments, generation, index, device=DeviceSpec(),
                  trials=SENSING_TRIALS, evaluator=None, world=None):
    """``(sighted, blind)`` lap rates of one individual over ``trials`` fresh trials, in the
    run's ``trial_worlds`` or in ``world`` (a world or its name: the run's episode, trials
    and seeds, that world's start pose); the two on the ``evaluator``'s workers side by side
    (default: in this process)."""
    evaluator = evaluator or SerialEvaluator()
    worlds = config.trial_worlds if world is None else (load_world(world),)
    brain_d = None if config.brain is None else config.brain.to_dict()
    job = (np.asarray(segments)[None], [w.to_dict() for w in worlds], config.episode.to_dict(),
           config.seed, generation, [index], device, trials, FRESH_TRIAL, brain_d)
    res = dict(evaluator.map(evaluate_chunk, [(*job, False), (*job, True)]))
    return float(res[0]["lap_rate"][0]), float(res[1]["lap_rate"][0])


class SerialEvaluator:
    """Evaluates chunks one after another in this process."""

    n_workers = 1

    def map(self, fn, jobs):
        for k, job in enumerate(jobs):
            yield k, fn(*job)

    def close(self):
        pass


#: how often a pool worker checks that its parent still lives (seconds)
PARENT_POLL_S = 0.5


def _die_with_parent(parent_pid, poll=PARENT_POLL_S):
    """Make this (worker) process end when ``parent_pid`` dies, however it dies.

    On Linux the kernel sends SIGKILL when the parent goes (``PR_SET_PDEATHSIG``); on every
    system a daemon thread polls ``os.getppid()`` and exits once the parent is gone.
    """
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:            # the parent died before we got here
        os._exit(1)

    def watch():
        while True:
            time.sleep(poll)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="cbm-parent-watchdog", daemon=True).start()


class PoolEvaluator:
    """A local process pool (``spawn``: workers share nothing with the parent).

    Every worker ends when the parent process dies, even by SIGKILL (``_die_with_parent``),
    so no worker (nor the resource tracker they keep alive) outlives a killed run.
    """

    def __init__(self, workers):
        self.n_workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_die_with_parent, initargs=(os.getpid(),))

    def map(self, fn, jobs):
        futs = {self._pool.submit(fn, *job): k for k, job in enumerate(jobs)}
        for f in as_completed(futs):
            yield futs[f], f.result()

    def close(self):
        self._pool.shutdown(cancel_futures=True)


def check_dask_timeout(value):
    """The Dask handshake timeout in seconds (a positive number)."""
    return check_number(value, "--dask-timeout", 0.001, 86400.0)


def make_evaluator(workers=1, dask=None, dask_timeout=DEFAULT_TIMEOUT):
    if dask:
        return DaskEvaluator(dask, check_dask_timeout(dask_timeout))
    workers = check_int(workers, "workers", lo=1)
    return SerialEvaluator() if workers == 1 else PoolEvaluator(workers)


#: chunks per worker a generation is split in, so that a worker whose chunks ran fast takes
#: another one (an individual's evaluation takes from a few samples, a crash, to the sample
#: limit): the workers finish nearly together
CHUNKS_PER_WORKER = 4


def evaluate_population(config: EvolutionConfig, population, generation, evaluator,
                        device=DeviceSpec(), on_chunk=None, indices=None, trials=None,
                        first_trial=0):
    """Evaluate a whole generation (or the individuals ``indices`` of it, ``population``
    then holding their chromosomes), split in chunks over the evaluator's workers; the
    trials are the evolution's unless ``trials`` / ``first_trial`` say otherwise."""
    P = population.shape[0]
    indices = list(range(P)) if indices is None else [int(i) for i in indices]
    workers = max(1, evaluator.n_workers)
    n_chunks = min(P, workers * CHUNKS_PER_WORKER if workers > 1 else 1)
    bounds = np.linspace(0, P, n_chunks + 1).round().astype(int)
    world_d, episode_d = [w.to_dict() for w in config.trial_worlds], config.episode.to_dict()
    brain_d = None if config.brain is None else config.brain.to_dict()
    jobs = [(population[a:b], world_d, episode_d, config.seed, generation, indices[a:b], device,
             trials, first_trial, brain_d)
            for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    out = {}
    done = 0
    for k, res in evaluator.map(evaluate_chunk, jobs):
        out[k] = res
        done += len(jobs[k][5])
        if on_chunk:
            on_chunk(done)
    return {key: np.concatenate([out[k][key] for k in range(len(jobs))]) for key in out[0]}


def choose_champion(config: EvolutionConfig, population, fitness, generation, evaluator,
                    device=DeviceSpec()) -> Champion:
    """The champion of a generation (``host.evolution.champion``): its candidates
    re-scored on their validation trials over the evaluator's workers."""
    cands = candidates(fitness)
    res = evaluate_population(config, np.asarray(population)[cands], generation, evaluator, device,
                              indices=cands, trials=VALIDATION_TRIALS, first_trial=VALIDATION_TRIAL)
    return choose(generation, fitness, cands, res["fitness"], res["lap_rate"])


def rate_fields(name, rate, trials):
    """A lap rate's fields in a stats row: ``name`` (the rate), ``name_low`` and
    ``name_high`` (its 95 % Wilson interval; ``host.evolution.rates``) over ``trials``."""
    low, high = LapCount.from_rate(rate, trials).interval
    return {name: float(rate), f"{name}_low": low, f"{name}_high": high}


def _stats_row(generation, res, trials):
    """One generation's statistics: fitness (the mean over each individual's ``trials``
    trials), laps (individuals that lapped every trial), the best's lap rate (with its
    interval) and crash rate over its trials."""
    f, neurons = res["fitness"], res["neurons"]
    b = int(np.argmax(f))                    # first best individual
    return {"generation": generation, "best": float(f[b]), "mean": float(f.mean()),
            "worst": float(f.min()), "median": float(np.median(f)), "best_index": b,
            "laps": int(res["lap"].sum()), "trials": trials,
            **rate_fields("best_lap_rate", res["lap_rate"][b], trials),
            "best_crash_rate": float(res["crash_rate"][b]),
            "neurons_best": int(neurons[b]), "neurons_mean": float(neurons.mean()),
            "samples_mean": float(res["samples"].mean())}


def run_evolution(folder, config: EvolutionConfig = None, resume=False, workers=1, dask=None,
                  device="engine", progress=True, stop_after=None, dask_timeout=DEFAULT_TIMEOUT,
                  written=None):
    """Run (or resume) an experiment in ``folder``; returns the list of stats rows.

    ``device``: a ``DeviceSpec`` (or its ``--device`` text), with the lanes of the hardware
    devices.  Everything is checked before anything is written: the configuration, the
    device and its lanes, the folder, on resume every file of the run (configuration,
    checkpoint and its segments, statistics); the device is opened once and closed
    (``probe_device``: a serial port must open and hold a machine of this configuration; not
    on Dask, whose workers open their own) and the evaluator (a Dask scheduler must answer)
    is connected before the folder is created.  ``written``, a list, receives the paths
    (relative to the folder) this call wrote.  ``stop_after`` ends the call after that many
    generations have been evaluated (for tests of interruption; the run folder is left
    exactly as a kill would leave it).
    """
    rf = RunFolder(folder)
    if written is not None:
        rf.written = written
    config, doc = _configuration(rf, config, resume)
    digest = config_digest(doc)              # on resume: of config.json as written (any version)
    device = check_brain_device(config.brain, device)
    design = device.design(config.machine_config)    # refuses lanes the box cannot take
    generation, population = _starting_point(rf, config, digest, resume)
    if not dask:                             # (on Dask the devices are the workers')
        probe_device(device, design)         # a port must open and hold this machine
    evaluator = make_evaluator(workers, dask, dask_timeout)     # a Dask scheduler must answer first
    bar = None
    try:
        _open_folder(rf, doc, digest, generation, population, resume)
        G, P = config.generations, config.ga.population
        bar = Progress(G * P, "evolve", enabled=progress)
        bar.done = generation * P
        evaluated = 0
        while generation < G:
            if stop_after is not None and evaluated >= stop_after:
                return rf.read_stats()
            population = _generation(rf, config, population, generation, evaluator, device, bar,
                                     digest)
            generation += 1
            evaluated += 1
    finally:
        evaluator.close()
        if bar is not None:
            bar.close()
    finish(rf, config, device)
    return rf.read_stats()


def _configuration(rf, config, resume):
    """``(config, its JSON form)``: the one given, or on resume the run's own."""
    if resume:
        doc = rf.read_config()
        return EvolutionConfig.from_dict(doc, rf.file("config.json")), doc
    if config is None:
        raise ConfigError("run_evolution needs a configuration or resume=True")
    doc = config.to_dict()
    n = len(config_text(doc))
    if n > CONFIG_FILE_BYTES:                # (only a brain this large: then too large to record)
        raise ConfigError(f"the run's configuration takes {n} bytes, more than a run folder's "
                          f"config.json may ({CONFIG_FILE_BYTES}): the brain is too large to record")
    return config, doc


def _starting_point(rf, config, digest, resume):
    """``(generation, population)`` the run continues from: generation 0 of a new run, or
    the checkpoint of a resumed one, after every file of that run was checked."""
    cfg = config.machine_config
    if not resume:
        rf.check_new()
        return 0, initial_population(cfg, config.ga, config.seed)
    if rf.has_checkpoint():
        generation, population = rf.load_checkpoint(digest, (config.ga.population, cfg.n_cells))
        try:
            population = validate_segments(population, cfg, batched=True)
        except ChromosomeError as e:
            raise ChromosomeError(f"{rf.file('checkpoint.npz')}: {e}") from None
    else:                                    # killed before its first checkpoint
        generation, population = 0, initial_population(cfg, config.ga, config.seed)
    if generation > config.generations:
        raise RunFolderError(f"{rf.file('checkpoint.npz')} is at generation {generation}, "
                             f"after the run's last ({config.generations})")
    kept = rf.check_stats(generation)["stats.jsonl"]
    champions = [r["generation"] for r in kept if "champion_index" in r]
    for path in [rf.best_path(g) for g in range(generation)] + [rf.champion_path(g) for g in champions]:
        chrom = Chromosome.load(path)        # every file finish() may read
        try:
            chrom.check_config(cfg)
        except ChromosomeError as e:
            raise ChromosomeError(f"{path}: {e}") from None
    return generation, population


def _open_folder(rf, doc, digest, generation, population, resume):
    """The first writes: a new run's folder, configuration and checkpoint; or a resumed
    run's folders made whole and its statistics cut back to its checkpoint."""
    if resume:
        rf.make_generation_folders()
        rf.remove_temporaries()
        rf.truncate_stats(generation)
        if not rf.has_checkpoint():
            rf.save_checkpoint(0, population, digest)
    else:
        rf.create(doc)
        rf.save_checkpoint(0, population, digest)


def _generation(rf, config, population, generation, evaluator, device, bar, digest):
    """One generation: evaluated, its champion chosen and checked at a check generation,
    its files written; returns the next generation's population (checkpointed)."""
    cfg = config.machine_config
    G, P = config.generations, config.ga.population
    t0 = time.monotonic()
    base = generation * P
    K = config.ga.screen if generation == 0 else 1
    # a screened generation 0 evaluates K * P candidates and keeps the best P
    pool = screen_pool(cfg, config.ga, config.seed, population) if K > 1 else population
    label = f"gen 0: screening {pool.shape[0]}" if K > 1 else f"gen {generation}"
    res = evaluate_population(config, pool, generation, evaluator, device,
                              on_chunk=lambda n: bar.update(base + n // K, label))
    samples = int(res["samples"].sum())          # every candidate's: the work done
    if K > 1:
        keep = screened(res["fitness"], P)
        population = pool[keep]
        res = {key: v[keep] for key, v in res.items()}
    row = _stats_row(generation, res, config.episode.trials.trials)
    if K > 1:
        row["screened"] = K * P
    b = row["best_index"]
    if is_check_generation(generation, G):
        bar.update(base + P, f"gen {generation}: choosing its champion")
        champ = choose_champion(config, population, res["fitness"], generation, evaluator, device)
        c = champ.index
        bar.update(base + P, f"gen {generation}: sensing check")
        sighted, blind = sensing_check(config, population[c], generation, c, device,
                                       evaluator=evaluator)
        row.update(champion_index=c, champion_fitness=champ.fitness,
                   champion_validation=champ.validation,
                   champion_validation_trials=VALIDATION_TRIALS,
                   **rate_fields("champion_validation_laps", champ.validation_laps, VALIDATION_TRIALS),
                   champion_sensing_trials=SENSING_TRIALS,
                   **rate_fields("champion_laps_sighted", sighted, SENSING_TRIALS),
                   **rate_fields("champion_laps_blind", blind, SENSING_TRIALS))
        Chromosome(population[c], cfg.size, cfg.preset.name).save(
            rf.champion_path(generation),
            info={"generation": generation, "index": c, "fitness": champ.fitness,
                  "validation": champ.validation})
        rf.note_written(rf.champion_rel(generation))
    Chromosome(population[b], cfg.size, cfg.preset.name).save(
        rf.best_path(generation), info={"generation": generation, "index": b,
                                        "fitness": row["best"], "lap": bool(res["lap"][b])})
    rf.note_written(rf.best_rel(generation))
    secs = time.monotonic() - t0
    rf.append_stats(row, {"generation": generation, "seconds": round(secs, 3),
                          "robot_samples": samples})
    population = next_generation(cfg, config.ga, population, res["fitness"], config.seed, generation)
    rf.save_checkpoint(generation + 1, population, digest)
    bar.line(_progress_line(row, secs))
    return population


def row_count(row, name):
    """The ``LapCount`` behind the lap rate ``name`` of a stats row (its trials from the
    row's own ``..._trials`` field)."""
    trials = {"best_lap_rate": "trials", "champion_validation_laps": "champion_validation_trials",
              "champion_laps_sighted": "champion_sensing_trials",
              "champion_laps_blind": "champion_sensing_trials"}[name]
    if trials not in row:                    # a row written before rates had their trials
        return None
    return LapCount.from_rate(row[name], row[trials])


def _progress_line(row, secs):
    """A generation's line on the progress display (each lap rate with its trial count and
    interval)."""
    sensing = (f" | champion {row['champion_index']} (validation {row['champion_validation']:.3f} "
               f"over {row['champion_validation_trials']} trials) laps fresh trials sighted "
               f"{row_count(row, 'champion_laps_sighted')}, blind {row_count(row, 'champion_laps_blind')}"
               if "champion_index" in row else "")
    return (f"gen {row['generation']:3d}: best {row['best']:.3f} mean {row['mean']:.3f} "
            f"worst {row['worst']:.3f} laps {row['laps']:3d} neurons {row['neurons_mean']:.1f} "
            f"({secs:.1f}s){sensing}")


def best_overall(rf: RunFolder, rows=None):
    """The best individual by fitness of the run (or of ``rows``): highest fitness, the
    latest generation on ties."""
    rows = rf.read_stats() if rows is None else rows
    if not rows:
        raise RunFolderError(f"{rf.path} has no generation statistics yet")
    best = max(rows, key=lambda r: (r["best"], r["generation"]))
    return best, Chromosome.load(rf.best_path(best["generation"]))


def run_result(rf: RunFolder, rows=None):
    """What the run (or its generations ``rows``) delivers: ``(generation, index, info,
    chromosome)`` of its champion (``champion.run_champion``); for a run written before
    champions were chosen, of its best by fitness."""
    rows = rf.read_stats() if rows is None else rows
    row = run_champion(rows)
    if row is None:
        row, chrom = best_overall(rf, rows)
        g, k = row["generation"], row["best_index"]
        return g, k, {"generation": g, "index": k, "fitness": row["best"]}, chrom
    g, k = row["generation"], row["champion_index"]
    chrom = Chromosome.load(rf.champion_path(g))
    info = {"generation": g, "index": k, "fitness": row["champion_fitness"],
            "validation": row["champion_validation"]}
    for key, name in (("validation_laps", "champion_validation_laps"),
                      ("laps_sighted", "champion_laps_sighted"), ("laps_blind", "champion_laps_blind")):
        count = row_count(row, name)
        if count is not None:
            info[key] = count.to_dict()
    return g, k, info, chrom


def finish(rf: RunFolder, config: EvolutionConfig, device=DeviceSpec()):
    """The end-of-run files: fitness.png, and best.json and the replay of the run's champion."""
    from host.plots.figures import plot_fitness
    from host.plots.record import FILES, replay
    rows = rf.read_stats()
    g, k, info, chrom = run_result(rf, rows)
    plot_fitness(rows, rf.file("fitness.png"), title=f"seed {config.seed}, population {config.ga.population}")
    rf.note_written("fitness.png")
    chrom.save(rf.file("best.json"), info=info)
    rf.note_written("best.json")
    replay(chrom.segments, config.world, config.seed, config.episode, rf.path,
           backend=robot_backend(device, config.brain, config.episode), generation=g, index=k)
    rf.note_written(*FILES)
