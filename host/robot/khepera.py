"""A batch of simulated Kheperas: differential drive, crash detection, noise.

``RobotBatch`` holds the robots' poses, crash flags and noise, and does each step of a
sample with one call of the compiled kernels (``host.robot.kernels``): ``sense_drives``
(pose -> IR values -> the controller interface's drives), ``move_by_sums`` (a module's
channel sums -> motor commands -> move -> crash test -> fitness), or ``run_samples``
(whole samples, the engine's burst between the two: ``host.robot.fused``).  A crash is
chipmunk's circle-segment test (``distance < radius``) done in the kernel.  With
``RobotParams(caster="numpy" | "pymunk")`` the same batch runs on the reference kernels
instead (``host.robot.reference.ReferenceKernels``: numpy, pymunk's ray queries and
contact detection), with the same results bit for bit.

A control step moves every robot kinematically (motor commands -> wheel speeds -> new pose,
Michel's motor noise on), then every robot whose disc now touches a wall has crashed: it is
put back at its last free pose (the pose before the step) and stops for good.

Each robot has its own ``numpy.random.Generator``; its noise is pre-drawn in blocks of
``NOISE_BLOCK`` control steps (``sensors.NOISE_COLUMNS`` = 19 uniforms a step: 8 sensor
factors, 8 low-reading draws and 3 motor factors), always the same layout whatever noise is
switched on, so that a robot's run depends only on its own seed and never on the other
robots of the batch.
"""

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from machine.errors import ConfigError, InputError
from machine.params import Params, checker, choice, flag, number, param
from . import fused, kernels
from .sensors import N_SENSORS, NOISE_COLUMNS, SIDE_RAY_DEG, ray_table
from .world import World

__all__ = ["RobotParams", "RobotBatch", "Caster", "CASTERS", "NOISE_BLOCK", "NOISE_COLUMNS"]

#: control steps of noise drawn at a time (and the most samples ``run_samples`` runs at once)
NOISE_BLOCK = 64
class Caster(StrEnum):
    """The robot loop's implementations, all with the same results."""

    #: the compiled kernels (the default)
    COMPILED = "compiled"
    #: the reference kernels with the numpy ray caster
    NUMPY = "numpy"
    #: the reference kernels with pymunk's segment queries
    PYMUNK = "pymunk"


#: the casters' names, for parametrising
CASTERS = tuple(c.value for c in Caster)
_NO_NOISE = np.zeros((0, 1, NOISE_COLUMNS))
_NO_INT = np.zeros(0, np.int64)
_NO_INT2 = np.zeros((0, 0), np.int64)


@checker(float)
def _side_ray(v, name, obj):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 60:
        raise ConfigError(f"{name} must lie in (0, 60) degrees, not {v!r}")
    return float(v)


@dataclass(frozen=True)
class RobotParams(Params):
    """The simulated Khepera (defaults: Olivier Michel's Khepera Simulator, the paper's, with
    its motion, motor noise and sensor model, one sample a 100 ms step)."""

    PREFIX = "robot parameter"
    KIND = "robot"

    diameter: float = param(55.0, "mm", number(1.0, 1000.0), option=False)
    #: 50 in Michel's simulator, 53 on the real robot
    wheel_base: float = param(50.0, "mm between the wheels", number(1.0, 1000.0), option=False)
    #: 5 gives Michel's 0.5 mm per unit per wheel and step (the real Khepera's is 8 mm/s)
    speed_unit: float = param(5.0, "mm/s per motor unit", number(1e-6, 1000.0), option=False)
    dt: float = param(0.1, "s of robot motion per control step (one sensor sample)",
                      number(1e-6, 60.0), option=False)
    sensor_noise: bool = param(True, "Michel's +-10 % sensor noise and random low readings",
                               flag(), option=False)
    motor_noise: bool = param(True, "Michel's x, y (+-10 %) and heading (+-5 %) motor noise",
                              flag(), option=False)
    side_ray_deg: float = param(SIDE_RAY_DEG, "degrees between a sensor's side rays and its "
                                "axis", _side_ray, option=False)
    #: the three give the same results
    caster: Caster = param(Caster.COMPILED, "the robot loop's implementation",
                           choice(Caster), option=False)

    @property
    def radius(self):
        return self.diameter / 2.0


class _Noise:
    """Per-robot uniform draws, pre-drawn ``NOISE_BLOCK`` control steps at a time."""

    def __init__(self, rngs):
        self.rngs = list(rngs)
        self.block = np.empty((len(self.rngs), NOISE_BLOCK, NOISE_COLUMNS))
        self.row = NOISE_BLOCK

    def block_row(self):
        """``(block (B, NOISE_BLOCK, NOISE_COLUMNS), row)`` of the present step (the next
        block is drawn when it is due)."""
        if self.row == NOISE_BLOCK:
            for i, g in enumerate(self.rngs):
                self.block[i] = g.random((NOISE_BLOCK, NOISE_COLUMNS))
            self.row = 0
        return self.block, self.row

    def select(self, keep):
        new = object.__new__(_Noise)
        new.rngs = [self.rngs[i] for i in keep]
        new.block = self.block[keep]
        new.row = self.row
        return new


class RobotBatch:
    """``B`` robots in one world, each with its own seed.

    ``sense()`` reads the eight IR sensors of every robot at the present step; ``move(left,
    right)`` applies motor commands (speed units), detects crashes and ends the step.
    ``sense_drives(interface)`` and ``move_by_sums(sums, interface, progress)`` do a whole
    sample's robot side around a module's burst, one kernel call each; ``run_samples`` runs
    whole samples with the engine's burst in one compiled call.  Crashed robots stay where
    they stopped and ignore later commands.  ``select(keep)`` returns a batch of only some
    robots (the old batch must not be used afterwards).  ``x``, ``y``, ``theta`` and
    ``crashed`` are updated in place (copy them to keep a snapshot).
    """

    def __init__(self, world: World, seeds, params: RobotParams = None, poses=None):
        self.world = world
        self.params = p = params or RobotParams()
        seeds = list(seeds)
        B = len(seeds)
        if poses is None:
            poses = np.tile(np.array(world.start, np.float64), (B, 1))
        poses = np.array(poses, np.float64).reshape(-1, 3)
        if poses.shape[0] != B:
            raise InputError(f"poses must have one (x, y, heading) row per seed ({B}), not {poses.shape[0]}")
        self.x, self.y, self.theta = (np.ascontiguousarray(poses[:, k]) for k in range(3))
        self.crashed = np.zeros(B, bool)
        self.steps = 0
        self._noise = _Noise(np.random.default_rng(s) for s in seeds)
        self._noisy = p.sensor_noise or p.motor_noise
        self._stale = False
        # the kernels' constant arguments
        self._rays, self._reach = ray_table(p.side_ray_deg)
        self._segs = kernels.segment_table(world.segments)
        self._mm_per_unit = p.speed_unit * p.dt
        if p.caster is Caster.COMPILED:
            self._kernels = kernels
        else:
            from .reference import ReferenceKernels
            self._kernels = ReferenceKernels(world, p.caster, p.radius, p.dt, self.x, self.y)

    @property
    def n(self):
        return self.x.size

    @property
    def compiled(self):
        """Whether the batch runs on the compiled kernels (not the reference)."""
        return self._kernels is kernels

    @property
    def poses(self):
        """``(B, 3)`` x, y (mm), heading (radians)."""
        return np.stack([self.x, self.y, self.theta], 1)

    # ------------------------------------------------------------------------------------
    # one sample: sense -> drives, (the module's burst), sums -> motors -> move -> fitness

    def sense(self):
        """``(B, 8)`` int64 IR values 0..1023 at the present poses (this step's noise)."""
        return self._sense(_NO_INT, _NO_INT, _NO_INT, 0, 0, 0, _NO_INT2, _NO_INT2)

    def sense_drives(self, interface):
        """``(values (B, 8), drives (B, n_inputs), scaled (B, n_sensors))``: ``sense()`` and
        ``interface.drives(values)`` (a ``BrainInterface``) in one kernel call."""
        sensors, input_sensor, input_ring, t0, t1, drive = interface.tables
        scaled = np.empty((self.n, sensors.size), np.int64)
        drives = np.empty((self.n, input_sensor.size), np.int64)
        values = self._sense(sensors, input_sensor, input_ring, t0, t1, drive, scaled, drives)
        return values, drives, scaled

    def _sense(self, sensors, input_sensor, input_ring, t0, t1, drive, scaled, drives):
        self._check()
        values = np.empty((self.n, N_SENSORS), np.int64)
        block, row = self._noise_block()
        self._kernels.sense_batch(self.x, self.y, self.theta, block, row, self.params.sensor_noise,
                                  self._rays, self._reach, self._segs, sensors, input_sensor,
                                  input_ring, t0, t1, drive, values, scaled, drives)
        return values

    def move(self, left, right):
        """Drive every robot one control step; returns ``(B,)`` bool: crashed in this step."""
        self._check()
        p = self.params
        left = np.ascontiguousarray(np.asarray(left, np.float64).reshape(-1))
        right = np.ascontiguousarray(np.asarray(right, np.float64).reshape(-1))
        if left.shape != (self.n,) or right.shape != (self.n,):
            raise InputError(f"motor commands must have shape ({self.n},)")
        new = np.zeros(self.n, bool)
        block, row = self._noise_block()
        if not self._kernels.move_batch(left, right, self.x, self.y, self.theta, self.crashed,
                                        block, row, p.motor_noise, self._mm_per_unit,
                                        p.wheel_base, p.radius, self._segs, new):
            raise self._too_fast()
        self._steps_done(1)
        return new

    def move_by_sums(self, sums, interface, progress):
        """The robot side of a sample after the burst: ``(B, 2)`` channel sums -> motor
        commands (``interface.motor_commands``) -> ``move`` -> ``progress.update`` (a
        ``ClockwiseProgress`` of these robots), in one kernel call.

        Returns ``(motors (B, 2) int64, done (B,) bool)``: done = crashed or lapped.
        """
        self._check()
        sums = np.asarray(sums)
        if sums.shape != (self.n, 2):
            raise InputError(f"channel sums must have shape ({self.n}, 2), not {sums.shape}")
        p = self.params
        motors = np.empty((self.n, 2), np.int64)
        done = np.empty(self.n, bool)
        block, row = self._noise_block()
        if self._kernels.post_batch(np.ascontiguousarray(sums, np.int64), interface.params.motor_speed,
                                    motors, self.x, self.y, self.theta, self.crashed, block, row,
                                    p.motor_noise, self._mm_per_unit, p.wheel_base, p.radius,
                                    self._segs, progress.cx, progress.cy, progress.bearing,
                                    progress.total, done) < 0:
            raise self._too_fast()
        self._steps_done(1)
        return motors, done

    def run_samples(self, modules, parts, interface, progress, steps, n_max, far_drives=None):
        """Up to ``n_max`` whole samples (``sense_drives``, a burst of ``steps`` steps,
        ``move_by_sums``) in one compiled call (``host.robot.fused``), with ``modules``
        (``DeviceModules`` on the engine) through ``parts``, their ``burst_parts()``;
        ``far_drives`` ``(n_inputs,)``: the drives of a blinded robot (None: the sensors'
        own).  Stops after the first sample in which a robot is done, and at the end of the
        noise block.  Returns ``(samples, done (B,) bool)``."""
        self._check()
        if parts is None or not self.compiled:
            raise InputError("run_samples needs the compiled robot loop and the engine device")
        numbers, bufs, cur, head, tail = parts
        if self._noisy:
            n_max = min(n_max, NOISE_BLOCK - self._noise.block_row()[1])
        sensors, input_sensor, input_ring, t0, t1, drive = interface.tables
        n = self.n
        values = np.empty((n, N_SENSORS), np.int64)
        scaled = np.empty((n, sensors.size), np.int64)
        drives = np.empty((n, input_sensor.size), np.int64)
        blind = far_drives is not None
        far = np.ascontiguousarray(far_drives if blind else np.zeros(input_sensor.size), np.int64)
        drv = np.empty(n * input_sensor.size, np.int16)
        out = np.empty((n, interface.config.n_channels), np.int64)
        motors = np.empty((n, 2), np.int64)
        done = np.zeros(n, bool)
        p = self.params
        block, row = self._noise_block()
        k, cur = fused.sample_loop(numbers)(
            n_max, steps, self.x, self.y, self.theta, self.crashed, block, row,
            p.sensor_noise, p.motor_noise, self._rays, self._reach, self._segs, sensors,
            input_sensor, input_ring, t0, t1, drive, blind, far, values, scaled, drives,
            bufs, cur, head, tail, drv, out, interface.params.motor_speed, motors,
            self._mm_per_unit, p.wheel_base, p.radius, progress.cx, progress.cy,
            progress.bearing, progress.total, done)
        if k < 0:
            raise self._too_fast()
        modules.bursts_done(cur, k, steps, drv.reshape(n, -1), out)
        self._steps_done(k)
        return k, done

    # ------------------------------------------------------------------------------------

    def select(self, keep):
        """A batch of only the kept robots (bool mask or indices)."""
        self._check()
        keep = np.arange(self.n)[keep]
        new = object.__new__(RobotBatch)
        new.__dict__.update(self.__dict__)
        new.x, new.y, new.theta = self.x[keep], self.y[keep], self.theta[keep]
        new.crashed = self.crashed[keep]
        new._noise = self._noise.select(keep)
        if not self.compiled:
            new._kernels = self._kernels.select(keep)
        self._stale = True
        return new

    def _check(self):
        if self._stale:
            raise RuntimeError("this RobotBatch was replaced by select(); use the batch it returned")

    def _noise_block(self):
        """``(block, row)`` of the present step for the kernels (an empty block when all
        noise is off)."""
        if not self._noisy:
            return _NO_NOISE, 0
        return self._noise.block_row()

    def _steps_done(self, k):
        """``k`` control steps were run: the noise moves on by as many rows."""
        if self._noisy:
            self._noise.row += k
        self.steps += k

    def _too_fast(self):
        return InputError("a wheel moves more than the robot's radius in one control step; "
                          "lower speed_unit or dt (the crash test would miss walls)")
