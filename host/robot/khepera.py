"""A batch of simulated Kheperas: differential drive, crash detection, noise.

Two implementations of the same robot, with the same results bit for bit:

- ``caster="compiled"`` (the default): sensing, motion and the crash test are the compiled
  kernels of ``host.robot.kernels``; a crash is chipmunk's own circle-segment test
  (``distance < radius``) done in the kernel, and no pymunk space is built;
- ``caster="numpy"`` or ``"pymunk"`` (the reference): all robots of a batch share one
  ``pymunk`` space holding the world's walls as static segments; each robot is a 55 mm disc
  (a sensor shape on a dynamic body, so that contacts with the static walls are reported but
  never resolved) in a collision category that walls see and robots do not, so robots
  neither collide with nor see each other; the rays are cast by numpy or by pymunk's
  segment queries.

A control step moves every robot kinematically (motor commands -> wheel speeds -> new pose,
Michel's motor noise on), then every robot whose disc now touches a wall has crashed: it is
put back at its last free pose (the pose before the step) and stops for good.

Each robot has its own ``numpy.random.Generator``; its noise is pre-drawn in blocks of
``NOISE_BLOCK`` control steps (19 uniforms a step: 8 sensor factors, 8 low-reading draws and
3 motor factors), always the same layout whatever noise is switched on, so that a robot's run
depends only on its own seed and never on the other robots of the batch.
"""

import math
from dataclasses import dataclass, asdict

import numpy as np
import pymunk

from machine.errors import ConfigError, InputError
from machine.checks import check_number, known_fields
from .sensors import (IRSensors, CompiledRayCaster, NumpyRayCaster, PymunkRayCaster, N_SENSORS,
                      SIDE_RAY_DEG)
from .world import World

__all__ = ["RobotParams", "RobotBatch", "build_space", "WALL_CATEGORY", "ROBOT_CATEGORY",
           "WALL_FILTER", "ROBOT_FILTER", "RAY_FILTER", "NOISE_BLOCK", "NOISE_COLUMNS", "CASTERS"]

WALL_CATEGORY = 0b01
ROBOT_CATEGORY = 0b10
#: walls are seen by robots and rays
WALL_FILTER = pymunk.ShapeFilter(categories=WALL_CATEGORY)
#: robots touch walls only (not each other)
ROBOT_FILTER = pymunk.ShapeFilter(categories=ROBOT_CATEGORY, mask=WALL_CATEGORY)
#: sensor rays see walls only (not robots)
RAY_FILTER = pymunk.ShapeFilter(mask=WALL_CATEGORY)
_WALL_TYPE, _ROBOT_TYPE = 1, 2
NOISE_BLOCK = 64
#: per-step noise columns: 0..7 sensor factors, 8..15 low-reading draws, 16..18 motor factors
NOISE_COLUMNS = 2 * N_SENSORS + 3
#: the robot loop's implementations: compiled kernels (default), or pymunk physics with the
#: numpy or pymunk ray caster (the reference); all give the same results
CASTERS = ("compiled", "numpy", "pymunk")
_NO_NOISE = np.zeros((0, 1, NOISE_COLUMNS))
_NO_INT = np.zeros(0, np.int64)
_NO_INT2 = np.zeros((0, 0), np.int64)


@dataclass(frozen=True)
class RobotParams:
    """The simulated Khepera (defaults: Olivier Michel's Khepera Simulator, the paper's, with
    its motion, motor noise and sensor model, one sample a 100 ms step)."""

    diameter: float = 55.0          # mm
    wheel_base: float = 50.0        # mm between the wheels (50 in Michel's simulator, 53 real)
    #: mm/s per motor unit: 5 gives Michel's 0.5 mm per unit per wheel and step (the real
    #: Khepera's is 8 mm/s)
    speed_unit: float = 5.0
    dt: float = 0.1                 # s of robot motion per control step (one sensor sample)
    sensor_noise: bool = True       # Michel's +-10 % sensor noise and random low readings
    motor_noise: bool = True        # Michel's x, y (+-10 %) and heading (+-5 %) motor noise
    side_ray_deg: float = SIDE_RAY_DEG
    #: "compiled" (compiled kernels, no pymunk) or the pymunk reference with the "numpy" or
    #: "pymunk" ray caster; the three give the same results
    caster: str = "compiled"

    def __post_init__(self):
        for name, lo, hi in (("diameter", 1.0, 1000.0), ("wheel_base", 1.0, 1000.0),
                             ("speed_unit", 1e-6, 1000.0), ("dt", 1e-6, 60.0)):
            object.__setattr__(self, name, check_number(getattr(self, name), f"robot parameter {name}", lo, hi))
        for name in ("sensor_noise", "motor_noise"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"robot parameter {name} must be true or false")
        v = self.side_ray_deg
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 60:
            raise ConfigError(f"robot parameter side_ray_deg must lie in (0, 60) degrees, not {v!r}")
        object.__setattr__(self, "side_ray_deg", float(v))
        if self.caster not in CASTERS:
            raise ConfigError(f"robot parameter caster must be one of {', '.join(map(repr, CASTERS))}, "
                              f"not {self.caster!r}")

    @property
    def radius(self):
        return self.diameter / 2.0

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, d):
        return cls(**known_fields(cls, d, "robot"))


def build_space(world: World):
    """A pymunk space with the world's walls as static segments in ``WALL_CATEGORY``."""
    space = pymunk.Space()
    for (a, b) in world.segments.tolist():
        seg = pymunk.Segment(space.static_body, tuple(a), tuple(b), 0.0)
        seg.filter = WALL_FILTER
        seg.collision_type = _WALL_TYPE
        space.add(seg)
    return space


def _cos_sin(theta):
    """cos and sin of each angle with ``math`` (exactly the same bits whatever the batch)."""
    t = theta.tolist()
    return np.array([math.cos(v) for v in t]), np.array([math.sin(v) for v in t])


class _Noise:
    """Per-robot uniform draws, pre-drawn ``NOISE_BLOCK`` control steps at a time."""

    def __init__(self, rngs):
        self.rngs = list(rngs)
        self.block = np.empty((len(self.rngs), NOISE_BLOCK, NOISE_COLUMNS))
        self.row = NOISE_BLOCK

    def current(self):
        if self.row == NOISE_BLOCK:
            for i, g in enumerate(self.rngs):
                self.block[i] = g.random((NOISE_BLOCK, NOISE_COLUMNS))
            self.row = 0
        return self.block[:, self.row]

    def block_row(self):
        """``(block (B, NOISE_BLOCK, NOISE_COLUMNS), row)`` of the present step."""
        self.current()
        return self.block, self.row

    def advance(self):
        self.current()
        self.row += 1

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
    sample's robot side around a module's burst (one compiled call each with the default
    ``caster``).  Crashed robots stay where they stopped and ignore later commands.
    ``select(keep)`` returns a batch of only some robots (the old batch must not be used
    afterwards).  The compiled batch updates ``x``, ``y``, ``theta`` and ``crashed`` in
    place (copy them to keep a snapshot).
    """

    def __init__(self, world: World, seeds, params: RobotParams = None, poses=None):
        self.world = world
        self.params = params = params or RobotParams()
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
        self._stale = False
        self._cs = None
        self.compiled = params.caster == "compiled"
        if self.compiled:
            from . import kernels                    # numba is imported on first use only
            self._k = kernels
            self.space = None
            caster = CompiledRayCaster(world.segments)
            self._segs = caster.segs
            self.sensors = IRSensors(caster, params.side_ray_deg)
            self._mm_per_unit = params.speed_unit * params.dt
            return
        self.space = space = build_space(world)
        if params.caster == "numpy":
            caster = NumpyRayCaster(world.segments)
        else:
            caster = PymunkRayCaster(space, RAY_FILTER)
        self.sensors = IRSensors(caster, params.side_ray_deg)
        self._bodies = []
        self._slot = {}
        for i in range(B):
            body = pymunk.Body(1.0, 1.0)
            body.position = (float(self.x[i]), float(self.y[i]))
            shape = pymunk.Circle(body, params.radius)
            shape.sensor = True
            shape.filter = ROBOT_FILTER
            shape.collision_type = _ROBOT_TYPE
            space.add(body, shape)
            self._bodies.append(body)
            self._slot[shape] = i
        self._touched = []
        space.on_collision(_ROBOT_TYPE, _WALL_TYPE, begin=self._on_touch)

    def _on_touch(self, arbiter, space, data):
        a, b = arbiter.shapes
        self._touched.append(a if a.collision_type == _ROBOT_TYPE else b)

    def _check(self):
        if self._stale:
            raise RuntimeError("this RobotBatch was replaced by select(); use the batch it returned")

    @property
    def n(self):
        return self.x.size

    @property
    def poses(self):
        """``(B, 3)`` x, y (mm), heading (radians)."""
        return np.stack([self.x, self.y, self.theta], 1)

    def _noise_row(self):
        p = self.params
        if not (p.sensor_noise or p.motor_noise):
            return None
        return self._noise.current()

    def _noise_block(self):
        """``(block, row)`` for the kernels (an empty block when all noise is off)."""
        p = self.params
        if not (p.sensor_noise or p.motor_noise):
            return _NO_NOISE, 0
        return self._noise.block_row()

    def noise_span(self, n_max):
        """How many of the next ``n_max`` control steps the present noise block covers
        (``host.robot.fused`` runs them in one call; the block is drawn if it is due)."""
        self._check()
        p = self.params
        if not (p.sensor_noise or p.motor_noise):
            return n_max
        self._noise.current()
        return min(n_max, NOISE_BLOCK - self._noise.row)

    def samples_done(self, k):
        """``k`` control steps were run in place by ``host.robot.fused``."""
        p = self.params
        if p.sensor_noise or p.motor_noise:
            self._noise.row += k
        self.steps += k

    def _end_step(self):
        p = self.params
        if p.sensor_noise or p.motor_noise:
            self._noise.advance()
        self.steps += 1

    def _sense_kernel(self, sensors, input_sensor, input_ring, t0, t1, drive, scaled, drives):
        values = np.empty((self.n, N_SENSORS), np.int64)
        block, row = self._noise_block()
        ir = self.sensors
        self._k.sense_batch(self.x, self.y, self.theta, block, row, self.params.sensor_noise,
                            ir.rays, ir.reach, self._segs, sensors, input_sensor, input_ring,
                            t0, t1, drive, values, scaled, drives)
        return values

    def sense(self):
        """``(B, 8)`` int64 IR values 0..1023 at the present poses (this step's noise)."""
        self._check()
        if self.compiled:
            return self._sense_kernel(_NO_INT, _NO_INT, _NO_INT, 0, 0, 0, _NO_INT2, _NO_INT2)
        if self._cs is None:
            self._cs = _cos_sin(self.theta)
        c, s = self._cs
        row = self._noise_row() if self.params.sensor_noise else None
        if row is None:
            return self.sensors.read(self.x, self.y, c, s)
        return self.sensors.read(self.x, self.y, c, s, row[:, :N_SENSORS], row[:, N_SENSORS:2 * N_SENSORS])

    def sense_drives(self, interface):
        """``(values (B, 8), drives (B, n_inputs), scaled (B, n_sensors))``: ``sense()`` and
        ``interface.drives(values)`` (a ``BrainInterface``) in one compiled call."""
        self._check()
        if not self.compiled:
            values = self.sense()
            drives, scaled = interface.drives(values)
            return values, drives, scaled
        sensors, input_sensor, input_ring, t0, t1, drive = interface.tables
        scaled = np.empty((self.n, sensors.size), np.int64)
        drives = np.empty((self.n, input_sensor.size), np.int64)
        values = self._sense_kernel(sensors, input_sensor, input_ring, t0, t1, drive, scaled, drives)
        return values, drives, scaled

    def _too_fast(self):
        return InputError("a wheel moves more than the robot's radius in one control step; "
                          "lower speed_unit or dt (the crash test would miss walls)")

    def move(self, left, right):
        """Drive every robot one control step; returns ``(B,)`` bool: crashed in this step."""
        self._check()
        p = self.params
        left = np.asarray(left, np.float64).reshape(-1)
        right = np.asarray(right, np.float64).reshape(-1)
        if left.shape != (self.n,) or right.shape != (self.n,):
            raise InputError(f"motor commands must have shape ({self.n},)")
        if self.compiled:
            new = np.zeros(self.n, bool)
            block, row = self._noise_block()
            if not self._k.move_batch(np.ascontiguousarray(left), np.ascontiguousarray(right),
                                      self.x, self.y, self.theta, self.crashed, block, row,
                                      p.motor_noise, self._mm_per_unit, p.wheel_base, p.radius,
                                      self._segs, new):
                raise self._too_fast()
            self._end_step()
            return new
        vl = left * (p.speed_unit * p.dt)
        vr = right * (p.speed_unit * p.dt)
        if self.n and max(np.abs(vl).max(), np.abs(vr).max()) * 1.1 >= p.radius:
            raise self._too_fast()
        dist = 0.5 * (vl + vr)
        dth = (vr - vl) / p.wheel_base
        row = self._noise_row() if p.motor_noise else None
        if row is not None:
            m = row[:, 2 * N_SENSORS:]
            fx, fy, fth = 0.9 + 0.2 * m[:, 0], 0.9 + 0.2 * m[:, 1], 0.95 + 0.1 * m[:, 2]
            dth = dth * fth
        cm, sm = _cos_sin(self.theta + 0.5 * dth)
        dx, dy = dist * cm, dist * sm
        if row is not None:
            dx, dy = dx * fx, dy * fy
        moving = ~self.crashed
        nx = np.where(moving, self.x + dx, self.x)
        ny = np.where(moving, self.y + dy, self.y)
        nth = np.where(moving, self.theta + dth, self.theta)
        nth = np.remainder(nth + math.pi, 2.0 * math.pi) - math.pi
        self._touched.clear()
        for body, px, py in zip(self._bodies, nx.tolist(), ny.tolist()):
            body.position = (px, py)
        self.space.step(p.dt)
        touched = np.zeros(self.n, bool)
        for shape in self._touched:
            touched[self._slot[shape]] = True
        # a robot that touched a wall stays at its last free pose (the pose before this step)
        self.x = np.where(touched, self.x, nx)
        self.y = np.where(touched, self.y, ny)
        self.theta = np.where(touched, self.theta, nth)
        for i in np.flatnonzero(touched).tolist():
            self._bodies[i].position = (float(self.x[i]), float(self.y[i]))
        new = touched & moving
        self.crashed |= new
        self._cs = None
        self._end_step()
        return new

    def move_by_sums(self, sums, interface, progress):
        """The robot side of a sample after the burst: ``(B, 2)`` channel sums -> motor
        commands (``interface.motor_commands``) -> ``move`` -> ``progress.update`` (a
        ``ClockwiseProgress`` of these robots); one compiled call with the default caster.

        Returns ``(motors (B, 2) int64, done (B,) bool)``: done = crashed or lapped.
        """
        self._check()
        if not self.compiled:
            motors = interface.motor_commands(sums)
            self.move(motors[:, 0], motors[:, 1])
            progress.update(self.x, self.y)
            return motors, self.crashed | progress.lap
        sums = np.asarray(sums)
        if sums.shape != (self.n, 2):
            raise InputError(f"channel sums must have shape ({self.n}, 2), not {sums.shape}")
        p = self.params
        motors = np.empty((self.n, 2), np.int64)
        done = np.empty(self.n, bool)
        block, row = self._noise_block()
        if self._k.post_batch(np.ascontiguousarray(sums, np.int64), interface.params.motor_speed,
                              motors, self.x, self.y, self.theta, self.crashed, block, row,
                              p.motor_noise, self._mm_per_unit, p.wheel_base, p.radius, self._segs,
                              progress.cx, progress.cy, progress._bearing, progress.total, done) < 0:
            raise self._too_fast()
        self._end_step()
        return motors, done

    def select(self, keep):
        """A batch of only the kept robots (bool mask or indices); removes the others' bodies."""
        self._check()
        keep = np.arange(self.n)[keep]
        new = object.__new__(RobotBatch)
        new.__dict__.update(self.__dict__)
        new.x, new.y, new.theta = self.x[keep], self.y[keep], self.theta[keep]
        new.crashed = self.crashed[keep]
        new._noise = self._noise.select(keep)
        new._cs = None
        self._stale = True
        if self.compiled:
            return new
        kept = set(keep.tolist())
        for i, body in enumerate(self._bodies):
            if i not in kept:
                self.space.remove(body, *body.shapes)
        new._bodies = [self._bodies[i] for i in keep.tolist()]
        new._slot = {next(iter(b.shapes)): j for j, b in enumerate(new._bodies)}
        new._touched = []
        new.space.on_collision(_ROBOT_TYPE, _WALL_TYPE, begin=new._on_touch)
        return new
