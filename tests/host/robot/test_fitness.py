"""The clockwise angle S-O-N / 2 pi."""

import math

import numpy as np
import pytest

from host.robot.fitness import ClockwiseProgress, clockwise_fitness

O = (500.0, 500.0)


def arc(start_deg, sweep_deg, n=200, r=300.0):
    """Points on a circle round O from start_deg, sweeping sweep_deg (negative: clockwise)."""
    a = np.radians(start_deg + np.linspace(0, sweep_deg, n + 1))
    return np.stack([O[0] + r * np.cos(a), O[1] + r * np.sin(a)], 1)


def test_a_full_clockwise_circle_is_one_and_a_lap():
    assert clockwise_fitness(arc(-90, -360), O) == pytest.approx(1.0)
    p = arc(-90, -364, n=52)                    # 7 degree steps: 357 then 364 degrees
    prog = ClockwiseProgress(O, p[:1, 0], p[:1, 1])
    laps = []
    for q in p[1:]:
        prog.update(q[None, 0], q[None, 1])
        laps.append(bool(prog.lap[0]))
    assert laps[-1] and not any(laps[:-1])
    assert prog.fitness[0] == 1.0


def test_a_quarter_is_a_quarter():
    assert clockwise_fitness(arc(-90, -90), O) == pytest.approx(0.25)
    assert clockwise_fitness(arc(37, -90, n=7), O) == pytest.approx(0.25)


def test_three_quarters_in_big_steps_are_not_read_as_a_short_way_back():
    assert clockwise_fitness(arc(-90, -270, n=4), O) == pytest.approx(0.75)


def test_a_small_counter_clockwise_move_is_about_zero():
    f = clockwise_fitness(arc(-90, 5), O)
    assert f == 0.0
    prog = ClockwiseProgress(O, [500.0], [200.0])
    prog.update(np.array([510.0]), np.array([200.0]))       # counter-clockwise below O
    assert prog.total[0] < 0 and prog.fitness[0] == 0.0


def test_wobbling_back_and_forth_does_not_accumulate():
    path = [arc(-90, 0, n=1)[0]]
    for _ in range(50):
        path += list(arc(-90, -20, n=4)[1:]) + list(arc(-110, 20, n=4)[1:])
    assert clockwise_fitness(np.array(path), O) == pytest.approx(0.0, abs=1e-9)
    path += list(arc(-90, -20, n=4)[1:])
    assert clockwise_fitness(np.array(path), O) == pytest.approx(20 / 360)


def test_going_back_after_progress_subtracts():
    p = np.vstack([arc(-90, -180), arc(-270, 90)[1:]])
    assert clockwise_fitness(p, O) == pytest.approx(0.25)


def test_fitness_is_clipped_to_one_after_more_than_a_lap():
    assert clockwise_fitness(arc(-90, -500, n=400), O) == 1.0


def test_a_batch_equals_each_robot_alone_and_select_keeps_totals():
    rng = np.random.default_rng(0)
    paths = rng.normal(0, 40, (5, 60, 2)).cumsum(1) + np.array([500, 150])
    prog = ClockwiseProgress(O, paths[:, 0, 0], paths[:, 0, 1])
    for k in range(1, 60):
        prog.update(paths[:, k, 0], paths[:, k, 1])
    for i in range(5):
        assert prog.fitness[i] == clockwise_fitness(paths[i], O)
    sel = prog.select(np.array([4, 1]))
    assert sel.total.tolist() == [prog.total[4], prog.total[1]]


def test_the_start_angle_does_not_matter():
    for start in (-90, 0, 45, 179, 180, 270):
        assert clockwise_fitness(arc(start, -180), O) == pytest.approx(0.5)
    assert math.isclose(clockwise_fitness(arc(-90, -72), (500, 500)), 0.2)
