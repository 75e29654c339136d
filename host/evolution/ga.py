"""The genetic algorithm of Cho & Song (2000), with its open details as parameters.

One generation: rank the population by fitness; the better half are the parents; the new
population is the parents copied to fill the population; random pairs exchange their
tails by one-point crossover at a segment boundary (the same cut in both, so lengths
stay equal); mutation replaces whole segments by fresh random ones (drawn like generation
0's, a neuron seed with ``seed_probability``).  ``selection "tournament"`` (not the
paper's) instead fills the new population with the winners of tournaments of
``tournament_size`` individuals drawn at random from the whole population (ties to the
first drawn): the better an individual, the more copies it gets, where the
better half gives each parent the same number of copies (docs/results.md: that difference
decides whether most runs find a lap).  With elitism the best
``elites`` individuals pass unchanged (they are still re-evaluated, with fresh sensor noise,
so the best fitness can drop as in the paper's Fig. 9).  ``screen`` above 1 (not the
paper's) draws generation 0 as ``screen`` times the population and keeps the best
``population`` by fitness (``screen_pool``; ``host.evolution.experiment`` evaluates them).

Every random choice comes from a generator seeded by ``(run seed, generation)``, so a run
resumed from a checkpoint continues exactly as the uninterrupted run.
"""

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from machine.chromosome import random_chromosomes
from machine.config import MachineConfig
from machine.errors import ConfigError
from machine.params import Params, checker, choice, integer, param, probability

__all__ = ["GAParams", "Selection", "next_generation", "initial_population", "generation_rng",
           "rank", "screen_pool", "screened"]


class Selection(StrEnum):
    """How the parents of the next generation are chosen."""

    #: the better half, each copied equally often (the paper's)
    HALF = "half"
    #: the winner of each of ``tournament_size`` random individuals, for each child
    TOURNAMENT = "tournament"


@checker(float)
def _fraction(v, name, obj):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v <= 1:
        raise ConfigError(f"{name} must be a fraction in (0, 1], not {v!r}")
    return v


@dataclass(frozen=True)
class GAParams(Params):
    """GA settings; the defaults are the paper's where it gives them (see docs/evolution.md)."""

    KIND = "GA"

    population: int = param(100, "population size", integer(lo=2))
    #: the paper's "better half"
    parent_fraction: float = param(0.5, "fraction of the population (best first) that becomes "
                                   "parents", _fraction, option=False)
    #: the paper gives none; docs/evolution.md
    crossover_rate: float = param(0.5, "pair crossover probability", probability())
    mutation_rate: float = param(0.002, "per-segment mutation probability (a segment is "
                                 "replaced by a random one)", probability())
    elites: int = param(1, "best individuals kept unchanged",
                        integer(0, lambda p: p.population - 1))
    selection: Selection = param(Selection.HALF, "who breeds: half (the better half, each "
                                 "parent copied equally often: the paper's) or tournament (the "
                                 "best of --tournament-size random individuals, for each child)",
                                 choice(Selection))
    tournament_size: int = param(3, "individuals per tournament",
                                 integer(1, lambda p: p.population))
    #: None: the preset's (``EvolutionConfig`` records the number it resolves to)
    seed_probability: float = param(None, "probability that a random segment (generation 0, "
                                    "mutation) seeds a neuron", probability(optional=True),
                                    default_text="the preset's: 0.2 for cho-song")
    #: not the paper's: a screened generation 0 (docs/results.md)
    screen: int = param(1, "generation 0 drawn as this many times the population, every one "
                        "evaluated, the best population kept by fitness (1: no screening)",
                        integer(1, 100))

    @property
    def n_parents(self):
        return max(1, int(round(self.population * self.parent_fraction)))

    def _omitted(self):
        # run folders of the paper's GA stay as they were
        out = ("selection", "tournament_size") if self.selection is Selection.HALF else ()
        return out + (("screen",) if self.screen == 1 else ())


def generation_rng(seed, generation, stream=0):
    """The generator for one generation's GA operators (stream 0) or other uses."""
    return np.random.default_rng([int(seed), int(generation), int(stream)])


def initial_population(config: MachineConfig, params: GAParams, seed):
    """Generation 0: random chromosomes with the preset's probabilities, the neuron seed's
    from ``params.seed_probability`` (None: the preset's)."""
    return random_chromosomes(config, params.population, generation_rng(seed, 0, 1),
                              seed_probability=params.seed_probability)


def screen_pool(config: MachineConfig, params: GAParams, seed, population):
    """Generation 0's candidates under ``screen``: ``population`` (generation 0 as without
    screening) then ``(screen - 1) * population`` more, drawn the same way from a stream of
    their own."""
    extra = random_chromosomes(config, (params.screen - 1) * params.population,
                               generation_rng(seed, 0, 2),
                               seed_probability=params.seed_probability)
    return np.concatenate([population, extra])


def screened(fitness, population):
    """The ``population`` candidates kept: the best by fitness (ties to the lower index),
    in the candidates' order."""
    return np.sort(rank(fitness)[:population])


def rank(fitness):
    """Indices best first; ties keep the lower index first (deterministic)."""
    return np.argsort(-np.asarray(fitness, np.float64), kind="stable")


def next_generation(config: MachineConfig, params: GAParams, population, fitness, seed, generation):
    """The population of generation ``generation + 1`` from generation ``generation``."""
    population = np.asarray(population)
    P, N = population.shape
    if P != params.population or len(fitness) != P:
        raise ConfigError(f"population has {P} individuals, the GA expects {params.population}")
    rng = generation_rng(seed, generation + 1, 0)
    order = rank(fitness)
    E = params.elites
    n_child = P - E
    if params.selection is Selection.TOURNAMENT:
        f = np.asarray(fitness, np.float64)
        picks = rng.integers(0, P, size=(n_child, params.tournament_size))
        children = population[picks[np.arange(n_child), np.argmax(f[picks], axis=1)]].copy()
    else:
        parents = population[order[:params.n_parents]]
        children = parents[np.arange(n_child) % len(parents)].copy()
    perm = rng.permutation(n_child)
    cross = rng.random(n_child // 2) < params.crossover_rate
    cuts = rng.integers(1, N, size=n_child // 2) if N > 1 else np.zeros(n_child // 2, np.int64)
    for k in range(n_child // 2):
        if cross[k] and N > 1:
            a, b = perm[2 * k], perm[2 * k + 1]
            c = cuts[k]
            tail = children[a, c:].copy()
            children[a, c:] = children[b, c:]
            children[b, c:] = tail
    mutate = rng.random((n_child, N)) < params.mutation_rate
    if mutate.any():
        fresh = random_chromosomes(config, n_child, rng, seed_probability=params.seed_probability)
        children[mutate] = fresh[mutate]
    return np.concatenate([population[order[:E]], children]).astype(np.uint16)
