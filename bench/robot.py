"""Robot control steps per second: sensing, the controller interface, physics and fitness for
a batch of robots in the default world, without the CoDi module.

Each step does what ``host.robot.episode.evaluate`` does around the module's burst: read the eight
IR sensors (with noise), turn them into drives, turn channel sums into motor commands, move
every robot with motor noise (pymunk crash test) and update the fitness.  The channel sums
stand in for a module's: a reflex (straight on while sensors 1..4 see nothing, else turn
right on the spot), so the robots, all starting at the start pose as a population does,
keep driving about without crashing; a robot that crashes all the same stays in the batch,
stopped, and is sensed and stepped like the others.

The last line printed is a JSON object with ``robot_steps_per_s`` (median over repeats): one
step is one robot sensed, interfaced, moved and scored, without the CoDi module (that is
``bench/evolve.py``'s ``samples_per_s``).
"""

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from host.robot.interface import BrainInterface  # noqa: E402
from host.robot.fitness import ClockwiseProgress  # noqa: E402
from host.robot.khepera import RobotBatch, RobotParams  # noqa: E402
from host.robot.world import load_world  # noqa: E402


def run_once(world, iface, robots, steps, params, seed):
    rb = RobotBatch(world, [seed * 100_000 + i for i in range(robots)], params)
    prog = ClockwiseProgress(world.centre, rb.x, rb.y)
    sums = np.ones((robots, 2), np.int64)
    t0 = time.perf_counter()
    for _ in range(steps):
        values = rb.sense()
        drives, _ = iface.drives(values)
        sums[:, 1] = np.where(values[:, 1:5].max(1) > 100, -1, 1)
        motors = iface.motor_commands(sums)
        rb.move(motors[:, 0], motors[:, 1])
        prog.update(rb.x, rb.y)
    dt = time.perf_counter() - t0
    return dt, int(rb.crashed.sum()), float(prog.fitness.mean())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a short run (a few seconds)")
    ap.add_argument("--robots", type=int, default=100)
    ap.add_argument("--steps", type=int, default=None, help="control steps per repeat")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--world", default="square")
    ap.add_argument("--caster", default="numpy", choices=["numpy", "pymunk"])
    a = ap.parse_args(argv)
    steps = a.steps or (300 if a.quick else 2000)
    repeats = a.repeats or (5 if a.quick else 7)
    world = load_world(a.world)
    iface = BrainInterface()
    params = RobotParams(caster=a.caster)
    run_once(world, iface, a.robots, 20, params, 999)              # warm up
    times = []
    for r in range(repeats):
        dt, crashed, fit = run_once(world, iface, a.robots, steps, params, r)
        times.append(dt)
        print(f"repeat {r}: {steps} steps of {a.robots} robots in {dt:.3f} s "
              f"({a.robots * steps / dt:,.0f} robot steps/s; {crashed} crashed, "
              f"mean fitness {fit:.2f})")
    med = statistics.median(times)
    result = {"bench": "robot", "robots": a.robots, "steps": steps, "repeats": repeats,
              "world": world.name, "caster": a.caster,
              "median_step_ms": 1e3 * med / steps,
              "robot_steps_per_s": a.robots * steps / med}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
