"""The IR model (host.robot.sensors) as the robot batch reads it: Michel's table at known
distances and angles, the noise, and the ray table."""

import math

import numpy as np
import pytest

from host.robot.khepera import CASTERS, RobotBatch, RobotParams
from host.robot.sensors import (N_SENSORS, RAYS_PER_SENSOR, SENSOR_LAYOUT, SIDE_RAY_DEG,
                                ray_table)
from host.robot.world import World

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


def test_robots_do_not_see_each_other():
    world = wall_world(3900)
    poses = [(1000, 1000, 0.0), (1040, 1000, math.pi)]      # facing each other, 40 mm apart
    r = RobotBatch(world, [0, 1], QUIET, poses=poses)
    assert (r.sense() == 0).all()


def test_the_ray_table():
    rays, reach = ray_table()
    assert rays.shape == (6, N_SENSORS * RAYS_PER_SENSOR) and rays.flags.c_contiguous
    sx, sy, rdx, rdy, fwd, length = rays
    np.testing.assert_allclose(np.hypot(rdx, rdy), 1.0, rtol=0, atol=1e-15)
    for q, (x, y, a) in enumerate(SENSOR_LAYOUT):
        c = RAYS_PER_SENSOR * q
        assert (sx[c:c + 3] == x).all() and (sy[c:c + 3] == y).all()
        assert math.degrees(math.atan2(rdy[c], rdx[c])) == pytest.approx(a)
        assert fwd[c] == 1.0 and fwd[c + 1] == fwd[c + 2] == pytest.approx(math.cos(math.radians(30)))
        assert length[c] == pytest.approx(58.0)
        assert length[c + 1] == length[c + 2] == pytest.approx(40 / math.cos(math.radians(30)))
    assert reach > np.hypot(sx, sy).max() + length.max()
    with pytest.raises(ValueError):
        ray_table(60)


@pytest.mark.parametrize("caster", CASTERS)
def test_every_caster_reads_the_table(caster):
    p = RobotParams(sensor_noise=False, motor_noise=False, caster=caster)
    for depth in (6, 23, 43, 70):
        expected = min(1023, lookup(depth, CENTRE) + 2 * lookup(depth, SIDE))
        assert robot_facing_wall(3, depth, params=p).sense()[0][3] == expected

