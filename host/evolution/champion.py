"""A generation's champion: its best individuals by fitness re-scored on validation trials.

A generation's best by fitness is the luckiest of a population of noisy means over three
trials.  Once a lap is found, dozens of individuals lap all their trials and tie at 1.0,
and the first of them (usually the elite) is the best, whatever its real lap rate: in the
runs of docs/results.md the last generation's best lapped 60-65 % of fresh trials in
four runs whose population held individuals that lap 80-100 %.  The champion is chosen
among the ``CANDIDATES`` best by fitness (ties in index order) by its mean fitness over
``VALIDATION_TRIALS`` trials of its own, trial numbers from ``VALIDATION_TRIAL``: start
poses and noise that neither the evolution (trials from 0) nor the sensing check (from
``experiment.FRESH_TRIAL``) uses, so the sensing check measures the champion on trials that
did not choose it.  A tie goes to the better fitness, then the lower index.

The champion decides nothing in the evolution (the GA still ranks by fitness, as the
paper's does): it is which individual the run reports, checks and replays; the last
generation's champion is the run's result (``best.json``).
"""

from dataclasses import dataclass

import numpy as np

from .ga import rank

__all__ = ["Champion", "CANDIDATES", "VALIDATION_TRIALS", "VALIDATION_TRIAL", "candidates",
           "choose", "run_champion"]

#: individuals (best first by fitness) re-scored on validation trials
CANDIDATES = 10
#: validation trials per candidate
VALIDATION_TRIALS = 20
#: trial number of the first validation trial
VALIDATION_TRIAL = 500_000


@dataclass(frozen=True)
class Champion:
    """One generation's champion."""

    generation: int
    index: int            # in its generation's population
    fitness: float        # over its evolution trials (as the GA saw it)
    validation: float     # mean fitness over its validation trials
    validation_laps: float  # lap rate over its validation trials


def candidates(fitness, n=CANDIDATES):
    """Indices of the ``n`` best by fitness, best first, ties in index order (the GA's
    ranking)."""
    return [int(i) for i in rank(fitness)[:n]]


def choose(generation, fitness, cands, validation, validation_laps):
    """The champion among candidates ``cands`` (best first) from their validation scores:
    the highest validation fitness; a tie to the earlier candidate (better fitness, then
    lower index)."""
    k = int(np.argmax(np.asarray(validation, np.float64)))     # first of the highest
    i = cands[k]
    return Champion(int(generation), i, float(fitness[i]), float(validation[k]),
                    float(validation_laps[k]))


def run_champion(rows):
    """The run's champion: that of the last generation among ``rows`` that chose one (a run
    chooses one at its last generation); None if none did (runs written before champions).

    Not the highest validation over all the check generations: that maximum of maxima is
    luckier still, and in the runs of docs/results.md it picked earlier champions that
    lapped fewer fresh trials than the last one."""
    chosen = [r for r in rows if "champion_index" in r]
    return chosen[-1] if chosen else None
