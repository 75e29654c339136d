"""The paper's evolution experiment: configuration, parallel evaluation, generation loop.

A run is fully described by an ``EvolutionConfig`` (episode parameters, GA parameters, the
world, the number of generations, the seed).  Robot k of generation g is evaluated with the
noise seed ``SeedSequence([seed, g, k])`` and its result depends on nothing else, so the run
gives the same result whatever the number of workers, the evaluation back end (a process
pool or a Dask cluster) or interruptions: a resumed run reloads the checkpointed population
and continues with the same seeds.
"""

import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
import multiprocessing

import numpy as np

from machine import Chromosome
from machine.errors import CbmError, ConfigError
from host.device import check_device, get_backend
from machine.design import Design
from host.robot.episode import EpisodeParams, evaluate
from .ga import GAParams, initial_population, next_generation
from .progress import Progress
from .runfolder import RunFolder, RunFolderError, config_digest
from host.robot.world import World, load_world
from machine.checks import check_int

__all__ = ["EvolutionConfig", "robot_seed", "evaluate_chunk", "evaluate_population", "run_evolution",
           "SerialEvaluator", "PoolEvaluator", "DaskEvaluator", "make_evaluator", "CONFIG_FORMAT"]

CONFIG_FORMAT = "cbm-evolution"
CONFIG_VERSION = 1


@dataclass(frozen=True)
class EvolutionConfig:
    """Everything that determines a run's results (workers and back ends do not)."""

    episode: EpisodeParams = field(default_factory=EpisodeParams)
    ga: GAParams = field(default_factory=GAParams)
    world: World = None
    generations: int = 30
    seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "world", load_world(self.world))
        object.__setattr__(self, "generations", check_int(self.generations, "generations", 1, 1_000_000))
        s = check_int(self.seed, "seed", lo=0)
        if s >= 2 ** 63:
            raise ConfigError(f"seed must be below 2**63, not {s!r}")
        object.__setattr__(self, "seed", s)

    def to_dict(self):
        return {"format": CONFIG_FORMAT, "version": CONFIG_VERSION,
                "generations": self.generations, "seed": self.seed, "ga": self.ga.to_dict(),
                "episode": self.episode.to_dict(), "world": self.world.to_dict()}

    @classmethod
    def from_dict(cls, d, source="config.json"):
        if not isinstance(d, dict) or d.get("format") != CONFIG_FORMAT:
            raise ConfigError(f"{source} is not an evolution configuration")
        if d.get("version") != CONFIG_VERSION:
            raise ConfigError(f"{source}: unsupported configuration version {d.get('version')!r}")
        try:
            return cls(EpisodeParams.from_dict(d["episode"]), GAParams.from_dict(d["ga"]),
                       World.from_dict(d["world"], f"{source} world"), d["generations"], d["seed"])
        except KeyError as e:
            raise ConfigError(f"{source} lacks {e}") from None

    @property
    def machine_config(self):
        from host.robot.interface import BrainInterface
        return BrainInterface(self.episode.interface).config


def robot_seed(seed, generation, index):
    """The noise seed of robot ``index`` in ``generation``."""
    return np.random.SeedSequence([int(seed), int(generation), int(index)])


def evaluate_chunk(segments, world_dict, episode_dict, seed, generation, indices, device="engine",
                   lanes=None):
    """Evaluate some individuals of a generation (runs in a worker process or on Dask)."""
    world = World.from_dict(world_dict, "world")
    params = EpisodeParams.from_dict(episode_dict)
    seeds = [robot_seed(seed, generation, i) for i in indices]
    res = evaluate(np.asarray(segments), world, seeds, params, backend=get_backend(device, lanes))
    return {"fitness": res.fitness, "lap": res.lap, "crashed": res.crashed, "samples": res.samples,
            "growth_ticks": res.growth_ticks, "neurons": res.neurons}


class SerialEvaluator:
    """Evaluates chunks one after another in this process."""

    n_workers = 1

    def map(self, fn, jobs):
        for k, job in enumerate(jobs):
            yield k, fn(*job)

    def close(self):
        pass


class PoolEvaluator:
    """A local process pool (``spawn``: workers share nothing with the parent)."""

    def __init__(self, workers):
        self.n_workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    def map(self, fn, jobs):
        futs = {self._pool.submit(fn, *job): k for k, job in enumerate(jobs)}
        for f in as_completed(futs):
            yield futs[f], f.result()

    def close(self):
        self._pool.shutdown(cancel_futures=True)


class DaskEvaluator:
    """An existing Dask cluster (``distributed`` scheduler at ``address``)."""

    def __init__(self, address):
        try:
            from distributed import Client
        except ImportError:
            raise CbmError("--dask needs the 'distributed' package: pip install distributed") from None
        try:
            self._client = Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise CbmError(f"cannot reach the Dask scheduler at {address}: {e}") from None
        self.n_workers = max(1, sum(w.get("nthreads", 1) for w in
                                    self._client.scheduler_info().get("workers", {}).values()))

    def map(self, fn, jobs):
        from distributed import as_completed as dask_completed
        futs = [self._client.submit(fn, *job, pure=False) for job in jobs]
        index = {f.key: k for k, f in enumerate(futs)}
        for f in dask_completed(futs):
            yield index[f.key], f.result()

    def close(self):
        self._client.close()


def make_evaluator(workers=1, dask=None):
    if dask:
        return DaskEvaluator(dask)
    workers = check_int(workers, "workers", lo=1)
    return SerialEvaluator() if workers == 1 else PoolEvaluator(workers)


def evaluate_population(config: EvolutionConfig, population, generation, evaluator, device="engine",
                        on_chunk=None, lanes=None):
    """Evaluate a whole generation, split in chunks over the evaluator's workers."""
    P = population.shape[0]
    n_chunks = min(P, max(1, evaluator.n_workers))
    bounds = np.linspace(0, P, n_chunks + 1).round().astype(int)
    world_d, episode_d = config.world.to_dict(), config.episode.to_dict()
    jobs = [(population[a:b], world_d, episode_d, config.seed, generation, list(range(a, b)), device, lanes)
            for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    out = {}
    done = 0
    for k, res in evaluator.map(evaluate_chunk, jobs):
        out[k] = res
        done += len(jobs[k][5])
        if on_chunk:
            on_chunk(done)
    return {key: np.concatenate([out[k][key] for k in range(len(jobs))]) for key in out[0]}


def _stats_row(generation, res):
    f, neurons = res["fitness"], res["neurons"]
    b = int(np.argmax(f))                    # first best individual
    return {"generation": generation, "best": float(f[b]), "mean": float(f.mean()),
            "worst": float(f.min()), "median": float(np.median(f)), "best_index": b,
            "laps": int(res["lap"].sum()), "crashes": int(res["crashed"].sum()),
            "neurons_best": int(neurons[b]), "neurons_mean": float(neurons.mean()),
            "samples_mean": float(res["samples"].mean())}


def run_evolution(folder, config: EvolutionConfig = None, resume=False, workers=1, dask=None,
                  device="engine", progress=True, stop_after=None, lanes=None):
    """Run (or resume) an experiment in ``folder``; returns the list of stats rows.

    ``stop_after`` ends the call after that many generations have been evaluated (for
    tests of interruption; the run folder is left exactly as a kill would leave it).
    """
    rf = RunFolder(folder)
    if resume:
        doc = rf.read_config()
        config = EvolutionConfig.from_dict(doc, rf.file("config.json"))
    elif config is None:
        raise ConfigError("run_evolution needs a configuration or resume=True")
    cfg = config.machine_config
    doc = config.to_dict()
    digest = config_digest(doc)
    shape = (config.ga.population, cfg.n_cells)
    check_device(device)                     # refuse an unknown device or lane count before any work
    if lanes is not None:
        Design(cfg, lanes)
    if resume:
        generation, population = rf.load_checkpoint(digest, shape)
        rf.truncate_stats(generation)
    else:
        rf.create(doc)
        generation, population = 0, initial_population(cfg, config.ga, config.seed)
        rf.save_checkpoint(0, population, digest)

    G, P = config.generations, config.ga.population
    bar = Progress(G * P, "evolve", enabled=progress)
    bar.done = generation * P
    evaluator = make_evaluator(workers, dask)
    evaluated = 0
    try:
        while generation < G:
            if stop_after is not None and evaluated >= stop_after:
                return rf.read_stats()
            t0 = time.monotonic()
            base = generation * P
            res = evaluate_population(config, population, generation, evaluator, device,
                                      on_chunk=lambda n: bar.update(base + n, f"gen {generation}"),
                                      lanes=lanes)
            row = _stats_row(generation, res)
            b = row["best_index"]
            Chromosome(population[b], cfg.size, cfg.preset.name).save(
                rf.best_path(generation), info={"generation": generation, "index": b,
                                                "fitness": row["best"], "lap": bool(res["lap"][b])})
            secs = time.monotonic() - t0
            rf.append_stats(row, {"generation": generation, "seconds": round(secs, 3),
                                  "robot_samples": int(res["samples"].sum())})
            population = next_generation(cfg, config.ga, population, res["fitness"], config.seed, generation)
            generation += 1
            rf.save_checkpoint(generation, population, digest)
            evaluated += 1
            bar.line(f"gen {row['generation']:3d}: best {row['best']:.3f} mean {row['mean']:.3f} "
                     f"worst {row['worst']:.3f} laps {row['laps']:3d} neurons {row['neurons_mean']:.1f} "
                     f"({secs:.1f}s)")
    finally:
        evaluator.close()
        bar.close()
    finish(rf, config, device, lanes)
    return rf.read_stats()


def best_overall(rf: RunFolder):
    """The best individual of the run: highest fitness, the latest generation on ties."""
    rows = rf.read_stats()
    if not rows:
        raise RunFolderError(f"{rf.path} has no generation statistics yet")
    best = max(rows, key=lambda r: (r["best"], r["generation"]))
    return best, Chromosome.load(rf.best_path(best["generation"]))


def finish(rf: RunFolder, config: EvolutionConfig, device="engine", lanes=None):
    """The end-of-run files: fitness.png, best.json and the best individual's replay."""
    from host.plots.figures import plot_fitness
    from host.robot.record import replay
    rows = rf.read_stats()
    plot_fitness(rows, rf.file("fitness.png"), title=f"seed {config.seed}, population {config.ga.population}")
    row, chrom = best_overall(rf)
    g, k = row["generation"], row["best_index"]
    chrom.save(rf.file("best.json"), info={"generation": g, "index": k, "fitness": row["best"]})
    replay(chrom.segments, config.world, robot_seed(config.seed, g, k), config.episode, rf.path,
           backend=get_backend(device, lanes), extra={"generation": g, "index": k})
