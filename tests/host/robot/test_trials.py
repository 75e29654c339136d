"""host.robot.trials: start poses that follow from (seed, generation, index, trial) only,
inside the declared jitter, and a refusal of a jitter box that reaches a wall."""

import math

import pytest

from host.robot.trials import TrialParams, check_trials, start_pose, trial_seed
from host.robot.world import load_world
from machine.errors import ConfigError


def test_poses_are_deterministic_distinct_and_inside_the_jitter():
    w = load_world("octagon")
    p = TrialParams(trials=3, jitter_x=60, jitter_y=30, jitter_heading_deg=20)
    poses = [start_pose(w, p, 7, 2, 5, t) for t in range(50)]
    assert poses[:3] == [start_pose(w, p, 7, 2, 5, t) for t in range(3)]
    assert len(set(poses)) == 50
    x0, y0, h0 = w.start
    for x, y, h in poses:
        assert abs(x - x0) <= 60 and abs(y - y0) <= 30 and abs(h - h0) <= math.radians(20)
        assert w.is_free(x, y)
    # another seed, generation or index moves the poses
    assert start_pose(w, p, 8, 2, 5, 0) != poses[0]
    assert start_pose(w, p, 7, 3, 5, 0) != poses[0]
    assert start_pose(w, p, 7, 2, 6, 0) != poses[0]


def test_trial_seeds_differ_per_trial():
    a, b = trial_seed(1, 2, 3, 0), trial_seed(1, 2, 3, 1)
    assert a.generate_state(2).tolist() != b.generate_state(2).tolist()


def test_no_jitter_gives_the_worlds_start():
    w = load_world("square")
    assert start_pose(w, TrialParams(1, 0, 0, 0), 0, 0, 0, 0) == w.start


@pytest.mark.parametrize("kw,msg", [
    (dict(trials=0), "trials must be an integer in 1..1000, not 0"),
    (dict(trials=1.5), "trials must be an integer in 1..1000"),
    (dict(jitter_x=-1), "jitter_x must be a number in 0..1000"),
    (dict(jitter_heading_deg=float("nan")), "jitter_heading_deg must be a number"),
])
def test_bad_trial_parameters_are_named(kw, msg):
    with pytest.raises(ConfigError, match=msg):
        TrialParams(**kw)


def test_a_jitter_that_reaches_a_wall_is_refused():
    w = load_world("octagon")                      # start y = 110, the wall at y = 0
    check_trials(w, TrialParams(jitter_x=60, jitter_y=30))
    with pytest.raises(ConfigError, match="lets the 55 mm robot touch a wall"):
        check_trials(w, TrialParams(jitter_x=60, jitter_y=90))
    with pytest.raises(ConfigError, match="touch a wall"):
        check_trials(w, TrialParams(jitter_x=400, jitter_y=10))


def test_round_trip():
    p = TrialParams(4, 10, 20, 5)
    assert TrialParams.from_dict(p.to_dict()) == p
    with pytest.raises(ConfigError, match="unknown trial parameter 'n'"):
        TrialParams.from_dict({"n": 3})
