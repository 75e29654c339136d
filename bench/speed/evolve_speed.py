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
the 30-generation time projected from them), then where its time goes (``_breakdown``: the
same experiment in one process, each part's processor seconds: growth, module setup, the
sample loop split into sensing, burst and motion as measured sample by sample on
generation 0, the evaluation's other Python, the GA, the run-folder files, the final
replay's figures, trace and GIF), the kernels' compilation (a tiny run with an empty
kernel cache against the same run with a warm one, fresh processes), and the experiment with the settings it
had before the sensing evaluation (``earlier_experiment_wall_s``, always 30 generations:
the ``square`` world, one trial from its start pose, neuron outputs that only fire, 4000
samples, the real Khepera's 4 mm samples and 53 mm wheel base, every pair crossing, neuron
seeds with probability 0.05, 2 x 2 output squares; the motor noise is Michel's now).  The
last line printed is a JSON object.

    python bench/speed/evolve_speed.py [--quick] [--workers 2]
"""

import collections
import dataclasses
import os
import sys
import tempfile
import time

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


#: the breakdown's parts: (label, module, function name) of what is timed (exclusive
#: processor time: a part's time leaves out the parts it calls)
_PARTS = [("growth", "host.device.emulator", "EmulatorDevice.grow"),
          ("module setup", "engine.signaling", "ByteSignalState.__init__"),
          ("module setup", "engine.signaling", "ByteSignalState.select"),
          ("module setup", "engine.bitplane", "BitSignalState.__init__"),
          ("module setup", "engine.bitplane", "BitSignalState.select"),
          ("module setup", "host.device.emulator", "EmulatorDevice.select"),
          ("sample loop", "host.robot.khepera", "RobotBatch.run_samples"),
          ("replay: samples (one by one)", "host.robot.khepera", "RobotBatch.sense_drives"),
          ("replay: samples (one by one)", "host.robot.khepera", "RobotBatch.move_by_sums"),
          ("replay: samples (one by one)", "engine.signaling", "ByteSignalState._run"),
          ("replay: samples (one by one)", "engine.bitplane", "BitSignalState._run"),
          ("evaluation: other Python", "host.robot.episode", "evaluate"),
          ("evaluation: other Python", "host.evolution.experiment", "evaluate_population"),
          ("GA", "host.evolution.experiment", "next_generation"),
          ("run folder files", "host.evolution.runfolder", "RunFolder.append_stats"),
          ("run folder files", "host.evolution.runfolder", "RunFolder.save_checkpoint"),
          ("run folder files", "host.evolution.runfolder", "RunFolder.create"),
          ("run folder files", "machine.chromosome", "Chromosome.save"),
          ("replay: fitness.png", "host.plots.figures", "plot_fitness"),
          ("replay: trajectory.png", "host.plots.record", "plot_trials"),
          ("replay: activations.png", "host.plots.record", "plot_activations"),
          ("replay: module.png", "host.plots.record", "plot_module"),
          ("replay: trace.json", "host.plots.record", "write_json"),
          ("replay: replay.gif", "host.plots.record", "write_replay_gif")]


class _Timers:
    """Exclusive processor seconds of the wrapped functions, by label."""

    def __init__(self):
        self.seconds = collections.Counter()
        self._inner = []
        self._undo = []

    def wrap(self, label, module, name):
        import importlib
        owner = importlib.import_module(module)
        *path, attr = name.split(".")
        for p in path:
            owner = getattr(owner, p)
        fn = getattr(owner, attr)

        def timed(*args, **kwargs):
            t = time.process_time()
            self._inner.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                dt = time.process_time() - t
                self.seconds[label] += dt - self._inner.pop()
                if self._inner:
                    self._inner[-1] += dt
        setattr(owner, attr, timed)
        self._undo.append((owner, attr, fn))

    def undo(self):
        for owner, attr, fn in reversed(self._undo):
            setattr(owner, attr, fn)
        self._undo.clear()


def _sample_split(cfg):
    """Processor seconds of sensing, burst and motion over generation 0 of ``cfg``, run
    sample by sample (the same results as the fused loop, whose parts cannot be timed
    apart): the fractions the fused loop's time is split by."""
    from host.device import emulator
    pop = initial_population(cfg.machine_config, cfg.ga, cfg.seed)
    timers = _Timers()
    timers.wrap("sensing", "host.robot.kernels", "sense_batch")
    timers.wrap("burst", "engine.signaling", "ByteSignalState._run")
    timers.wrap("burst", "engine.bitplane", "BitSignalState._run")
    timers.wrap("motion", "host.robot.kernels", "post_batch")
    parts = emulator.EmulatorDevice.burst_parts
    emulator.EmulatorDevice.burst_parts = lambda self: None       # the sample-by-sample path
    try:
        evaluate_population(cfg, pop, 0, SerialEvaluator(), "engine")
    finally:
        emulator.EmulatorDevice.burst_parts = parts
        timers.undo()
    return {k: timers.seconds[k] for k in ("sensing", "burst", "motion")}


def _breakdown(cfg, generations):
    """``(total processor seconds, {part: seconds}, split, samples)`` of the default
    experiment run for ``generations`` in this process (one worker), warm kernel cache."""
    timers = _Timers()
    for label, module, name in _PARTS:
        timers.wrap(label, module, name)
    run_cfg = EvolutionConfig(cfg.episode, cfg.ga, cfg.world, generations, cfg.seed)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.process_time()
            rows = run_evolution(os.path.join(tmp, "run"), run_cfg, workers=1, progress=False,
                                 device="engine")
            total = time.process_time() - t
    finally:
        timers.undo()
    split = _sample_split(cfg)
    return total, dict(timers.seconds), split, sum(r["samples_mean"] for r in rows) * cfg.ga.population


_TINY_RUN = """
import os, sys, tempfile, time
t = time.perf_counter()
from host.commands.cli import main
with tempfile.TemporaryDirectory() as tmp:
    if main(["evolve", "--generations", "1", "--population", "4", "--max-samples", "20",
             "--workers", "1", "--no-progress", "--out", os.path.join(tmp, "run")]):
        sys.exit(1)
print(time.perf_counter() - t)
"""


def _compile_seconds(repeats):
    """``(cold, warm)`` median seconds of a tiny ``cbm evolve`` (every kernel a run uses)
    in a fresh process, with an empty kernel cache and with the one the cold run filled."""
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(float(benchlib.run_python(_TINY_RUN, numba_cache_dir=cache).split()[-1]))
            warm.append(float(benchlib.run_python(_TINY_RUN, numba_cache_dir=cache).split()[-1]))
    return sorted(cold)[len(cold) // 2], sorted(warm)[len(warm) // 2]


def _print_breakdown(total, parts, split, samples, gens):
    loop = parts.get("sample loop", 0.0)
    s_total = sum(split.values()) or 1.0
    print(f"where the time goes: the default experiment, {gens} generations, one process, "
          f"{total:.1f} processor seconds ({samples:,.0f} evaluation samples; load "
          f"{os.getloadavg()[0]:.2f})")
    for label, sec in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"  {label:32s} {sec:7.2f} s  {100 * sec / total:5.1f} %")
        if label == "sample loop":
            for k, v in split.items():
                print(f"    {k:30s} {loop * v / s_total:7.2f} s  (as sample by sample on generation 0)")
    print(f"  {'(not in a part: imports, ...)':32s} {total - sum(parts.values()):7.2f} s")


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
    b_gens = 3 if args.quick else cfg.generations
    total, parts, split, b_samples = _breakdown(cfg, b_gens)
    _print_breakdown(total, parts, split, b_samples, b_gens)
    cold, warm = _compile_seconds(1 if args.quick else 3)
    print(f"kernel compilation: a tiny cbm evolve takes {cold:.1f} s with an empty kernel cache, "
          f"{warm:.1f} s with a warm one: {cold - warm:.1f} s compiling")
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
        "earlier_experiment_wall_s": round(early_wall, 2), "workers": args.workers,
        "default_samples_per_s_per_core": round(d_samples / d_engine),
        "breakdown_generations": b_gens, "breakdown_cpu_s": round(total, 2),
        "breakdown_s": {k: round(v, 2) for k, v in sorted(parts.items(), key=lambda kv: -kv[1])},
        "sample_loop_split_s": {k: round(parts.get("sample loop", 0.0) * v / (sum(split.values()) or 1.0), 2)
                                for k, v in split.items()},
        "compile_s": round(cold - warm, 2), "tiny_run_cold_s": round(cold, 2),
        "tiny_run_warm_s": round(warm, 2)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
