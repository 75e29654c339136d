"""Replay one robot and write its figures and trace: used by ``cbm replay`` and at the end
of ``cbm evolve`` (for the run's champion, with the seeds that scored it).

Writes ``trajectory.png``, ``activations.png``, ``module.png`` (the grown module, as the
device that ran the robot grew it) and ``trace.json``."""

import math
import os

import numpy as np

from host.robot.episode import EpisodeParams, TrialResult, evaluate
from host.robot.interface import BrainInterface
from host.robot.trials import start_pose, trial_seed
from machine.files import write_json
from .animation import write_replay_gif
from .figures import plot_activations, plot_module
from .trials import plot_trials

__all__ = ["replay", "FILES", "TRACE_FORMAT", "TRACE_VERSION"]

#: the files ``replay`` writes, in order
FILES = ("trajectory.png", "activations.png", "module.png", "trace.json", "replay.gif")

TRACE_FORMAT = "cbm-replay-trace"
TRACE_VERSION = 2


def replay(segments, world, seed, params: EpisodeParams, out_dir, backend=None, extra=None,
           generation=0, index=0):
    """Run one individual's trials and write its record: ``trajectory.png`` (every trial's
    path), ``activations.png``, ``module.png``, ``trace.json`` and ``replay.gif`` (trial 0).

    Trial k starts from ``start_pose(world, params.trials, seed, generation, index, k)``
    with the noise seed ``trial_seed(...)`` of the same numbers, as in the evolution, so an
    evolved best replayed with its run's seed, generation and index scores what it scored
    there.  Returns the ``TrialResult`` (fitness: the mean over the trials).
    """
    segments = np.asarray(segments)[None]
    T = params.trials.trials
    runs = []
    for k in range(T):
        pose = start_pose(world, params.trials, seed, generation, index, k)
        res = evaluate(segments, world, [trial_seed(seed, generation, index, k)], params,
                       backend=backend, trace_robot=0, poses=[pose])
        runs.append((pose, res))
    result = TrialResult(np.array([np.mean([r.fitness[0] for _, r in runs])]),
                         np.array([np.mean([r.lap[0] for _, r in runs])]),
                         np.array([np.mean([r.crashed[0] for _, r in runs])]),
                         np.array([sum(int(r.samples[0]) for _, r in runs)]),
                         runs[0][1].growth_ticks, runs[0][1].neurons)
    first = runs[0][1]
    os.makedirs(out_dir, exist_ok=True)
    plot_trials(world, [(r.trace, bool(r.lap[0]), bool(r.crashed[0]), float(r.fitness[0])) for _, r in runs],
                os.path.join(out_dir, "trajectory.png"), fitness=float(result.fitness[0]))
    plot_activations(first.trace, os.path.join(out_dir, "activations.png"))
    cfg = BrainInterface(params.interface).config
    plot_module(first.trace.module, cfg.size, os.path.join(out_dir, "module.png"),
                title=f"the robot's module: {int(first.neurons[0])} neurons, "
                      f"grown in {int(first.growth_ticks[0])} ticks")
    trials = [{"trial": k, "start": {"x": p[0], "y": p[1], "heading_deg": math.degrees(p[2])},
               "fitness": float(r.fitness[0]), "lap": bool(r.lap[0]), "crashed": bool(r.crashed[0]),
               "samples": int(r.samples[0])} for k, (p, r) in enumerate(runs)]
    doc = {"format": TRACE_FORMAT, "version": TRACE_VERSION, "world": world.to_dict(),
           "seed": int(seed), "generation": int(generation), "index": int(index),
           "params": params.to_dict(),
           "result": {"fitness": float(result.fitness[0]), "lap_rate": float(result.lap_rate[0]),
                      "crash_rate": float(result.crash_rate[0]), "samples": int(result.samples[0]),
                      "growth_ticks": int(first.growth_ticks[0]),
                      "growth_stable": bool(first.growth_stable[0])},
           "trials": trials, "trace": first.trace.to_dict()}
    if extra:
        doc.update(extra)
    write_json(os.path.join(out_dir, "trace.json"), doc)
    write_replay_gif(world, first.trace, os.path.join(out_dir, "replay.gif"),
                     title=f"trial 0 of {T}")
    return result
