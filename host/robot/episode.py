"""The batched evaluation loop: a population of chromosomes, one robot each, one world.

``evaluate`` grows every module, then repeats, for at most ``max_samples`` sensor samples:
sense -> drives -> one burst of signaling -> motor commands -> move (crash test) -> fitness:
``RobotBatch.sense_drives``, the modules' ``burst``, ``RobotBatch.move_by_sums`` (a kernel
call each), or, on the engine device, ``RobotBatch.run_samples`` (whole samples in one
compiled call).  A robot that crashes or completes a lap leaves the batch (its module too,
with the modules' ``select``), so the cost per sample falls as the run goes on.

A robot's result depends only on its chromosome, the world, the parameters and its own seed:
never on the other robots of the batch, their order or their number.  The CoDi machine is
reached only through the *backend* passed in, with ``grow(config, segments) -> modules``
whose modules have ``ticks``, ``stable``, ``phenotype``, ``neurons``, ``burst(drives,
steps)`` and ``select(keep)`` (and, for ``run_samples``, ``burst_parts`` and
``bursts_done``); ``host.device.get_backend(device)`` gives one for every device, all giving
the same channel sums (the caller chooses: this layer knows no device).
"""

import math
from dataclasses import dataclass

import numpy as np

from machine import validate_segments
from machine.checks import check_int
from machine.errors import InputError
from machine.params import Params, integer, nested, param
from .fitness import ClockwiseProgress
from .interface import InterfaceParams, BrainInterface
from .khepera import RobotParams, RobotBatch
from .sensors import N_SENSORS
from .trials import TrialParams, start_pose, trial_seed
from .world import load_world

__all__ = ["EpisodeParams", "Trace", "EpisodeResult", "TrialResult", "evaluate_trials",
           "evaluate", "DEFAULT_MAX_SAMPLES"]

#: 5000 samples = 500 s of robot time at the default 100 ms step.  A lap of the default
#: world ("baffles") along the corridor's middle is about 2.6 m, about 1050 samples at
#: Michel's full speed (2.5 mm a sample), and the hand-written wall-follower takes about
#: 1220; the limit leaves room for a lap at a fifth of full speed on average (the paper's
#: lap took "over 3000 steps").  It was 4000 with the 4 mm samples of the real Khepera.
DEFAULT_MAX_SAMPLES = 5000

#: robots ``evaluate_trials`` runs in one batch.  A robot's result does not depend on its
#: batch; a smaller batch makes retiring a done robot cheaper (the modules' ``select``
#: rebuilds the tables of the whole batch), while the cost of a sample per robot hardly
#: depends on the batch's size (docs/evolution.md, "Where the time goes")
BATCH_ROBOTS = 24


@dataclass(frozen=True)
class EpisodeParams(Params):
    """Everything about an evaluation besides the world, the chromosomes and the seeds."""

    PREFIX = "episode parameter"
    KIND = "episode"

    interface: InterfaceParams = param(None, "the controller interface", nested(InterfaceParams),
                                       factory=InterfaceParams)
    robot: RobotParams = param(None, "the robot", nested(RobotParams), factory=RobotParams)
    max_samples: int = param(DEFAULT_MAX_SAMPLES, "sensor samples per evaluation",
                             integer(1, 10_000_000))
    #: how many trials score an individual, from which jittered start poses
    trials: TrialParams = param(None, "the trials", nested(TrialParams), factory=TrialParams)


@dataclass
class Trace:
    """Everything one robot did, sample by sample (T samples)."""

    robot: int                   # index of the robot in the population
    poses: np.ndarray            # (T + 1, 3): the start, then the pose after each sample
    sensors: np.ndarray          # (T, 8) IR values read at poses[k]
    inputs: np.ndarray           # (T, n_sensors) scaled activations 1..32
    channel_sums: np.ndarray     # (T, 2) left, right
    motors: np.ndarray           # (T, 2) left, right motor commands
    fitness: np.ndarray          # (T,) fitness after each sample
    sensor_ids: tuple = (0, 2, 3, 5)
    #: the robot's grown module (a one-module ``Phenotype``), as its device grew it
    module: object = None

    def to_dict(self):
        samples = []
        for k in range(self.sensors.shape[0]):
            x, y, h = self.poses[k].tolist()
            samples.append({"sample": k, "x": x, "y": y, "heading_deg": math.degrees(h),
                            "sensors": self.sensors[k].tolist(), "inputs": self.inputs[k].tolist(),
                            "channel_sums": self.channel_sums[k].tolist(),
                            "motors": self.motors[k].tolist(), "fitness": float(self.fitness[k])})
        x, y, h = self.poses[-1].tolist()
        return {"robot": self.robot, "input_sensors": list(self.sensor_ids),
                "final_pose": {"x": x, "y": y, "heading_deg": math.degrees(h)}, "samples": samples}


@dataclass
class EpisodeResult:
    """Per-robot outcome of ``evaluate`` (arrays over the population, in its order)."""

    fitness: np.ndarray          # (B,) float in [0, 1]
    lap: np.ndarray              # (B,) bool: went once round (fitness 1.0)
    crashed: np.ndarray          # (B,) bool: touched a wall and stopped
    samples: np.ndarray          # (B,) sensor samples used
    final_pose: np.ndarray       # (B, 3) x, y, heading where the robot stopped
    growth_ticks: np.ndarray     # (B,) growth ticks each module took
    growth_stable: np.ndarray    # (B,) whether growth reached a fixed point
    neurons: np.ndarray          # (B,) neurons in each grown module
    trace: Trace = None


class _Recorder:
    """Collects one robot's samples while it is in the batch."""

    def __init__(self, robot, start):
        self.robot = robot
        self.poses = [np.array(start, np.float64)]
        self.rows = {k: [] for k in ("sensors", "inputs", "channel_sums", "motors", "fitness")}

    def add(self, i, sensors, inputs, sums, motors, robots, fitness):
        r = self.rows
        r["sensors"].append(sensors[i].copy())
        r["inputs"].append(inputs[i].copy())
        r["channel_sums"].append(sums[i].copy())
        r["motors"].append(motors[i].copy())
        r["fitness"].append(float(fitness[i]))
        self.poses.append(np.array([robots.x[i], robots.y[i], robots.theta[i]]))

    def trace(self, sensor_ids, module):
        r = self.rows

        def arr(rows, width, dtype):
            return np.array(rows, dtype).reshape(-1, width)
        return Trace(self.robot, np.array(self.poses), arr(r["sensors"], N_SENSORS, np.int64),
                     arr(r["inputs"], len(sensor_ids), np.int64), arr(r["channel_sums"], 2, np.int64),
                     arr(r["motors"], 2, np.int64), np.array(r["fitness"], np.float64),
                     tuple(sensor_ids), module)


def evaluate(segments, world=None, seeds=None, params: EpisodeParams = None, backend=None,
             trace_robot=None, poses=None, blind=False) -> EpisodeResult:
    """Run one robot per chromosome in ``world`` and score it.

    segments: ``(B, N)`` chromosomes for ``params.interface``'s box and preset.
    world: a ``World``, a packaged world's name or a path (default: the default world).
    seeds: one seed per robot (int or ``numpy.random.SeedSequence``), for its noise.
    params: ``EpisodeParams`` (interface, robot, max_samples).
    backend: the CoDi back end (``host.device.get_backend(device)``), required.
    trace_robot: index of one robot whose run is recorded in ``result.trace``.
    poses: ``(B, 3)`` start poses (x, y, heading), one per robot (default: the world's start).
    blind: every sensor is forced to "far" (it reads 0, the input 32), whatever the robot
        is near: a controller that still laps does not need its sensors.
    """
    params = params or EpisodeParams()
    world = load_world(world)
    iface = BrainInterface(params.interface)
    cfg = iface.config
    segments = validate_segments(segments, cfg, batched=True)
    B = segments.shape[0]
    if seeds is None:
        raise InputError("evaluate needs one seed per robot (seeds=...)")
    seeds = list(seeds)
    if len(seeds) != B:
        raise InputError(f"evaluate needs one seed per robot: {B} chromosomes, {len(seeds)} seeds")
    if trace_robot is not None and not (isinstance(trace_robot, (int, np.integer)) and 0 <= trace_robot < B):
        raise InputError(f"trace_robot must be a robot index in 0..{B - 1}, not {trace_robot!r}")
    if backend is None:
        raise InputError("evaluate needs a CoDi back end (backend=host.device.get_backend(...))")

    fitness = np.zeros(B)
    lap = np.zeros(B, bool)
    crashed = np.zeros(B, bool)
    samples = np.zeros(B, np.int64)
    final = np.zeros((B, 3))
    if B == 0:
        return EpisodeResult(fitness, lap, crashed, samples, final, np.zeros(0, np.int64),
                             np.zeros(0, bool), np.zeros(0, np.int64))

    modules = backend.grow(cfg, segments)
    ticks, stable = np.asarray(modules.ticks).copy(), np.asarray(modules.stable).copy()
    neurons = np.asarray(modules.neurons).copy()
    module = modules.phenotype.select([trace_robot]) if trace_robot is not None else None
    robots = RobotBatch(world, seeds, params.robot, poses=poses)
    if blind:
        far_values = np.zeros((1, N_SENSORS), np.int64)
        far_drives, far_scaled = iface.drives(far_values)
    progress = ClockwiseProgress(world.centre, robots.x, robots.y)
    active = np.arange(B)
    rec = _Recorder(int(trace_robot), robots.poses[int(trace_robot)]) if trace_robot is not None else None
    steps = params.interface.burst_steps

    def retire(mask, used):
        idx = active[mask]
        fitness[idx] = np.where(progress.lap[mask], 1.0, progress.fitness[mask])
        lap[idx] = progress.lap[mask]
        crashed[idx] = robots.crashed[mask]
        final[idx] = robots.poses[mask]
        samples[idx] = used

    used = 0
    try:
        # the engine with the compiled robot kernels runs up to a noise block of samples in
        # one compiled call (RobotBatch.run_samples); otherwise a sample is a kernel call on
        # either side of the modules' burst (the compiled kernels or the reference); all
        # give the same results
        fused = rec is None and robots.compiled and hasattr(modules, "burst_parts")
        far = np.asarray(far_drives).reshape(-1) if blind else None
        while used < params.max_samples:
            parts = modules.burst_parts() if fused else None
            if parts is not None:
                n, done = robots.run_samples(modules, parts, iface, progress, steps,
                                             params.max_samples - used, far)
                used += n
            else:
                values, drives, scaled = robots.sense_drives(iface)
                if blind:                                  # the noise is drawn all the same
                    n = drives.shape[0]
                    values = np.broadcast_to(far_values, (n, N_SENSORS))
                    drives, scaled = np.broadcast_to(far_drives, drives.shape), np.broadcast_to(far_scaled, scaled.shape)
                sums = modules.burst(drives, steps)
                motors, done = robots.move_by_sums(sums, iface, progress)
                used += 1
                if rec is not None:
                    where = np.flatnonzero(active == rec.robot)
                    if where.size:
                        rec.add(int(where[0]), values, scaled, sums, motors, robots, progress.fitness)
            if done.any():
                retire(done, used)
                keep = ~done
                active = active[keep]
                if active.size == 0:
                    break
                robots = robots.select(keep)
                modules = modules.select(keep)
                progress = progress.select(keep)
        if active.size:
            retire(np.ones(active.size, bool), used)
    finally:
        close = getattr(modules, "close", None)       # hardware back ends release their machines
        if close is not None:
            close()
    trace = rec.trace(params.interface.sensors, module) if rec else None
    return EpisodeResult(fitness, lap, crashed, samples, final, ticks, stable, neurons, trace)


@dataclass
class TrialResult:
    """Per-individual outcome of ``evaluate_trials`` (arrays over the individuals)."""

    fitness: np.ndarray          # (n,) mean of the per-trial fitness
    lap_rate: np.ndarray         # (n,) fraction of the trials that lapped
    crash_rate: np.ndarray       # (n,) fraction of the trials that crashed
    samples: np.ndarray          # (n,) sensor samples over all trials
    growth_ticks: np.ndarray     # (n,)
    neurons: np.ndarray          # (n,)

    @property
    def lap(self):
        """(n,) bool: lapped in every trial (fitness 1.0)."""
        return self.lap_rate == 1.0


def evaluate_trials(segments, world, params: EpisodeParams, seed, generation, indices,
                    backend=None, trials=None, first_trial=0, blind=False) -> TrialResult:
    """Score individuals ``indices`` of ``generation`` (their chromosomes ``segments``) on
    ``trials`` trials each (default ``params.trials.trials``), trial k from
    ``start_pose(world, params.trials, seed, generation, index, first_trial + k)`` with the
    noise seed ``trial_seed(...)`` of the same numbers, in batches of ``BATCH_ROBOTS``
    robots: each result depends on nothing else.  Fresh trials for a check use another
    ``first_trial``; ``blind`` forces every sensor to "far".  ``world`` may be a list of
    worlds that take turns: trial number t runs in ``world[t % len(world)]`` (batches of
    one world each)."""
    worlds = [load_world(w) for w in world] if isinstance(world, (list, tuple)) else [load_world(world)]
    segments = np.asarray(segments)
    indices = [int(i) for i in indices]
    T = params.trials.trials if trials is None else check_int(trials, "trials", 1, 100_000)
    n = len(indices)
    if segments.shape[0] != n:
        raise InputError(f"evaluate_trials needs one chromosome per index: {segments.shape[0]} "
                         f"chromosomes, {n} indices")
    rows = [(i, k) for i in indices for k in range(first_trial, first_trial + T)]
    parts = []                              # (row numbers, EpisodeResult) of each batch
    for j, w in enumerate(worlds):
        mine = np.array([r for r, (_, k) in enumerate(rows) if k % len(worlds) == j], np.int64)
        for a in range(0, len(mine), BATCH_ROBOTS) or [0]:
            batch = mine[a:a + BATCH_ROBOTS]
            poses = [start_pose(w, params.trials, seed, generation, *rows[r]) for r in batch]
            seeds = [trial_seed(seed, generation, *rows[r]) for r in batch]
            parts.append((batch, evaluate(segments[batch // T], w, seeds, params, backend=backend,
                                          poses=poses, blind=blind)))
    order = np.concatenate([batch for batch, _ in parts])

    def per(key):
        a = np.concatenate([np.asarray(getattr(res, key)) for _, res in parts])
        out = np.empty_like(a)
        out[order] = a
        return out.reshape(n, T)
    return TrialResult(per("fitness").mean(1), per("lap").mean(1), per("crashed").mean(1),
                       per("samples").sum(1), per("growth_ticks")[:, 0], per("neurons")[:, 0])
