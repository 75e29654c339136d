"""Replay one robot and write its figures and trace: used by ``cbm replay`` and at the end
of ``cbm evolve`` (for the best individual, with the seed that scored it).

Writes ``trajectory.png``, ``activations.png``, ``module.png`` (the grown module, as the
device that ran the robot grew it) and ``trace.json``."""

import os

import numpy as np

from .episode import EpisodeParams, evaluate
from host.robot.interface import BrainInterface
from host.plots.figures import plot_activations, plot_module, plot_trajectory
from machine.files import write_json

__all__ = ["replay", "TRACE_FORMAT", "TRACE_VERSION"]

TRACE_FORMAT = "cbm-replay-trace"
TRACE_VERSION = 1


def replay(segments, world, seed, params: EpisodeParams, out_dir, backend=None, extra=None):
    """Run one robot, write ``trajectory.png``, ``activations.png``, ``module.png``, ``trace.json``.

    ``seed`` is an int or a ``numpy.random.SeedSequence``; returns the ``EpisodeResult``.
    """
    os.makedirs(out_dir, exist_ok=True)
    res = evaluate(np.asarray(segments)[None], world, [seed], params, backend=backend, trace_robot=0)
    tr = res.trace
    fit, lap, crashed = float(res.fitness[0]), bool(res.lap[0]), bool(res.crashed[0])
    plot_trajectory(world, tr, os.path.join(out_dir, "trajectory.png"), lap, crashed, fit)
    plot_activations(tr, os.path.join(out_dir, "activations.png"))
    cfg = BrainInterface(params.interface).config
    plot_module(tr.module, cfg.size, os.path.join(out_dir, "module.png"),
                title=f"the robot's module: {int(res.neurons[0])} neurons, "
                      f"grown in {int(res.growth_ticks[0])} ticks")
    seed_doc = seed if isinstance(seed, int) else list(getattr(seed, "entropy", []) or []) + \
        list(getattr(seed, "spawn_key", ()))
    doc = {"format": TRACE_FORMAT, "version": TRACE_VERSION, "world": world.to_dict(),
           "seed": seed_doc, "params": params.to_dict(),
           "result": {"fitness": fit, "lap": lap, "crashed": crashed, "samples": int(res.samples[0]),
                      "growth_ticks": int(res.growth_ticks[0]),
                      "growth_stable": bool(res.growth_stable[0])},
           "trace": tr.to_dict()}
    if extra:
        doc.update(extra)
    write_json(os.path.join(out_dir, "trace.json"), doc)
    return res
