"""The default world needs the sensors: no open-loop rhythm of a documented family laps it
more than 10 % of its trials, while a hand-written sensing wall-follower laps at least 90 %,
from the same jittered start poses with the same noise (docs/robot.md, "The world")."""

import numpy as np
import pytest

from host.robot.episode import EpisodeParams, evaluate
from host.robot.open_loop import COMMANDS, RhythmBackend, WallFollowerBackend, rhythms
from host.robot.trials import TrialParams, start_pose, trial_seed
from host.robot.world import DEFAULT_WORLD, load_world


def lap_rates(backend, n, trials, world=DEFAULT_WORLD, tp=TrialParams(), seed=0):
    w = load_world(world)
    poses = [start_pose(w, tp, seed, 0, i, k) for i in range(n) for k in range(trials)]
    seeds = [trial_seed(seed, 0, i, k) for i in range(n) for k in range(trials)]
    r = evaluate(np.zeros((n * trials, 512), np.uint16), w, seeds, EpisodeParams(), backend=backend,
                 poses=poses)
    return r.lap.reshape(n, trials).mean(1)


def test_the_family_holds_the_blind_controllers_named_in_the_issue():
    fam = rhythms()
    assert len(fam) == 1120 and len(set(fam)) == len(fam)
    assert ((1, 1), (1, 0), 8, 1) in fam                  # left +5 always, right 0 one in eight
    assert all(((c, o, n, 0) not in fam) for c in COMMANDS for o in COMMANDS for n in (2, 8))


def _repeat(family, trials):
    return RhythmBackend([f for f in family for _ in range(trials)])


def test_no_open_loop_rhythm_laps_the_default_world():
    fam = rhythms()[::4]                                   # 280 of them, 3 trials each
    rates = lap_rates(_repeat(fam, 3), len(fam), 3)
    assert rates.max() <= 0.1, [fam[i] for i in np.flatnonzero(rates > 0.1)]


def test_a_sensing_wall_follower_laps_the_default_world():
    rates = lap_rates(WallFollowerBackend(), 20, 1, seed=1)
    assert rates.mean() >= 0.9


def test_the_wall_follower_laps_elbow_and_no_rhythm_does():
    """elbow (the corridor that turns left at its elbow) is lapped by a sensing controller
    and, from the jittered start poses, by no open-loop rhythm (docs/robot.md)."""
    assert lap_rates(WallFollowerBackend(), 20, 1, world="elbow", seed=1).mean() >= 0.9
    fam = rhythms()[1::8]                                  # 140 of them, 2 trials each
    assert lap_rates(_repeat(fam, 2), len(fam), 2, world="elbow").max() == 0.0


def test_without_baffles_and_jitter_a_rhythm_does_lap():
    # the contrast that motivates the default: the plain octagon from its fixed start pose
    # is lapped blind by "straight on, right wheel 0 on one sample in eight"
    fam = [((1, 1), (1, 0), 8, 1)]
    assert lap_rates(_repeat(fam, 4), 1, 4, world="octagon", tp=TrialParams(1, 0, 0, 0))[0] >= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("world", [DEFAULT_WORLD, "elbow"])
def test_the_whole_family_fails_over_ten_trials(world):
    fam = rhythms()
    rates = lap_rates(_repeat(fam, 10), len(fam), 10, world=world)
    assert rates.max() <= 0.1
