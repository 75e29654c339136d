"""The robot batch: differential drive, motor noise, crashes, seeds and batching."""

import math

import numpy as np
import pytest

from machine.errors import ConfigError, InputError
from host.robot.khepera import CASTERS, RobotBatch, RobotParams
from host.robot.world import World, default_world, load_world

#: the kinematics tests below use the real Khepera's numbers (53 mm base, 8 mm/s a unit:
#: 4 mm a sample at +5); the defaults are Michel's (test_the_defaults_are_michels_motion)
KHEPERA = dict(wheel_base=53.0, speed_unit=8.0)
QUIET = RobotParams(sensor_noise=False, motor_noise=False, **KHEPERA)


def open_world(wall_x=None):
    """A 3 m square with nothing in it (and optionally a wall at x = wall_x)."""
    obstacles = [] if wall_x is None else [{"segment": [[wall_x, 100], [wall_x, 2900]]}]
    return World.from_dict({
        "format": "cbm-world", "version": 1, "name": "open", "units": "mm",
        "size": [3000, 3000], "centre": [1500, 1500],
        "start": {"x": 1000, "y": 1500, "heading_deg": 0},
        "boundary": [[0, 0], [3000, 0], [3000, 3000], [0, 3000], [0, 0]],
        "obstacles": obstacles})


def drive(robot, left, right, steps):
    for _ in range(steps):
        robot.move(np.full(robot.n, left), np.full(robot.n, right))


def test_straight_driving_covers_the_expected_distance():
    r = RobotBatch(open_world(), [0], QUIET)
    drive(r, 5, 5, 50)
    # 5 units * 8 mm/s * 0.1 s = 4 mm a step
    assert r.x[0] == pytest.approx(1000 + 50 * 4.0, abs=1e-9)
    assert r.y[0] == pytest.approx(1500, abs=1e-9)
    assert r.theta[0] == 0
    drive(r, -5, -5, 25)
    assert r.x[0] == pytest.approx(1100, abs=1e-9)


def test_speed_unit_and_dt_are_parameters():
    r = RobotBatch(open_world(), [0], RobotParams(speed_unit=2.0, dt=0.5, sensor_noise=False,
                                                  motor_noise=False))
    drive(r, 5, 5, 10)
    assert r.x[0] == pytest.approx(1000 + 10 * 5 * 2.0 * 0.5)


def test_spinning_in_place():
    r = RobotBatch(open_world(), [0], QUIET)
    drive(r, -5, 5, 10)
    omega = (40 - (-40)) / 53.0 * 0.1                 # rad per step, counter-clockwise
    assert r.x[0] == pytest.approx(1000, abs=1e-9) and r.y[0] == pytest.approx(1500, abs=1e-9)
    assert r.theta[0] == pytest.approx(10 * omega)
    drive(r, 5, -5, 10)
    assert r.theta[0] == pytest.approx(0, abs=1e-12)


def test_one_wheel_turns_clockwise_round_the_other():
    r = RobotBatch(open_world(), [0], QUIET)
    steps = round(2 * math.pi / (40 / 53.0 * 0.1))
    xs, ys = [], []
    for _ in range(steps):
        drive(r, 5, 0, 1)
        xs.append(r.x[0])
        ys.append(r.y[0])
    # the right (stopped) wheel is the centre: 26.5 mm to the right of the start
    d = np.hypot(np.array(xs) - 1000, np.array(ys) - (1500 - 26.5))
    np.testing.assert_allclose(d, 26.5, atol=0.05)
    assert r.theta[0] == pytest.approx(-(steps * 40 / 53.0 * 0.1) + 2 * math.pi, abs=1e-9)


def test_the_defaults_are_michels_motion():
    """Michel's SolveEffectors: (L + R) / 4 mm along the heading, (R - L) / 100 rad a step."""
    p = RobotParams(sensor_noise=False, motor_noise=False)
    assert (p.wheel_base, p.speed_unit * p.dt) == (50.0, 0.5)
    for left, right in ((5, 5), (5, 0), (-5, 5), (3, -2), (10, 7)):
        r = RobotBatch(open_world(), [0], p)
        drive(r, left, right, 1)
        turn = (right - left) / 100.0
        dist = (left + right) / 4.0
        assert r.theta[0] == pytest.approx(turn, abs=1e-12)
        # half the turn before the move and half after: the move is along the mid heading
        assert r.x[0] == pytest.approx(1000 + dist * math.cos(turn / 2), abs=1e-12)
        assert r.y[0] == pytest.approx(1500 + dist * math.sin(turn / 2), abs=1e-12)


def test_motor_noise_scales_displacement_and_turning():
    p = RobotParams(sensor_noise=False, motor_noise=True, **KHEPERA)
    r = RobotBatch(open_world(), range(64), p)
    drive(r, 5, 5, 1)
    assert ((r.x - 1000 >= 3.6) & (r.x - 1000 <= 4.4)).all()
    assert np.ptp(r.x) > 0.3
    assert (r.y == 1500).all()                          # no heading change: no sideways move
    r = RobotBatch(open_world(), range(64), p)
    drive(r, -5, 5, 1)
    omega = 80 / 53.0 * 0.1
    assert ((r.theta >= 0.95 * omega - 1e-12) & (r.theta <= 1.05 * omega + 1e-12)).all()


def test_a_crash_is_detected_and_the_robot_stops_at_its_last_free_pose():
    world = open_world(wall_x=1200)
    r = RobotBatch(world, [0], QUIET)
    crashed_at = None
    for k in range(100):
        before = r.x[0]
        hit = r.move(np.array([5]), np.array([5]))
        if hit[0]:
            crashed_at = k
            assert r.x[0] == before                    # put back, not moved into the wall
            break
    assert crashed_at is not None and r.crashed[0]
    # it stopped within one step of touching: 1200 - 27.5 - 4 <= x < 1200 - 27.5
    assert 1200 - 27.5 - 4 - 1e-9 <= r.x[0] < 1200 - 27.5
    assert crashed_at == math.ceil((1200 - 27.5 - 1000) / 4) - 1
    x = r.x.copy()
    drive(r, -5, 5, 5)
    assert (r.x == x).all() and r.crashed[0]           # it stays stopped


def test_touching_is_a_crash_and_near_is_not():
    world = open_world(wall_x=1200)
    p = RobotParams(speed_unit=1.0, dt=0.1, sensor_noise=False, motor_noise=False)
    # each step moves 0.5 mm; start 0.7 mm short of contact: the 2nd step touches
    r = RobotBatch(world, [0], p, poses=[(1200 - 27.5 - 0.7, 1500, 0)])
    assert not r.move(np.array([5]), np.array([5]))[0]
    assert r.move(np.array([5]), np.array([5]))[0]
    assert r.x[0] == pytest.approx(1200 - 27.5 - 0.2)


def test_crash_on_an_obstacle_corner_and_boundary():
    w = load_world("square")
    poses = [(500, 40, -math.pi / 2), (250, 215, -math.pi / 2), (300, 205, math.atan2(-25, -20))]
    r = RobotBatch(w, [0, 1, 2], QUIET, poses=poses)
    drive(r, 5, 5, 10)
    assert r.crashed.tolist() == [True, True, True]
    assert all(w.clearance(x, y) > 27.5 for x, y in zip(r.x, r.y))


def test_robots_do_not_collide_with_each_other():
    r = RobotBatch(open_world(), [0, 1], QUIET, poses=[(1000, 1500, 0), (1000, 1500, math.pi)])
    drive(r, 5, 5, 20)
    assert not r.crashed.any()
    assert r.x[0] == pytest.approx(1080) and r.x[1] == pytest.approx(920)


def _random_run(world, seeds, poses, commands, params, keep_at=None, keep=None):
    r = RobotBatch(world, seeds, params, poses=poses)
    ids = np.arange(len(seeds))
    log = {i: [] for i in ids.tolist()}
    for k, (left, right) in enumerate(commands):
        if keep_at is not None and k == keep_at:
            r = r.select(keep)
            ids = ids[keep]
        v = r.sense()
        r.move(left[ids], right[ids])
        for j, i in enumerate(ids.tolist()):
            log[i].append((v[j].tolist(), r.x[j], r.y[j], r.theta[j], bool(r.crashed[j])))
    return log


def _setup(n=7, steps=120, seed=11):
    w = default_world()
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        x, y = rng.uniform(0, 1000, 2)
        if w.is_free(x, y):
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    commands = [(rng.choice([-5, 0, 5], n), rng.choice([-5, 0, 5], n)) for _ in range(steps)]
    return w, np.array(poses), commands


@pytest.mark.parametrize("caster", CASTERS)
def test_many_robots_stepped_together_equal_each_stepped_alone(caster):
    w, poses, commands = _setup()
    p = RobotParams(caster=caster)                     # all noise on
    seeds = [101, 5, 7, 9000, 3, 42, 17]
    together = _random_run(w, seeds, poses, commands, p)
    assert any(entries[-1][4] for entries in together.values())    # some crash, some do not
    assert not all(entries[-1][4] for entries in together.values())
    for i in range(len(seeds)):
        alone = _random_run(w, [seeds[i]], poses[i:i + 1],
                            [(a[i:i + 1], b[i:i + 1]) for a, b in commands], p)
        assert alone[0] == together[i]
    # and in another order
    order = [3, 1, 6, 0, 2, 5, 4]
    shuffled = _random_run(w, [seeds[i] for i in order], poses[order],
                           [(a[order], b[order]) for a, b in commands], p)
    for j, i in enumerate(order):
        assert shuffled[j] == together[i]


@pytest.mark.parametrize("caster", CASTERS)
def test_select_keeps_the_kept_robots_runs_unchanged(caster):
    w, poses, commands = _setup()
    seeds = list(range(7))
    p = RobotParams(caster=caster)
    full = _random_run(w, seeds, poses, commands, p)
    keep = np.array([True, False, True, True, False, False, True])
    part = _random_run(w, seeds, poses, commands, p, keep_at=70, keep=keep)
    for i in np.flatnonzero(keep).tolist():
        assert part[i] == full[i]


def test_same_seed_same_run_and_other_seeds_differ():
    w, poses, commands = _setup(n=3)
    a = _random_run(w, [1, 2, 3], poses, commands, RobotParams())
    b = _random_run(w, [1, 2, 3], poses, commands, RobotParams())
    c = _random_run(w, [4, 5, 6], poses, commands, RobotParams())
    assert a == b
    assert a != c


@pytest.mark.parametrize("caster", CASTERS)
def test_a_replaced_batch_cannot_be_used(caster):
    r = RobotBatch(open_world(), [0, 1], RobotParams(caster=caster))
    r2 = r.select([1])
    assert r2.n == 1
    with pytest.raises(RuntimeError):
        r.sense()


@pytest.mark.parametrize("caster", CASTERS)
def test_too_fast_a_step_is_refused(caster):
    r = RobotBatch(open_world(), [0], RobotParams(speed_unit=100.0, dt=1.0, caster=caster))
    with pytest.raises(InputError, match="radius"):
        r.move(np.array([5]), np.array([5]))
    assert r.x[0] == 1000 and r.steps == 0             # nothing moved


def test_robot_params_validate_and_round_trip():
    p = RobotParams(wheel_base=50, motor_noise=False)
    assert RobotParams.from_dict(p.to_dict()) == p
    assert RobotParams().caster == "compiled"
    for c in CASTERS:                                  # older run folders say "numpy"
        assert RobotParams.from_dict({"caster": c}).caster == c
    for bad in ({"wheel_base": 0}, {"dt": -1}, {"sensor_noise": 1}, {"caster": "gpu"},
                {"side_ray_deg": 90}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            RobotParams(**bad)
    with pytest.raises(ConfigError, match="colour"):
        RobotParams.from_dict({"colour": 1})


@pytest.mark.parametrize("caster", CASTERS)
def test_each_step_takes_the_next_row_of_the_robots_own_noise_stream(caster):
    """Robots standing still (commands 0: motor noise moves nothing) near a wall read
    Michel's noise of row k of their own stream at step k, across noise blocks."""
    from host.robot.khepera import NOISE_BLOCK
    from host.robot.reference import michel_noise
    from host.robot.sensors import NOISE_COLUMNS, LOW_COLUMN, N_SENSORS
    world = open_world(wall_x=1060)
    poses = [(1000, 1500, 0.0), (1010, 1400, 0.3)]
    seeds = [5, 77]
    clean = RobotBatch(world, seeds, RobotParams(sensor_noise=False, motor_noise=False, caster=caster),
                       poses=poses).sense()
    assert (clean > 100).any()
    r = RobotBatch(world, seeds, RobotParams(caster=caster), poses=poses)
    steps = 2 * NOISE_BLOCK + 5
    got = []
    for _ in range(steps):
        got.append(r.sense())
        r.move(np.zeros(2), np.zeros(2))
    assert r.steps == steps and (r.x == [1000, 1010]).all()
    for i, s in enumerate(seeds):
        g = np.random.default_rng(s)
        rows = np.concatenate([g.random((NOISE_BLOCK, NOISE_COLUMNS)) for _ in range(3)])[:steps]
        want = michel_noise(clean[i][None], rows[:, :N_SENSORS], rows[:, LOW_COLUMN:LOW_COLUMN + N_SENSORS])
        assert (np.array([v[i] for v in got]) == want).all()
