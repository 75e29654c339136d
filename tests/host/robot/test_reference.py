"""The reference robot (host.robot.reference): Michel's table and noise in numpy, the numpy
ray caster against pymunk's segment queries, and the reference kernels' batch."""

import math

import numpy as np

from host.robot.khepera import RobotBatch, RobotParams
from host.robot.reference import (IRSensors, NumpyRayCaster, PymunkRayCaster, RAY_FILTER,
                                  build_space, michel_noise, tabled_value)
from host.robot.sensors import CENTRE_DEPTHS, SIDE_DEPTHS
from host.robot.world import default_world


def test_michel_noise_extremes():
    sums = np.array([0, 6, 7, 100, 1000, 1023, 2000])
    lo = michel_noise(sums, np.zeros(7), np.zeros(7))
    hi = michel_noise(sums, np.full(7, 1 - 1e-12), np.full(7, 1 - 1e-12))
    assert lo.tolist() == [0, 0, 6, 90, 900, 1023, 1023]
    assert hi.tolist() == [6, 6, 7, 109, 1023, 1023, 1023]


def test_tabled_value_boundaries_are_inclusive():
    d = np.array(CENTRE_DEPTHS + (58.0001, np.inf))
    assert tabled_value(d, CENTRE_DEPTHS, [900, 750, 650, 160, 40]).tolist() == [900, 750, 650, 160, 40, 0, 0]
    assert tabled_value(np.array(SIDE_DEPTHS), SIDE_DEPTHS, [1023, 800, 600, 400, 60]).tolist() == \
        [1023, 800, 600, 400, 60]


def _free_poses(world, n, rng):
    out = []
    while len(out) < n:
        x, y = rng.uniform(0, 1000, 2)
        if world.is_free(x, y):
            out.append((x, y, rng.uniform(-math.pi, math.pi)))
    return np.array(out)


def test_numpy_caster_agrees_with_pymunk_segment_queries():
    world = default_world()
    rng = np.random.default_rng(3)
    poses = _free_poses(world, 150, rng)
    # also robots pressed against walls and obstacle corners, where the rays matter most
    near = []
    while len(near) < 150:
        x, y = rng.uniform(0, 1000, 2)
        if world.is_free(x, y) and world.clearance(x, y) < 45:
            near.append((x, y, rng.uniform(-math.pi, math.pi)))
    poses = np.vstack([poses, near])
    x, y, th = poses.T
    c, s = np.cos(th), np.sin(th)
    fast = IRSensors(NumpyRayCaster(world.segments))
    ref = IRSensors(PymunkRayCaster(build_space(world), RAY_FILTER))
    df, dr = fast.ray_depths(x, y, c, s), ref.ray_depths(x, y, c, s)
    assert (np.isinf(df) == np.isinf(dr)).all()
    fin = np.isfinite(df)
    assert fin.sum() > 500                              # the comparison is not vacuous
    np.testing.assert_allclose(df[fin], dr[fin], rtol=0, atol=1e-7)
    assert (fast.read(x, y, c, s) == ref.read(x, y, c, s)).all()


def test_the_pymunk_caster_gives_the_same_robot_readings():
    world = default_world()
    poses = _free_poses(world, 20, np.random.default_rng(5))
    a = RobotBatch(world, range(20), RobotParams(caster="numpy"), poses=poses).sense()
    b = RobotBatch(world, range(20), RobotParams(caster="pymunk"), poses=poses).sense()
    assert (a == b).all()


def test_select_removes_the_dropped_robots_from_the_space():
    world = default_world()
    poses = _free_poses(world, 5, np.random.default_rng(2))
    rb = RobotBatch(world, range(5), RobotParams(caster="numpy"), poses=poses)
    space = rb._kernels.space
    assert len(space.bodies) == 5
    kept = rb.select([0, 3])
    assert len(space.bodies) == 2 and kept._kernels.space is space
    assert [tuple(b.position) for b in kept._kernels._bodies] == [tuple(poses[i, :2]) for i in (0, 3)]
