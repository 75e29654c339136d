"""The batched evaluation loop, with a scripted back end and with the emulator."""

import math

import numpy as np
import pytest

from machine import Phenotype, random_chromosomes
from machine.errors import ChromosomeError, ConfigError, InputError
from host.robot.interface import BrainInterface, InterfaceParams
from host.device import DeviceBackend
from host.robot.episode import EpisodeParams, evaluate
from host.robot.open_loop import WallFollowerBackend
from host.robot.khepera import RobotParams
from host.robot.world import World, default_world, load_world

QUIET = RobotParams(sensor_noise=False, motor_noise=False)
#: wheel travel per motor unit and sample, and the distance of a (+5, +5) sample
MM = QUIET.speed_unit * QUIET.dt
STEP = 5 * MM

#: the compiled engine, the CoDi back end of these evaluations
ENGINE = DeviceBackend("engine")


def blank_modules(n):
    """What a stand-in back end reports of its grown modules: blank, no neurons."""
    return Phenotype(*(np.zeros((n, 8 * 8 * 8), t) for t in (np.uint8, np.uint8, np.int8, np.int8)))


class ScriptedModules:
    """Channel sums given per robot (by population index), whatever the drives."""

    def __init__(self, sums, ids, log):
        self.sums, self.ids, self.log = sums, ids, log
        self.ticks = np.full(len(ids), 5)
        self.stable = np.ones(len(ids), bool)
        self.phenotype, self.neurons = blank_modules(len(ids)), np.zeros(len(ids), int)

    def burst(self, drives, steps):
        assert drives.shape == (len(self.ids), 144)
        self.log.append(self.ids.tolist())
        return self.sums[self.ids]

    def select(self, keep):
        return ScriptedModules(self.sums, self.ids[keep], self.log)


class ScriptedBackend:
    def __init__(self, sums):
        self.sums = np.asarray(sums)
        self.log = []

    def grow(self, config, segments):
        return ScriptedModules(self.sums, np.arange(segments.shape[0]), self.log)


def test_a_wall_follower_seeing_only_the_drives_laps_the_octagon_with_noise():
    r = evaluate(blank(2), "octagon", [0, 1], EpisodeParams(max_samples=2500),
                 backend=WallFollowerBackend())
    assert r.lap.all() and (r.fitness == 1.0).all() and not r.crashed.any()
    assert (r.samples < 2500).all()


def blank(n):
    return np.zeros((n, 512), np.uint16)


def ring_world():
    """An empty square whose centre O is the pivot of a robot turning on its right wheel."""
    return World.from_dict({
        "format": "cbm-world", "version": 1, "name": "pivot", "units": "mm",
        "size": [1000, 1000], "centre": [500, 500],
        "start": {"x": 500, "y": 500 - QUIET.wheel_base / 2, "heading_deg": 180},
        "boundary": [[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]]})


def test_driving_straight_crashes_into_the_first_box_and_scores_where_it_stopped():
    be = ScriptedBackend([[1, 1]])
    p = EpisodeParams(robot=QUIET, max_samples=500)
    r = evaluate(blank(1), load_world("square"), [0], p, backend=be, trace_robot=0)
    # start x = 500 heading west, box face at x = 280: contact at x = 307.5, STEP mm a step
    assert r.crashed[0] and not r.lap[0]
    assert r.samples[0] == math.floor((500 - 307.5) / STEP) + 1     # overlap, not contact, is a crash
    x, y, _ = r.final_pose[0]
    assert 307.5 <= x < 307.5 + STEP and y == 150
    expected = (math.atan2(-350, -500 + x) - math.atan2(-350, 0)) / (2 * math.pi)
    assert r.fitness[0] == pytest.approx(-expected) and r.fitness[0] > 0
    t = r.trace
    assert t.poses.shape == (r.samples[0] + 1, 3) and t.sensors.shape == (r.samples[0], 8)
    assert (t.motors == 5).all() and (t.channel_sums == 1).all()
    assert t.fitness[-1] == r.fitness[0] and (np.diff(t.fitness) >= 0).all()
    assert t.inputs[0].tolist() == [32, 32, 32, 32] and t.inputs[-1, 1] < 10   # the box ahead


def test_a_lap_scores_one_and_stops():
    be = ScriptedBackend([[1, 0]])                   # left +5, right 0: clockwise round O
    p = EpisodeParams(robot=QUIET, max_samples=500)
    r = evaluate(blank(1), ring_world(), [0], p, backend=be)
    assert r.lap[0] and not r.crashed[0] and r.fitness[0] == 1.0
    per_step = STEP / QUIET.wheel_base               # rad a sample round the right wheel
    assert r.samples[0] == math.ceil(2 * math.pi / per_step)


def test_robots_leave_the_batch_when_they_crash_or_finish():
    # robot 0 laps, robot 1 stands still, robot 2 spins, robot 3 backs into the east wall
    be = ScriptedBackend([[1, 0], [0, 0], [-1, 1], [-1, -1]])
    p = EpisodeParams(robot=QUIET, max_samples=300)
    r = evaluate(blank(4), ring_world(), range(4), p, backend=be)
    assert r.lap.tolist() == [True, False, False, False]
    assert r.crashed.tolist() == [False, False, False, True]
    wall = math.floor((1000 - 27.5 - 500) / STEP) + 1
    lap = math.ceil(2 * math.pi / (STEP / QUIET.wheel_base))
    assert lap < wall < 300
    assert r.samples.tolist() == [lap, 300, 300, wall]
    assert r.fitness[1] == 0.0 and r.fitness[2] == 0.0
    assert be.log[0] == [0, 1, 2, 3] and be.log[lap] == [1, 2, 3] and be.log[-1] == [1, 2]
    assert [len(ids) for ids in be.log] == [4] * lap + [3] * (wall - lap) + [2] * (300 - wall)


def test_the_sample_limit_ends_the_run():
    r = evaluate(blank(2), default_world(), [0, 1], EpisodeParams(max_samples=17),
                 backend=ScriptedBackend([[0, 0], [0, 0]]))
    assert r.samples.tolist() == [17, 17]
    assert (r.fitness == 0).all() and not r.crashed.any() and not r.lap.any()


@pytest.fixture(scope="module")
def population():
    cfg = BrainInterface().config
    return random_chromosomes(cfg, 8, np.random.default_rng(7))


def test_with_the_emulator_a_robot_depends_only_on_its_chromosome_and_seed(population):
    p = EpisodeParams(max_samples=120)
    seeds = [11, 12, 13, 14, 15, 16, 17, 18]
    world = default_world()
    together = evaluate(population, world, seeds, p, backend=ENGINE)
    sx, sy, _ = world.start
    moved = np.hypot(together.final_pose[:, 0] - sx, together.final_pose[:, 1] - sy) > 10
    assert moved.any() and not moved.all()           # the comparison is not vacuous
    order = np.array([5, 2, 7, 0, 3, 6, 1, 4])
    shuffled = evaluate(population[order], world, [seeds[i] for i in order], p, backend=ENGINE)
    for name in ("fitness", "samples", "crashed", "lap", "final_pose", "growth_ticks"):
        a, b = getattr(together, name), getattr(shuffled, name)
        assert (a[order] == b).all(), name
    for i in (0, 3, 6):
        alone = evaluate(population[i:i + 1], world, [seeds[i]], p, backend=ENGINE)
        assert alone.fitness[0] == together.fitness[i]
        assert (alone.final_pose[0] == together.final_pose[i]).all()
        assert alone.samples[0] == together.samples[i]


def test_same_seed_same_result_and_tracing_changes_nothing(population):
    p = EpisodeParams(max_samples=80)
    a = evaluate(population, None, range(8), p, backend=ENGINE)
    b = evaluate(population, None, range(8), p, trace_robot=3, backend=ENGINE)
    assert (a.fitness == b.fitness).all() and (a.final_pose == b.final_pose).all()
    assert b.trace.robot == 3 and b.trace.sensors.shape[0] == b.samples[3]
    assert (b.trace.poses[-1] == b.final_pose[3]).all()
    d = b.trace.to_dict()
    assert len(d["samples"]) == b.samples[3] and d["input_sensors"] == [0, 2, 3, 5]


def test_episode_params_validate_and_round_trip():
    p = EpisodeParams(InterfaceParams(burst_steps=8), RobotParams(dt=0.05), 1234)
    assert EpisodeParams.from_dict(p.to_dict()) == p
    assert EpisodeParams.from_dict({}) == EpisodeParams()
    with pytest.raises(ConfigError, match="max_samples"):
        EpisodeParams(max_samples=0)
    with pytest.raises(ConfigError, match="colour"):
        EpisodeParams.from_dict({"colour": 1})


def test_bad_calls_are_refused(population):
    with pytest.raises(InputError, match="seed"):
        evaluate(population, None, [1, 2], backend=ENGINE)
    with pytest.raises(ChromosomeError):
        evaluate(np.zeros((2, 100), np.uint16), None, [1, 2], backend=ENGINE)
    with pytest.raises(InputError, match="trace_robot"):
        evaluate(population, None, range(8), trace_robot=8, backend=ENGINE)


def test_an_empty_population_gives_empty_results():
    r = evaluate(blank(0), None, [], backend=ENGINE)
    assert r.fitness.shape == (0,) and r.samples.shape == (0,)


def test_the_default_backend_is_the_emulator(population):
    p = EpisodeParams(max_samples=30)
    a = evaluate(population[:2], None, [1, 2], p, backend=ENGINE)
    b = evaluate(population[:2], None, [1, 2], p, backend=DeviceBackend("emulator"))
    assert (a.final_pose == b.final_pose).all()


def test_blind_robots_see_nothing_and_a_sensing_controller_then_fails():
    sighted = evaluate(blank(2), "octagon", [0, 1], EpisodeParams(max_samples=2500),
                       backend=WallFollowerBackend())
    blind = evaluate(blank(2), "octagon", [0, 1], EpisodeParams(max_samples=2500),
                     backend=WallFollowerBackend(), blind=True, trace_robot=0)
    assert sighted.lap.all() and not blind.lap.any() and blind.crashed.all()
    assert (blind.trace.sensors == 0).all() and (blind.trace.inputs == 32).all()


def test_start_poses_replace_the_worlds_start():
    world = default_world()
    x, y, h = world.start
    pose = (x + 40.0, y - 12.0, h + 0.3)
    moved = World.from_dict({**world.to_dict(), "start": {"x": pose[0], "y": pose[1],
                                                          "heading_deg": math.degrees(pose[2])}})
    p = EpisodeParams(max_samples=200)
    segs = random_chromosomes(BrainInterface().config, 1, np.random.default_rng(5), seed_probability=0.1)
    a = evaluate(segs, world, [4], p, poses=[pose], trace_robot=0, backend=ENGINE)
    b = evaluate(segs, moved, [4], p, trace_robot=0, backend=ENGINE)
    assert np.allclose(a.trace.poses[0], pose) and np.array_equal(a.trace.poses, b.trace.poses)
    assert a.fitness[0] == b.fitness[0] and a.samples[0] == b.samples[0]


def test_trials_score_each_individual_by_its_own_poses_and_seeds_only():
    from host.robot.episode import evaluate_trials
    from host.robot.trials import TrialParams, start_pose, trial_seed
    p = EpisodeParams(max_samples=150, trials=TrialParams(trials=3))
    segs = random_chromosomes(BrainInterface().config, 4, np.random.default_rng(9), seed_probability=0.1)
    world = default_world()
    all4 = evaluate_trials(segs, world, p, 5, 2, [10, 11, 12, 13], backend=ENGINE)
    two = evaluate_trials(segs[[2, 0]], world, p, 5, 2, [12, 10], backend=ENGINE)
    assert two.fitness.tolist() == all4.fitness[[2, 0]].tolist()
    assert two.samples.tolist() == all4.samples[[2, 0]].tolist()
    # the mean of three single evaluations from the documented poses and seeds
    one = [evaluate(segs[1:2], world, [trial_seed(5, 2, 11, k)], p,
                    poses=[start_pose(world, p.trials, 5, 2, 11, k)], backend=ENGINE) for k in range(3)]
    assert all4.fitness[1] == pytest.approx(np.mean([r.fitness[0] for r in one]), abs=0)
    assert all4.lap_rate[1] == np.mean([r.lap[0] for r in one])
    assert all4.samples[1] == sum(int(r.samples[0]) for r in one)
    # fresh trials are other poses
    fresh = evaluate_trials(segs, world, p, 5, 2, [10, 11, 12, 13], trials=2, first_trial=1000, backend=ENGINE)
    assert fresh.samples.tolist() != all4.samples.tolist()


def test_trials_in_several_worlds_cross_the_batches_and_each_scores_as_alone():
    """More robots per world than ``BATCH_ROBOTS``: every trial's result is the one it has
    evaluated alone, in ``worlds[t % 2]`` from its documented pose and seed."""
    from host.robot.episode import BATCH_ROBOTS, evaluate_trials
    from host.robot.trials import TrialParams, start_pose, trial_seed
    p = EpisodeParams(max_samples=40, trials=TrialParams(trials=4))
    n = BATCH_ROBOTS // 2 + 1                      # 2n trials in each world: one batch and a part
    segs = random_chromosomes(BrainInterface().config, n, np.random.default_rng(4), seed_probability=0.1)
    worlds = [load_world("octagon"), load_world("elbow")]
    got = evaluate_trials(segs, worlds, p, 3, 1, list(range(n)), backend=ENGINE)
    for i in range(n):
        one = [evaluate(segs[i:i + 1], worlds[k % 2], [trial_seed(3, 1, i, k)], p,
                        poses=[start_pose(worlds[k % 2], p.trials, 3, 1, i, k)], backend=ENGINE)
               for k in range(4)]
        assert got.fitness[i] == np.mean([r.fitness[0] for r in one]), i
        assert got.samples[i] == sum(int(r.samples[0]) for r in one), i


def test_trial_parameters_are_recorded_and_read_back():
    from host.robot.trials import TrialParams
    p = EpisodeParams(trials=TrialParams(5, 10, 20, 30))
    assert EpisodeParams.from_dict(p.to_dict()) == p
    assert EpisodeParams.from_dict({}).trials == TrialParams()
