"""The champion: candidates by fitness, the choice by validation trials, the run's champion,
the check generations, and a run's champion recomputed from its generation 0."""

import json

import numpy as np
import pytest

from machine import Chromosome
from host.evolution.champion import (CANDIDATES, VALIDATION_TRIAL, VALIDATION_TRIALS, candidates,
                                     choose, run_champion)
from host.evolution.rates import wilson
from host.evolution.experiment import (FRESH_TRIAL, SENSING_TRIALS, EvolutionConfig,
                                       is_check_generation, run_evolution, run_result)
from host.evolution.ga import GAParams, initial_population
from host.evolution.runfolder import RunFolder
from host.robot.episode import EpisodeParams, evaluate_trials
from host.robot.interface import InterfaceParams
from host.robot.trials import TrialParams
from machine.errors import ConfigError
from host.device import DeviceBackend

#: the compiled engine, the CoDi back end of these evaluations
ENGINE = DeviceBackend("engine")


def test_candidates_are_the_best_by_fitness_ties_in_index_order():
    f = [0.2, 1.0, 0.5, 1.0, 0.9, 1.0]
    assert candidates(f, 4) == [1, 3, 5, 4]
    assert candidates(f, 10) == [1, 3, 5, 4, 2, 0]
    assert candidates([0.0] * 12) == list(range(CANDIDATES))


def test_the_highest_validation_wins_a_tie_goes_to_the_earlier_candidate():
    f = np.array([0.2, 1.0, 0.5, 1.0])
    c = choose(7, f, [1, 3, 2], [0.8, 0.95, 0.95], [0.5, 0.9, 0.7])
    assert (c.generation, c.index, c.fitness, c.validation, c.validation_laps) == (7, 3, 1.0, 0.95, 0.9)
    assert choose(0, f, [3, 1], [0.6, 0.6], [0.0, 0.0]).index == 3


def test_the_runs_champion_is_its_last_generations():
    rows = [{"generation": 0}, {"generation": 4, "champion_index": 2, "champion_validation": 0.9},
            {"generation": 9, "champion_index": 5, "champion_validation": 1.0},
            {"generation": 14, "champion_index": 1, "champion_validation": 0.7},
            {"generation": 15}]
    assert run_champion(rows)["generation"] == 14
    assert run_champion(rows[:3])["generation"] == 9
    assert run_champion(rows[:1]) is None


@pytest.mark.parametrize("generations, checks", [
    (1, [0]), (3, [0, 2]), (10, [0, 4, 9]), (12, [0, 4, 9, 11]), (30, [0, 4, 9, 14, 19, 24, 29])])
def test_check_generations(generations, checks):
    assert [g for g in range(generations) if is_check_generation(g, generations)] == checks


def test_validation_and_fresh_trials_are_disjoint_from_the_evolutions():
    """The evolution's trials are 0 .. trials - 1 (at most 1000), the validation trials next,
    then the sensing check's and bench/studies/reproduce's fresh ones."""
    TrialParams(trials=1000)
    with pytest.raises(ConfigError, match="trials"):
        TrialParams(trials=1001)
    assert 1000 <= VALIDATION_TRIAL and VALIDATION_TRIAL + VALIDATION_TRIALS <= FRESH_TRIAL


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    cfg = EvolutionConfig(EpisodeParams(InterfaceParams(neuron_activity="fired"), max_samples=120),
                          GAParams(population=12), "square", 2, 3)
    out = tmp_path_factory.mktemp("champion") / "run"
    run_evolution(out, cfg, workers=2, progress=False)
    return cfg, out


def test_generation_0s_champion_recomputed_from_its_population(run):
    """Generation 0 is the seed's random population: its fitness, candidates and validation
    trials evaluated here one individual at a time give the recorded champion."""
    cfg, out = run
    pop = initial_population(cfg.machine_config, cfg.ga, cfg.seed)
    fitness = [float(evaluate_trials(pop[i][None], cfg.world, cfg.episode, cfg.seed, 0, [i], backend=ENGINE).fitness[0])
               for i in range(len(pop))]
    order = sorted(range(len(pop)), key=lambda i: (-fitness[i], i))[:CANDIDATES]
    val = {i: float(evaluate_trials(pop[i][None], cfg.world, cfg.episode, cfg.seed, 0, [i],
                                    trials=VALIDATION_TRIALS, first_trial=VALIDATION_TRIAL, backend=ENGINE).fitness[0])
           for i in order}
    best = max(order, key=lambda i: (val[i], -order.index(i)))
    row = json.loads((out / "stats.jsonl").read_text().splitlines()[0])
    assert row["champion_index"] == best and row["champion_validation"] == val[best]
    assert row["champion_fitness"] == fitness[best] and row["best"] == max(fitness)
    chrom = Chromosome.load(out / "champions" / "gen_0000.json")
    assert np.array_equal(chrom.segments, pop[best])
    fresh = evaluate_trials(pop[best][None], cfg.world, cfg.episode, cfg.seed, 0, [best],
                            trials=SENSING_TRIALS, first_trial=FRESH_TRIAL, backend=ENGINE)
    assert row["champion_laps_sighted"] == float(fresh.lap_rate[0])
    laps = round(float(fresh.lap_rate[0]) * SENSING_TRIALS)
    assert row["champion_sensing_trials"] == SENSING_TRIALS
    assert (row["champion_laps_sighted_low"], row["champion_laps_sighted_high"]) == wilson(laps, SENSING_TRIALS)
    assert row["trials"] == cfg.episode.trials.trials


def test_best_json_and_the_replay_are_the_runs_champion(run):
    cfg, out = run
    rows = [json.loads(x) for x in (out / "stats.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in rows if "champion_index" in r] == [0, 1]
    champ = run_champion(rows)
    g, k, info, chrom = run_result(RunFolder(out), rows)
    assert (g, k) == (champ["generation"], champ["champion_index"])
    best = json.loads((out / "best.json").read_text())
    def count(rate, trials):
        laps = round(rate * trials)
        return {"laps": laps, "trials": trials, "rate": laps / trials,
                "ci95": [round(x, 4) for x in wilson(laps, trials)]}
    assert best["info"] == {"generation": g, "index": k, "fitness": champ["champion_fitness"],
                            "validation": champ["champion_validation"],
                            "validation_laps": count(champ["champion_validation_laps"], VALIDATION_TRIALS),
                            "laps_sighted": count(champ["champion_laps_sighted"], SENSING_TRIALS),
                            "laps_blind": count(champ["champion_laps_blind"], SENSING_TRIALS)}
    assert best["segments"] == [int(v) for v in chrom.segments]
    trace = json.loads((out / "trace.json").read_text())
    assert (trace["generation"], trace["index"]) == (g, k)
    assert trace["result"]["fitness"] == champ["champion_fitness"]   # its evolution trials again
