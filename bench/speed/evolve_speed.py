"""Evolution speed: robot samples per second on the engine and the golden model, and the
default experiment's wall time.

One *sample* is one robot's sense -> drives -> one signaling burst -> motors -> move ->
fitness.  The fixed workload is generation 0 of the default experiment (100 random
chromosomes, seed 0, default world and parameters) with its chromosomes drawn at the seed
probability the engine's published figures were measured at and its 2 x 2 output squares (0.05 and 2; today's
defaults, 0.2 and 4, are measured beside it as ``default_*``: denser modules cost the
engine more per sample), evaluated in this process, first
compiled (the engine device and the compiled robot loop: ``samples_per_s``, warm JIT
cache), then by the references (the numpy golden model and the numpy/pymunk robot loop:
``golden_samples_per_s``) in the same run; both must give the same results, and
``speedup`` is their ratio.  Figures are medians of several runs.  Then the default
experiment (``cbm evolve``: population 100, 30 generations, 2 workers, the engine) is timed
end to end, run-folder writing and final figures included (``--quick``: 3 generations, and
the 30-generation time projected from them), and so is the experiment with the settings it
had before the sensing evaluation (``earlier_experiment_wall_s``, always 30 generations:
the ``square`` world, one trial from its start pose, neuron outputs that only fire, 4000
samples, the real Khepera's 4 mm samples and 53 mm wheel base, every pair crossing, neuron
seeds with probability 0.05, 2 x 2 output squares; the motor noise is Michel's now).  The
last line printed is a JSON object.

    python bench/speed/evolve_speed.py [--quick] [--workers 2]
"""

import dataclasses
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

import numpy as np  # noqa: E402

from host.evolution.experiment import (EvolutionConfig, evaluate_population, run_evolution, # noqa: E402
                                       SerialEvaluator)
from host.evolution.ga import GAParams, initial_population  # noqa: E402
from host.robot.episode import EpisodeParams  # noqa: E402
from host.robot.interface import InterfaceParams  # noqa: E402
from host.robot.khepera import RobotParams  # noqa: E402
from host.robot.trials import TrialParams  # noqa: E402
from machine.presets import EARLIER_SEED_PROBABILITY  # noqa: E402


#: the fixed workload's neuron seed probability and output squares: the defaults when issue
#: 10 set the speedup target on this workload (today's, 0.2 and 4, are measured beside it)
FIXED_SEED_PROBABILITY, FIXED_OUTPUT_SIZE = EARLIER_SEED_PROBABILITY["cho-song"], 2


def _reference(cfg):
    """The same configuration on the reference robot loop (numpy rays, pymunk crashes)."""
    ep = dataclasses.replace(cfg.episode, robot=dataclasses.replace(cfg.episode.robot, caster="numpy"))
    return dataclasses.replace(cfg, episode=ep)


def _earlier(seed):
    """The default experiment as it was before the sensing evaluation (see the docstring)."""
    ep = EpisodeParams(InterfaceParams(neuron_activity="fired", output_size=FIXED_OUTPUT_SIZE),
                       RobotParams(speed_unit=8.0, wheel_base=53.0), 4000, TrialParams(1, 0.0, 0.0, 0.0))
    return EvolutionConfig(ep, GAParams(crossover_rate=1.0, seed_probability=FIXED_SEED_PROBABILITY),
                           world="square", generations=30, seed=seed)


def _timed_run(cfg, workers):
    with tempfile.TemporaryDirectory() as tmp:
        return benchlib.timed(run_evolution, os.path.join(tmp, "run"), cfg, workers=workers,
                              progress=False, device="engine")


def _timed_workload(cfg, pop, device, repeats):
    return benchlib.median_timed(lambda: evaluate_population(cfg, pop, 0, SerialEvaluator(), device),
                                 repeats)


def _compare(cfg, repeats, name):
    """Generation 0 of ``cfg`` on the engine and on the references: (evaluations, samples,
    engine seconds, golden seconds); the two must agree exactly."""
    pop = initial_population(cfg.machine_config, cfg.ga, cfg.seed)
    P = pop.shape[0]
    evaluate_population(cfg, pop[:2], 0, SerialEvaluator(), "engine")      # compile / load the JIT cache
    t_engine, res = _timed_workload(cfg, pop, "engine", repeats)
    t_golden, ref = _timed_workload(_reference(cfg), pop, "emulator", max(1, repeats - 2))
    for key in ref:
        if not np.array_equal(res[key], ref[key]):
            raise SystemExit(f"the engine's {key} differ from the golden model's: not benchmarking")
    samples = int(res["samples"].sum())
    print(f"{name}: {P} evaluations, {samples} robot samples (identical on both)")
    print(f"  engine: {t_engine:.2f} s = {samples / t_engine:,.0f} samples/s, {P / t_engine:.1f} evaluations/s")
    print(f"  golden: {t_golden:.2f} s = {samples / t_golden:,.0f} samples/s; speedup {t_golden / t_engine:.1f}x")
    return P, samples, t_engine, t_golden


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="3 repeats and a 3-generation experiment")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    cfg = EvolutionConfig()
    repeats = 3 if args.quick else 5
    fixed = EvolutionConfig(EpisodeParams(InterfaceParams(output_size=FIXED_OUTPUT_SIZE)),
                            GAParams(seed_probability=FIXED_SEED_PROBABILITY))
    P, samples, t_engine, t_golden = _compare(fixed, repeats, f"fixed workload (seed probability "
                                              f"{FIXED_SEED_PROBABILITY}, output squares "
                                              f"{FIXED_OUTPUT_SIZE} x {FIXED_OUTPUT_SIZE})")
    _, d_samples, d_engine, d_golden = _compare(cfg, repeats, "today's generation 0 (seed probability "
                                                f"{cfg.ga.seed_probability}, output squares "
                                                f"{cfg.episode.interface.output_size} x "
                                                f"{cfg.episode.interface.output_size})")
    gens = 3 if args.quick else cfg.generations
    wall, rows = _timed_run(EvolutionConfig(cfg.episode, cfg.ga, cfg.world, gens, cfg.seed), args.workers)
    projected = wall / gens * cfg.generations
    print(f"experiment: population {P}, {gens} generations, {args.workers} workers, engine: {wall:.1f} s "
          f"(best fitness {rows[-1]['best']:.3f})"
          + (f"; projected for {cfg.generations} generations: {projected:.0f} s" if gens != cfg.generations else ""))
    early = _earlier(cfg.seed)
    early_wall, early_rows = _timed_run(early, args.workers)
    print(f"the earlier default experiment (square, 1 trial, 'fired', 4000 samples, 4 mm samples): "
          f"{early.generations} generations, {args.workers} workers, engine: {early_wall:.1f} s "
          f"(best fitness {early_rows[-1]['best']:.3f})")
    benchlib.print_result({
        "samples_per_s": round(samples / t_engine), "golden_samples_per_s": round(samples / t_golden),
        "speedup": round(t_golden / t_engine, 2), "evaluations_per_s": round(P / t_engine, 2),
        "default_samples_per_s": round(d_samples / d_engine),
        "default_golden_samples_per_s": round(d_samples / d_golden),
        "default_speedup": round(d_golden / d_engine, 2),
        "experiment_generations": gens, "experiment_wall_s": round(wall, 2),
        "experiment_wall_s_30_generations": round(projected, 1),
        "earlier_experiment_wall_s": round(early_wall, 2), "workers": args.workers})
    return 0


if __name__ == "__main__":
    sys.exit(main())
