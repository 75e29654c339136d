"""Robot control steps per second: sensing, the controller interface, physics and fitness for
a batch of robots in the default world, without the CoDi module; the compiled robot loop and
the numpy/pymunk reference path measured in the same run.

Each step does what ``host.robot.episode.evaluate`` does around the module's burst
(``RobotBatch.sense_drives`` and ``RobotBatch.move_by_sums``): read the eight IR sensors (with
noise), turn them into drives, turn channel sums into motor commands, move every robot with
motor noise (crash test) and update the fitness.  With ``caster="compiled"`` (the default)
that is two compiled calls a step; with the reference (``--reference numpy``, pymunk crash
test) the same methods run the numpy code.  The channel sums stand in for a module's: a
reflex (straight on while sensors 1..4 see nothing, else turn right on the spot), so the
robots, all starting at the start pose as a population does, keep driving about without
crashing; a robot that crashes all the same stays in the batch, stopped, and is sensed and
stepped like the others.  Both paths run the same seeds, and the bench checks that they end
with the same poses bit for bit (``identical``).

The first-run JIT time of the robot kernels is measured in a fresh process with an empty
numba cache (``jit_compile_s`` wall, ``jit_compile_cpu_s`` CPU: the wall time counts other
processes on a busy machine), and again once that cache is filled (``jit_cached_s``).

With ``--evaluation`` it also times ``bench/speed/evolve_speed.py``'s fixed workload (a whole
evaluation: grow, bursts on the default device and the robot loop) with both paths
(``evaluation_samples_per_s``, ``numpy_evaluation_samples_per_s``, ``evaluation_speedup``).

The last line printed is a JSON object with ``robot_steps_per_s`` (compiled; median over
repeats): one step is one robot sensed, interfaced, moved and scored, without the CoDi module
(that is ``bench/speed/evolve_speed.py``'s ``samples_per_s``); ``numpy_robot_steps_per_s``
(or ``pymunk_...``) for the reference and their ratio ``speedup``.

    python bench/speed/robot_speed.py [--quick] [--evaluation] [--reference numpy|pymunk]
"""

import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
from bench import benchlib  # noqa: E402  (the repository first on sys.path)

import numpy as np  # noqa: E402

from host.robot.interface import BrainInterface  # noqa: E402
from host.robot.fitness import ClockwiseProgress  # noqa: E402
from host.robot.khepera import RobotBatch, RobotParams  # noqa: E402
from host.robot.world import load_world  # noqa: E402

_JIT_SNIPPET = """
import time
t0 = time.perf_counter()
import numpy as np
from host.robot.interface import BrainInterface
from host.robot.fitness import ClockwiseProgress
from host.robot.khepera import RobotBatch
from host.robot.world import load_world
world, iface = load_world("square"), BrainInterface()
rb = RobotBatch(world, [0, 1])
prog = ClockwiseProgress(world.centre, rb.x, rb.y)
t1, c1 = time.perf_counter(), time.process_time()
rb.sense_drives(iface)
rb.move_by_sums(np.ones((2, 2), np.int64), iface, prog)
print(time.perf_counter() - t1, time.process_time() - c1)
"""


def run_once(world, iface, robots, steps, params, seed):
    rb = RobotBatch(world, [seed * 100_000 + i for i in range(robots)], params)
    prog = ClockwiseProgress(world.centre, rb.x, rb.y)
    sums = np.ones((robots, 2), np.int64)
    t0 = time.perf_counter()
    for _ in range(steps):
        values, drives, _ = rb.sense_drives(iface)
        sums[:, 1] = np.where(values[:, 1:5].max(1) > 100, -1, 1)
        rb.move_by_sums(sums, iface, prog)
    dt = time.perf_counter() - t0
    return dt, int(rb.crashed.sum()), float(prog.fitness.mean()), rb.poses


def jit_times():
    """First-call (wall, cpu) seconds of the robot kernels in fresh processes: with an empty
    numba cache, then with that cache filled."""
    with tempfile.TemporaryDirectory() as cache:
        runs = [benchlib.run_python(_JIT_SNIPPET, numba_cache_dir=cache) for _ in range(2)]
    return [tuple(float(v) for v in out.split()) for out in runs]


def evaluation_ab(reference, repeats):
    """``bench/speed/evolve_speed.py``'s fixed workload (generation 0 of the default
    experiment, in this process, on the default device) with the compiled robot loop and with
    the reference: (samples, compiled samples/s, reference samples/s, identical results)."""
    import dataclasses
    from host.evolution.experiment import EvolutionConfig, evaluate_population, SerialEvaluator
    from host.evolution.ga import initial_population
    base = EvolutionConfig()
    pop = initial_population(base.machine_config, base.ga, base.seed)
    cfgs = {c: dataclasses.replace(base, episode=dataclasses.replace(
        base.episode, robot=dataclasses.replace(base.episode.robot, caster=c)))
        for c in ("compiled", reference)}
    times, res = {c: [] for c in cfgs}, {}
    for cfg in cfgs.values():
        evaluate_population(cfg, pop[:4], 0, SerialEvaluator())        # warm up
    for _ in range(repeats):
        for c, cfg in cfgs.items():
            t = time.perf_counter()
            res[c] = evaluate_population(cfg, pop, 0, SerialEvaluator())
            times[c].append(time.perf_counter() - t)
    samples = int(res["compiled"]["samples"].sum())
    same = all((res["compiled"][k] == res[reference][k]).all() for k in res["compiled"])
    return (samples, samples / statistics.median(times["compiled"]),
            samples / statistics.median(times[reference]), same)


def main(argv=None):
    ap = benchlib.parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="a short run (a few seconds)")
    ap.add_argument("--robots", type=int, default=100)
    ap.add_argument("--steps", type=int, default=None, help="control steps per repeat")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--world", default="square")
    ap.add_argument("--reference", "--caster", default="numpy", choices=["numpy", "pymunk"],
                    help="the reference path measured beside the compiled loop")
    ap.add_argument("--no-jit", action="store_true", help="skip measuring the JIT compile time")
    ap.add_argument("--evaluation", action="store_true",
                    help="also time bench/speed/evolve_speed.py's fixed workload (a whole "
                         "evaluation of 100 chromosomes on the default device) with both paths "
                         "(about 20 s)")
    a = ap.parse_args(argv)
    steps = a.steps or (300 if a.quick else 2000)
    repeats = a.repeats or (5 if a.quick else 7)
    world = load_world(a.world)
    iface = BrainInterface()
    paths = {"compiled": RobotParams(caster="compiled"), a.reference: RobotParams(caster=a.reference)}
    for params in paths.values():
        run_once(world, iface, a.robots, 20, params, 999)          # warm up (and compile)
    times = {name: [] for name in paths}
    identical = True
    for r in range(repeats):
        poses = {}
        for name, params in paths.items():
            dt, crashed, fit, poses[name] = run_once(world, iface, a.robots, steps, params, r)
            times[name].append(dt)
            print(f"repeat {r} {name:8s}: {steps} steps of {a.robots} robots in {dt:.3f} s "
                  f"({a.robots * steps / dt:,.0f} robot steps/s; {crashed} crashed, "
                  f"mean fitness {fit:.2f})")
        identical &= bool((poses["compiled"] == poses[a.reference]).all())
    med = {name: statistics.median(t) for name, t in times.items()}
    single = [run_once(world, iface, 1, steps, paths["compiled"], r)[0] for r in range(repeats)]
    result = {"bench": "robot", "robots": a.robots, "steps": steps, "repeats": repeats,
              "world": world.name, "caster": "compiled", "reference": a.reference,
              "median_step_ms": 1e3 * med["compiled"] / steps,
              "robot_steps_per_s": a.robots * steps / med["compiled"],
              f"{a.reference}_robot_steps_per_s": a.robots * steps / med[a.reference],
              "speedup": med[a.reference] / med["compiled"],
              "single_robot_steps_per_s": steps / statistics.median(single),
              "identical": identical}
    if a.evaluation:
        samples, comp, ref, same = evaluation_ab(a.reference, 3)
        print(f"evaluation: {samples} samples, {comp:,.0f} samples/s compiled, {ref:,.0f} with "
              f"{a.reference} ({comp / ref:.2f}x), identical results: {same}")
        result.update({"evaluation_samples_per_s": round(comp),
                       f"{a.reference}_evaluation_samples_per_s": round(ref),
                       "evaluation_speedup": round(comp / ref, 2), "evaluation_identical": same})
    if not a.no_jit:
        (cold, cold_cpu), (cached, _) = jit_times()
        print(f"robot kernels' first call: {cold:.2f} s ({cold_cpu:.2f} s CPU) with an empty "
              f"numba cache, {cached:.2f} s from the cache")
        result.update(jit_compile_s=round(cold, 3), jit_compile_cpu_s=round(cold_cpu, 3),
                      jit_cached_s=round(cached, 3))
    benchlib.print_result(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
