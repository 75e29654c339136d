"""Trials: each individual is scored from several start poses, each with its own noise.

A trial's start pose is the world's start pose moved by uniform jitter in x, y and heading
(``TrialParams``); the jitter and the trial's noise seed follow from the run's seed, the
generation, the individual's index and the trial number only, so results do not depend on
workers, Dask or resume.  ``check_trials`` refuses a jitter box in which the robot could
touch a wall, before anything runs.
"""

import math
from dataclasses import dataclass

import numpy as np

from machine.params import Params, integer, number, param
from machine.errors import ConfigError

from .world import ROBOT_RADIUS_MM, World, point_in_polygon, point_segment_distance, segments_intersect

__all__ = ["TrialParams", "check_trials", "trial_seed", "start_pose", "POSE_STREAM"]

#: SeedSequence word that separates a trial's pose draws from its noise stream
POSE_STREAM = 0x705E


@dataclass(frozen=True)
class TrialParams(Params):
    """How many trials score an individual and how far their start poses are jittered."""

    KIND = "trial"

    trials: int = param(3, "trials per individual, from jittered start poses", integer(1, 1000))
    jitter_x: float = param(60.0, "mm: the start x is uniform in [-jitter_x, +jitter_x) about "
                            "the world's", number(0.0, 1000.0), option=False)
    jitter_y: float = param(30.0, "mm, likewise", number(0.0, 1000.0), option=False)
    jitter_heading_deg: float = param(20.0, "degrees, likewise", number(0.0, 180.0), option=False)


def _rect_corners(x, y, jx, jy):
    return [(x - jx, y - jy), (x + jx, y - jy), (x + jx, y + jy), (x - jx, y + jy)]


def check_trials(world: World, params: TrialParams, radius=ROBOT_RADIUS_MM):
    """Refuse a jitter box (around ``world.start``) in which the robot's disc could touch
    a wall or leave the free space; returns ``params``."""
    x, y, _ = world.start
    jx, jy = params.jitter_x, params.jitter_y
    corners = _rect_corners(x, y, jx, jy)
    walls = world.segments
    edges = [(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    near = min(float(point_segment_distance(cx, cy, walls).min()) for cx, cy in corners)
    for (ax, ay), (bx, by) in edges:                 # wall endpoints near the box's edges
        e = np.array([[[ax, ay], [bx, by]]])
        for px, py in walls.reshape(-1, 2):
            near = min(near, float(point_segment_distance(px, py, e)[0]))
    crosses = any(segments_intersect(a, b, tuple(map(float, w[0])), tuple(map(float, w[1])))
                  for a, b in edges for w in walls)
    inside = all(point_in_polygon(cx, cy, world.boundary) for cx, cy in corners) and not any(
        kind == "polygon" and point_in_polygon(cx, cy, pts)
        for kind, pts in world.obstacles for cx, cy in corners)
    if crosses or not inside or near <= radius:
        raise ConfigError(
            f"the start jitter (x {x:g} +- {jx:g} mm, y {y:g} +- {jy:g} mm) of world "
            f"{world.name!r} lets the {2 * radius:g} mm robot touch a wall "
            f"({max(0.0, near):.1f} mm from the jitter box); reduce jitter_x / jitter_y")
    return params


def trial_seed(seed, generation, index, trial):
    """The noise seed of one trial of individual ``index`` in ``generation``."""
    return np.random.SeedSequence([int(seed), int(generation), int(index), int(trial)])


def start_pose(world: World, params: TrialParams, seed, generation, index, trial):
    """``(x, y, heading)`` of one trial: the world's start moved by its own jitter draw."""
    rng = np.random.default_rng(np.random.SeedSequence(
        [int(seed), int(generation), int(index), int(trial), POSE_STREAM]))
    u = rng.random(3) * 2.0 - 1.0
    x, y, h = world.start
    return (x + u[0] * params.jitter_x, y + u[1] * params.jitter_y,
            h + math.radians(u[2] * params.jitter_heading_deg))
