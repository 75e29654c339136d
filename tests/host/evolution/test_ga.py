"""The GA: truncation to the better half or tournaments, one-point crossover at segment
boundaries, whole-segment mutation, elitism, determinism."""

import numpy as np
import pytest

from machine import MachineConfig, ConfigError
from host.evolution.ga import GAParams, next_generation, initial_population

CFG = MachineConfig("4x4x4", "cho-song")


def _pop(P, N=64):
    # individual i is all segments equal to i: lineage of every segment is visible
    return np.repeat(np.arange(P, dtype=np.uint16)[:, None], N, axis=1)


def test_only_the_better_half_has_offspring():
    P = 20
    pop = _pop(P)
    fitness = np.arange(P, dtype=float)          # individual 19 is best
    new = next_generation(CFG, GAParams(population=P, mutation_rate=0, elites=0), pop, fitness, 1, 0)
    assert new.shape == pop.shape
    assert set(np.unique(new)) <= set(range(10, 20))


def test_crossover_is_one_point_at_a_segment_boundary_and_conserves_segments():
    P = 10
    pop = _pop(P)
    fitness = np.ones(P)
    new = next_generation(CFG, GAParams(population=P, mutation_rate=0, elites=0, parent_fraction=1.0),
                          pop, fitness, 3, 0)
    for row in new:
        changes = np.flatnonzero(np.diff(row.astype(int)) != 0)
        assert len(changes) <= 1                  # one cut at most: head from one, tail from another
    # without mutation the multiset of segments at every position is the parents'
    for i in range(new.shape[1]):
        assert sorted(new[:, i]) == list(range(P))


def test_no_crossover_copies_parents():
    P = 8
    pop = _pop(P)
    new = next_generation(CFG, GAParams(population=P, crossover_rate=0, mutation_rate=0, elites=0),
                          pop, np.arange(P), 0, 0)
    assert sorted(new[:, 0]) == [4, 4, 5, 5, 6, 6, 7, 7]
    assert all((row == row[0]).all() for row in new)


def test_mutation_replaces_whole_segments_with_valid_ones():
    P = 10
    pop = np.zeros((P, 64), np.uint16)
    new = next_generation(CFG, GAParams(population=P, crossover_rate=0, mutation_rate=0.3, elites=0),
                          pop, np.zeros(P), 5, 0)
    changed = new != 0
    assert 0.15 < changed.mean() < 0.45           # about 0.3 of segments re-drawn (some re-draw to 0)
    assert new.max() < (1 << CFG.preset.segment_bits)


def test_elites_pass_unchanged_first():
    P = 10
    rng = np.random.default_rng(0)
    pop = rng.integers(0, 128, (P, 64)).astype(np.uint16)
    fitness = rng.random(P)
    new = next_generation(CFG, GAParams(population=P, mutation_rate=0.5, elites=2), pop, fitness, 1, 4)
    best = np.argsort(-fitness)
    assert np.array_equal(new[0], pop[best[0]]) and np.array_equal(new[1], pop[best[1]])


def test_same_seed_same_generation_same_result_and_seeds_differ():
    pop = initial_population(CFG, GAParams(population=12), 7)
    assert np.array_equal(pop, initial_population(CFG, GAParams(population=12), 7))
    assert not np.array_equal(pop, initial_population(CFG, GAParams(population=12), 8))
    f = np.linspace(0, 1, 12)
    a = next_generation(CFG, GAParams(population=12), pop, f, 7, 3)
    b = next_generation(CFG, GAParams(population=12), pop, f, 7, 3)
    c = next_generation(CFG, GAParams(population=12), pop, f, 7, 4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("kw, msg", [
    (dict(population=1), "population must be an integer of at least 2"),
    (dict(parent_fraction=0), r"parent_fraction must be a fraction in \(0, 1\]"),
    (dict(crossover_rate=1.5), r"crossover_rate must be a probability in \[0, 1\]"),
    (dict(mutation_rate=-0.1), r"mutation_rate must be a probability in \[0, 1\]"),
    (dict(population=10, elites=10), r"elites must be an integer in 0..9"),
    (dict(selection="roulette"), r"^selection must be one of half, tournament, not 'roulette'$"),
    (dict(population=10, tournament_size=11), r"^tournament_size must be an integer in 1..10, not 11$"),
    (dict(tournament_size=0), r"^tournament_size must be an integer in 1..100, not 0$"),
    (dict(seed_probability=1.5), r"^seed_probability must be a probability in \[0, 1\], not 1.5$"),
    (dict(seed_probability="0.2"), r"^seed_probability must be a probability in \[0, 1\], not '0.2'$"),
])
def test_bad_parameters_are_named(kw, msg):
    with pytest.raises(ConfigError, match=msg):
        GAParams(**kw)


@pytest.mark.parametrize("field", ["mutation_rate", "crossover_rate", "parent_fraction", "seed_probability"])
def test_a_boolean_is_not_a_probability(field):
    # false and true in a config.json used to run as 0 and 1
    with pytest.raises(ConfigError, match=field):
        GAParams(**{field: True})


def _sources(new):
    """The individual each child of ``_pop`` copies (no crossover, no mutation)."""
    assert all((row == row[0]).all() for row in new)
    return new[:, 0].astype(int)


def test_tournament_winners_are_the_best_of_random_draws():
    P = 100
    pop = _pop(P)
    fitness = np.arange(P, dtype=float)            # individual i has rank P - 1 - i
    quiet = dict(population=P, crossover_rate=0, mutation_rate=0, elites=0, selection="tournament")
    # one individual per tournament: no selection pressure, every child a uniform draw
    flat = _sources(next_generation(CFG, GAParams(**quiet, tournament_size=1), pop, fitness, 2, 0))
    assert 35 < flat.mean() < 65 and len(set(flat)) > 50
    # three: the expected winner of three uniform draws is at the 75th percentile
    three = _sources(next_generation(CFG, GAParams(**quiet, tournament_size=3), pop, fitness, 2, 0))
    assert 65 < three.mean() < 85 and three.min() >= 2    # the worst two could only win alone
    # the better half gives every parent exactly two copies, the tournament the best the most
    half = _sources(next_generation(CFG, GAParams(**{**quiet, "selection": "half"}), pop, fitness, 2, 0))
    assert (np.bincount(half, minlength=P)[50:] == 2).all()
    assert np.bincount(three, minlength=P)[90:].sum() > 2 * 10


def test_tournament_ties_go_to_the_first_drawn_and_elites_still_lead():
    P = 12
    rng = np.random.default_rng(3)
    pop = rng.integers(0, 128, (P, 64)).astype(np.uint16)
    fitness = np.ones(P)
    new = next_generation(CFG, GAParams(population=P, elites=1, selection="tournament"), pop,
                          fitness, 1, 0)
    assert np.array_equal(new[0], pop[0]) and new.shape == pop.shape


def test_the_papers_selection_is_not_recorded_so_older_runs_stay_the_same():
    assert "selection" not in GAParams().to_dict()
    t = GAParams(selection="tournament", tournament_size=4)
    assert t.to_dict()["selection"] == "tournament" and t.to_dict()["tournament_size"] == 4
    assert GAParams.from_dict(t.to_dict()) == t and GAParams.from_dict(GAParams().to_dict()) == GAParams()


def _ns_fraction(pop):
    return float(((np.asarray(pop) >> 6) & 1).mean())      # bit 6: the neuron seed (NS)


@pytest.mark.parametrize("p", [0.0, 0.2, 1.0])
def test_generation_0_and_mutation_seed_neurons_with_the_gas_probability(p):
    """Both sources of random segments follow ``seed_probability``; None is the preset's."""
    pop = initial_population(CFG, GAParams(population=50, seed_probability=p), 3)
    assert abs(_ns_fraction(pop) - p) < 0.03
    mutated = next_generation(CFG, GAParams(population=50, crossover_rate=0, mutation_rate=1.0, elites=0,
                                            seed_probability=p), np.zeros((50, 64), np.uint16), np.zeros(50), 3, 0)
    assert abs(_ns_fraction(mutated) - p) < 0.03
    preset = initial_population(CFG, GAParams(population=50), 3)
    assert abs(_ns_fraction(preset) - CFG.preset.seed_probability) < 0.03
