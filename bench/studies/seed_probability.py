"""Generation 0 of the evolution experiment against the neuron seed probability: how many
neurons a random module grows, how far its robot gets, and how many robots react to their
sensors at all (their fitness changes when every sensor is forced to "far").

The workload: ``--population`` random chromosomes drawn from one generator (``--seed``,
default 1234) at each probability, scored like generation 0 of the default experiment (its
world, trials, start poses and noise of run seed 0), once with the sensors and once
blinded.  This is the measurement behind cho-song's default of 0.2 (docs/model.md,
docs/results.md).  The last line printed is a JSON object.

``--output-size`` and ``--burst-steps`` change the controller interface's output squares
and burst length (docs/results.md, "The output squares").

    python bench/studies/seed_probability.py [--population 100] [--p 0.05 0.2 0.35 0.5 0.7] [--output-size 4] [--burst-steps 16]
"""

import dataclasses
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

import numpy as np  # noqa: E402

from host.evolution.experiment import EvolutionConfig  # noqa: E402
from host.robot.interface import InterfaceParams  # noqa: E402
from machine.errors import ConfigError  # noqa: E402
from host.robot.episode import evaluate_trials  # noqa: E402
from host.device import get_backend  # noqa: E402
from machine.chromosome import random_chromosomes  # noqa: E402


def measure(cfg, p, population, seed):
    """Generation-0 figures of ``population`` random chromosomes at seed probability ``p``."""
    pop = random_chromosomes(cfg.machine_config, population, seed, seed_probability=p)
    idx = range(population)
    sighted = evaluate_trials(pop, cfg.world, cfg.episode, cfg.seed, 0, idx, backend=get_backend("engine"))
    blind = evaluate_trials(pop, cfg.world, cfg.episode, cfg.seed, 0, idx, blind=True, backend=get_backend("engine"))
    f = sighted.fitness
    return {"p": p, "neurons_mean": round(float(sighted.neurons.mean()), 1),
            "fitness_mean": round(float(f.mean()), 4), "fitness_best": round(float(f.max()), 3),
            "fitness_top10_mean": round(float(np.sort(f)[-10:].mean()), 3),
            "below_0_01": round(float((f < 0.01).mean()), 2),
            "differs_blind": round(float((np.abs(f - blind.fitness) > 1e-12).mean()), 2)}


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1234, help="seed of the random chromosomes")
    ap.add_argument("--p", type=float, nargs="+", default=[0.05, 0.2, 0.35, 0.5, 0.7],
                    help="seed probabilities to measure")
    ap.add_argument("--output-size", type=int, default=InterfaceParams.output_size,
                    help=f"side of the output squares (default {InterfaceParams.output_size})")
    ap.add_argument("--burst-steps", type=int, default=InterfaceParams.burst_steps,
                    help=f"signaling steps per sensor sample (default {InterfaceParams.burst_steps})")
    args = ap.parse_args(argv)
    if args.population < 1 or any(not 0 <= p <= 1 for p in args.p):
        print("seed_probability: error: --population must be at least 1 and each --p in [0, 1]",
              file=sys.stderr)
        return 2
    try:
        iface = InterfaceParams(output_size=args.output_size, burst_steps=args.burst_steps)
    except ConfigError as e:
        print(f"seed_probability: error: {e}", file=sys.stderr)
        return 2
    default = EvolutionConfig()
    cfg = dataclasses.replace(default, episode=dataclasses.replace(default.episode, interface=iface))
    rows = []
    print("| p | neurons | mean fitness | best | mean of the 10 best | below 0.01 | differs blinded |")
    print("|---|---|---|---|---|---|---|")
    for p in args.p:
        seconds, r = benchlib.timed(measure, cfg, p, args.population, args.seed)
        r["seconds"] = round(seconds, 1)
        rows.append(r)
        print(f"| {p} | {r['neurons_mean']} | {r['fitness_mean']:.4f} | {r['fitness_best']:.3f} | "
              f"{r['fitness_top10_mean']:.3f} | {r['below_0_01']:.0%} | {r['differs_blind']:.0%} |",
              flush=True)
    benchlib.print_result({"population": args.population, "seed": args.seed,
                           "output_size": args.output_size, "burst_steps": args.burst_steps, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
