"""The IR model: Michel's table at known distances and angles, the noise, and the numpy
ray caster against pymunk's segment queries."""

import math

import numpy as np
import pytest

from host.robot.khepera import RobotBatch, RobotParams, build_space, RAY_FILTER
from host.robot.sensors import (IRSensors, NumpyRayCaster, PymunkRayCaster, SENSOR_LAYOUT, SIDE_RAY_DEG, michel_noise, tabled_value, CENTRE_DEPTHS, SIDE_DEPTHS)
from host.robot.world import World, default_world

QUIET = RobotParams(sensor_noise=False, motor_noise=False)
NOISY = RobotParams(sensor_noise=True, motor_noise=False)

# Michel's table written out (depth mm -> value), as the test's own reference
CENTRE = [(12, 900), (20, 750), (32, 650), (44, 160), (58, 40)]
SIDE = [(4, 1023), (8, 800), (16, 600), (26, 400), (40, 60)]


def lookup(depth, table):
    for d, v in table:
        if depth <= d:
            return v
    return 0


def wall_world(x_wall):
    """A big empty world with one long vertical wall at x = x_wall."""
    return World.from_dict({
        "format": "cbm-world", "version": 1, "name": "wall", "units": "mm",
        "size": [4000, 4000], "centre": [2000, 2000],
        "start": {"x": 3000, "y": 2000, "heading_deg": 0},
        "boundary": [[0, 0], [4000, 0], [4000, 4000], [0, 4000], [0, 0]],
        "obstacles": [{"segment": [[x_wall, 100], [x_wall, 3900]]}]})


def robot_facing_wall(sensor, depth, angle_deg=0.0, params=QUIET, seed=0):
    """A robot whose ``sensor`` axis meets the wall x = 2000 at ``angle_deg`` from the wall's
    normal, the sensor being ``depth`` mm from the wall (perpendicular)."""
    sx, sy, sa = SENSOR_LAYOUT[sensor]
    theta = math.radians(angle_deg - sa)            # the sensor faces +x rotated by angle_deg
    c, s = math.cos(theta), math.sin(theta)
    x = 2000 - depth - (c * sx - s * sy)
    y = 2000 - (s * sx + c * sy)
    return RobotBatch(wall_world(2000), [seed], params, poses=[(x, y, theta)])


@pytest.mark.parametrize("depth,expected", [(2, 1023), (18, 1023), (27, 770), (35, 280),
                                            (42, 160), (50, 40), (60, 0)])
def test_front_sensors_facing_a_wall_give_the_table(depth, expected):
    for sensor in (2, 3):
        v = robot_facing_wall(sensor, depth).sense()[0]
        assert v[sensor] == expected, (sensor, depth)


@pytest.mark.parametrize("sensor", range(8))
def test_every_sensor_reads_the_table_along_its_axis(sensor):
    for depth in (6, 14, 23, 30, 38, 43, 55, 70):
        expected = min(1023, lookup(depth, CENTRE) + 2 * lookup(depth, SIDE))
        assert robot_facing_wall(sensor, depth).sense()[0][sensor] == expected


@pytest.mark.parametrize("angle", [-40, -25, -10, 15, 25, 40])
@pytest.mark.parametrize("depth", [8, 20, 33, 45])
def test_values_at_an_angle_follow_the_ray_geometry(angle, depth):
    # the centre ray meets the wall after depth / cos(angle); a side ray at angle +- 30 deg
    # after depth / cos(angle +- 30), its forward depth being that times cos 30
    a, sa = math.radians(angle), math.radians(SIDE_RAY_DEG)
    expected = lookup(depth / math.cos(a), CENTRE)
    for side in (a + sa, a - sa):
        if abs(side) < math.pi / 2:
            expected += lookup(depth / math.cos(side) * math.cos(sa), SIDE)
    expected = min(expected, 1023)
    assert robot_facing_wall(2, depth, angle).sense()[0][2] == expected


def test_a_known_oblique_reading():
    # 25 deg off the normal, 33 mm: centre 36.4 mm -> 160, one side 28.7 mm -> 60, the
    # other 49.8 mm -> nothing
    assert robot_facing_wall(2, 33, 25).sense()[0][2] == 220


def test_sensors_facing_away_see_nothing():
    r = robot_facing_wall(2, 10)
    v = r.sense()[0]
    assert v[6] == 0 and v[7] == 0 and v[0] == 0 and v[5] == 0


def test_noise_stays_within_ten_percent_and_low_readings_are_random():
    for depth, clean in ((35, 280), (42, 160), (27, 770)):
        vals = np.array([robot_facing_wall(2, depth, params=NOISY, seed=s).sense()[0][2]
                         for s in range(200)])
        assert vals.min() >= math.floor(0.9 * clean) and vals.max() <= math.floor(1.1 * clean)
        assert len(set(vals.tolist())) > 10               # it is noisy
        assert abs(vals.mean() - clean) < 0.03 * clean    # and centred on the table value
    far = np.array([robot_facing_wall(2, 80, params=NOISY, seed=s).sense()[0][2] for s in range(200)])
    assert set(far.tolist()) == set(range(7))            # nothing seen: random 0..6
    close = [robot_facing_wall(2, 3, params=NOISY, seed=s).sense()[0][2] for s in range(50)]
    assert set(close) == {1023}                           # above 1022: exactly 1023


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


def test_robots_do_not_see_each_other():
    world = wall_world(3900)
    poses = [(1000, 1000, 0.0), (1040, 1000, math.pi)]      # facing each other, 40 mm apart
    r = RobotBatch(world, [0, 1], QUIET, poses=poses)
    assert (r.sense() == 0).all()
