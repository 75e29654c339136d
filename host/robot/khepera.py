"""A batch of simulated Kheperas: differential drive, crash detection on pymunk, noise.

All robots of a batch share one ``pymunk`` space holding the world's walls as static
segments; each robot is a 55 mm disc (a sensor shape on a dynamic body, so that contacts
with the static walls are reported but never resolved) in a collision category that walls
see and robots do not, so robots neither collide with nor see each other.  A control step
moves every robot kinematically (motor commands -> wheel speeds -> new pose, Michel's motor
noise on), steps the space once, and every robot whose disc now touches a wall has crashed:
it is put back at its last free pose (the pose before the step) and stops for good.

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
from .sensors import IRSensors, NumpyRayCaster, PymunkRayCaster, N_SENSORS, SIDE_RAY_DEG
from .world import World

__all__ = ["RobotParams", "RobotBatch", "build_space", "WALL_CATEGORY", "ROBOT_CATEGORY",
           "WALL_FILTER", "ROBOT_FILTER", "RAY_FILTER", "NOISE_BLOCK", "NOISE_COLUMNS"]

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


@dataclass(frozen=True)
class RobotParams:
    """The simulated Khepera (defaults: the real robot, Michel's noise, a 100 ms step)."""

    diameter: float = 55.0          # mm
    wheel_base: float = 53.0        # mm between the wheels (53 real Khepera, 50 in Michel's)
    speed_unit: float = 8.0         # mm/s per motor unit (the real Khepera)
    dt: float = 0.1                 # s of robot motion per control step (one sensor sample)
    sensor_noise: bool = True       # Michel's +-10 % sensor noise and random low readings
    motor_noise: bool = True        # Michel's x, y (+-10 %) and heading (+-5 %) motor noise
    side_ray_deg: float = SIDE_RAY_DEG
    caster: str = "numpy"           # "numpy" (fast) or "pymunk" (segment queries, reference)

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
        if self.caster not in ("numpy", "pymunk"):
            raise ConfigError(f"robot parameter caster must be 'numpy' or 'pymunk', not {self.caster!r}")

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
    Crashed robots stay where they stopped and ignore later commands.  ``select(keep)``
    returns a batch of only some robots (the old batch must not be used afterwards).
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
        self._stale = False
        self._cs = None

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

    def sense(self):
        """``(B, 8)`` int64 IR values 0..1023 at the present poses (this step's noise)."""
        self._check()
        if self._cs is None:
            self._cs = _cos_sin(self.theta)
        c, s = self._cs
        row = self._noise_row() if self.params.sensor_noise else None
        if row is None:
            return self.sensors.read(self.x, self.y, c, s)
        return self.sensors.read(self.x, self.y, c, s, row[:, :N_SENSORS], row[:, N_SENSORS:2 * N_SENSORS])

    def move(self, left, right):
        """Drive every robot one control step; returns ``(B,)`` bool: crashed in this step."""
        self._check()
        p = self.params
        left = np.asarray(left, np.float64).reshape(-1)
        right = np.asarray(right, np.float64).reshape(-1)
        if left.shape != (self.n,) or right.shape != (self.n,):
            raise InputError(f"motor commands must have shape ({self.n},)")
        vl = left * (p.speed_unit * p.dt)
        vr = right * (p.speed_unit * p.dt)
        if self.n and max(np.abs(vl).max(), np.abs(vr).max()) * 1.1 >= p.radius:
            raise InputError("a wheel moves more than the robot's radius in one control step; "
                             "lower speed_unit or dt (the crash test would miss walls)")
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
        if p.sensor_noise or p.motor_noise:
            self._noise.advance()
        self.steps += 1
        return new

    def select(self, keep):
        """A batch of only the kept robots (bool mask or indices); removes the others' bodies."""
        self._check()
        keep = np.arange(self.n)[keep]
        kept = set(keep.tolist())
        for i, body in enumerate(self._bodies):
            if i not in kept:
                self.space.remove(body, *body.shapes)
        new = object.__new__(RobotBatch)
        new.__dict__.update(self.__dict__)
        new.x, new.y, new.theta = self.x[keep], self.y[keep], self.theta[keep]
        new.crashed = self.crashed[keep]
        new._noise = self._noise.select(keep)
        new._bodies = [self._bodies[i] for i in keep.tolist()]
        new._slot = {next(iter(b.shapes)): j for j, b in enumerate(new._bodies)}
        new._touched = []
        new.space.on_collision(_ROBOT_TYPE, _WALL_TYPE, begin=new._on_touch)
        new._cs = None
        self._stale = True
        return new
