"""Evolution speed: evaluations per second, robot samples per second (``samples_per_s``: one
sample = sense, drives, one signaling burst, motors, move, fitness, for one robot), experiment
wall time.

The fixed workload is generation 0 of the default experiment (100 random chromosomes,
seed 0, default world and parameters) evaluated in this process; its figures are medians
of several runs.  Then a short full experiment (``cbm evolve`` with 2 workers; 3
generations with ``--quick``, the default 30 otherwise) is timed end to end, run-folder
writing and final figures included.  The last line printed is a JSON object.

    python bench/evolve.py [--quick]
"""

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

# the repository first: bench/emulator.py would otherwise shadow the ``emulator`` package
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from host.evolution.experiment import (EvolutionConfig, evaluate_population, run_evolution,  # noqa: E402
                                       SerialEvaluator)
from host.evolution.ga import initial_population  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 repeats and a 3-generation experiment")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    cfg = EvolutionConfig()
    pop = initial_population(cfg.machine_config, cfg.ga, cfg.seed)
    times, samples = [], 0
    for _ in range(3 if args.quick else 5):
        t = time.perf_counter()
        res = evaluate_population(cfg, pop, 0, SerialEvaluator())
        times.append(time.perf_counter() - t)
        samples = int(res["samples"].sum())
    t_eval = statistics.median(times)
    P = pop.shape[0]
    print(f"fixed workload: {P} evaluations, {samples} robot samples in {t_eval:.2f} s (one process) "
          f"= {P / t_eval:.1f} evaluations/s, {samples / t_eval:.0f} robot samples/s")
    gens = 3 if args.quick else cfg.generations
    with tempfile.TemporaryDirectory() as tmp:
        exp = EvolutionConfig(cfg.episode, cfg.ga, cfg.world, gens, cfg.seed)
        t = time.perf_counter()
        rows = run_evolution(os.path.join(tmp, "run"), exp, workers=args.workers, progress=False)
        wall = time.perf_counter() - t
    print(f"experiment: population {P}, {gens} generations, {args.workers} workers: {wall:.1f} s "
          f"(best fitness {rows[-1]['best']:.3f}); projected for {cfg.generations} generations "
          f"at this rate: {wall / gens * cfg.generations:.0f} s")
    print(json.dumps({"evaluations_per_s": round(P / t_eval, 2), "samples_per_s": round(samples / t_eval),
                      "experiment_generations": gens, "experiment_wall_s": round(wall, 2),
                      "workers": args.workers}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
