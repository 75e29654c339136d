"""The paper's fitness: the clockwise angle S-O-N swept round the world's centre, over 2 pi.

O is the world's centre, S the start, N the robot's present position.  The angle is
accumulated step by step from the wrapped difference of the bearings of N seen from O (the
difference is taken into [-pi, pi), so a small counter-clockwise move subtracts, wobbling
back and forth cancels out, and going round more than half a turn is not read as a short
move the other way.  Fitness is ``clip(total / 2 pi, 0, 1)``; ``total >= 2 pi`` is a lap.
"""

import math

import numpy as np

__all__ = ["ClockwiseProgress", "clockwise_step", "clockwise_fitness", "TWO_PI"]

TWO_PI = 2.0 * math.pi


def _bearings(cx, cy, x, y):
    """Bearing of each (x, y) from (cx, cy), with ``math.atan2`` (batch-independent bits)."""
    return np.array([math.atan2(b - cy, a - cx) for a, b in zip(x.tolist(), y.tolist())])


def clockwise_step(cx, cy, x, y, bearing, total):
    """Add each robot's clockwise angle round (cx, cy) from its last ``bearing`` to (x, y):
    ``total`` and ``bearing`` (arrays) are updated in place (the numpy form of the compiled
    kernels' ``_bearing_step``)."""
    b = _bearings(cx, cy, np.asarray(x, np.float64), np.asarray(y, np.float64))
    d = np.remainder(b - bearing + math.pi, TWO_PI) - math.pi          # [-pi, pi)
    total -= d                                                          # clockwise > 0
    bearing[:] = b


class ClockwiseProgress:
    """Accumulated clockwise angle of a batch of robots round a centre.

    ``total (B,)``: the angle so far (radians, clockwise positive); ``bearing (B,)``: each
    robot's last bearing from the centre.  Both are updated in place, by ``update`` or by the
    robot kernels (``RobotBatch.move_by_sums``).
    """

    def __init__(self, centre, x, y):
        self.cx, self.cy = float(centre[0]), float(centre[1])
        x = np.asarray(x, np.float64).reshape(-1)
        y = np.asarray(y, np.float64).reshape(-1)
        self.bearing = _bearings(self.cx, self.cy, x, y)
        self.total = np.zeros(x.size)

    def update(self, x, y):
        """Add the clockwise angle from the last positions to these; returns ``fitness``."""
        clockwise_step(self.cx, self.cy, x, y, self.bearing, self.total)
        return self.fitness

    @property
    def fitness(self):
        return np.clip(self.total / TWO_PI, 0.0, 1.0)

    @property
    def lap(self):
        return self.total >= TWO_PI

    def select(self, keep):
        new = object.__new__(ClockwiseProgress)
        new.cx, new.cy = self.cx, self.cy
        new.bearing = self.bearing[keep]
        new.total = self.total[keep]
        return new


def clockwise_fitness(path, centre):
    """Fitness of one path ``(T, 2)`` (the first row is S) round ``centre``."""
    p = np.asarray(path, np.float64).reshape(-1, 2)
    prog = ClockwiseProgress(centre, p[:1, 0], p[:1, 1])
    for q in p[1:]:
        prog.update(q[None, 0], q[None, 1])
    return float(prog.fitness[0])
