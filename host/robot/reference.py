"""The reference robot: the compiled kernels' work done again with numpy and pymunk.

Beside the compiled path, never inside it: the tests compare the two bit for bit, and
``RobotParams(caster="numpy" | "pymunk")`` runs a ``RobotBatch`` on ``ReferenceKernels``
instead of ``host.robot.kernels``.

- The sensor model (``sensor_values``, ``IRSensors``): the rays of ``sensors.ray_table``
  cast by a ray caster, Michel's table (``tabled_value``) and noise (``michel_noise``);
- the ray casters: ``NumpyRayCaster`` (vectorised over every ray of every robot, with the
  compiled kernels' float operations), ``PymunkRayCaster`` (``segment_query_first`` on a
  pymunk space: an independent implementation, agreeing to 1e-7 mm) and
  ``CompiledRayCaster`` (the compiled ``kernels.cast_batch`` behind the same interface, so
  that the tests compare the three ray by ray);
- the pymunk space (``build_space``): the world's walls as static segments in
  ``WALL_CATEGORY``; each robot is a 55 mm disc (a sensor shape on a dynamic body, so that
  contacts with the static walls are reported but never resolved) in a collision category
  that walls see and robots do not, so robots neither collide with nor see each other;
- ``ReferenceKernels``: ``sense_batch``, ``move_batch`` and ``post_batch`` with the compiled
  kernels' arguments and results, the crash test being pymunk's own contact detection.
"""

import math

import numpy as np
import pymunk

from . import kernels
from .fitness import TWO_PI, clockwise_step
from .interface import sensor_drives
from .sensors import (CENTRE_DEPTHS, CENTRE_VALUES, SIDE_DEPTHS, SIDE_VALUES, SIDE_RAY_DEG,
                      N_SENSORS, RAYS_PER_SENSOR, FACTOR_COLUMN, LOW_COLUMN, MOTOR_COLUMN,
                      ray_table)
from .world import World

__all__ = ["tabled_value", "michel_noise", "ray_geometry", "sensor_values", "IRSensors",
           "NumpyRayCaster", "PymunkRayCaster", "CompiledRayCaster", "build_space",
           "ReferenceKernels", "WALL_CATEGORY", "ROBOT_CATEGORY", "WALL_FILTER", "ROBOT_FILTER",
           "RAY_FILTER"]

WALL_CATEGORY = 0b01
ROBOT_CATEGORY = 0b10
#: walls are seen by robots and rays
WALL_FILTER = pymunk.ShapeFilter(categories=WALL_CATEGORY)
#: robots touch walls only (not each other)
ROBOT_FILTER = pymunk.ShapeFilter(categories=ROBOT_CATEGORY, mask=WALL_CATEGORY)
#: sensor rays see walls only (not robots)
RAY_FILTER = pymunk.ShapeFilter(mask=WALL_CATEGORY)
_WALL_TYPE, _ROBOT_TYPE = 1, 2


# ---------------------------------------------------------------------------------------------
# the sensor model

def tabled_value(depth, depths, values):
    """Michel's value for the first wall at forward ``depth`` (array) on a ray: the value of
    the first sample at or beyond the wall, 0 past the last sample."""
    table = np.append(np.asarray(values, np.int64), 0)
    return table[np.searchsorted(np.asarray(depths, np.float64), depth, side="left")]


def michel_noise(sums, u_factor, u_low):
    """Michel's sensor noise on integer sums, from uniform [0, 1) draws of the same shape."""
    low = np.floor(u_low * 7.0).astype(np.int64)
    noisy = np.minimum(np.floor(sums * (0.9 + 0.2 * u_factor)).astype(np.int64), 1023)
    return np.where(sums < 7, low, np.where(sums > 1022, 1023, noisy))


def ray_geometry(rays, x, y, c, s):
    """World origins and directions ``(B, 24)`` of every ray (``rays``: ``ray_table``'s) for
    poses with cos/sin c, s."""
    sx, sy, rdx, rdy = rays[0], rays[1], rays[2], rays[3]
    ox = x[:, None] + c[:, None] * sx - s[:, None] * sy
    oy = y[:, None] + s[:, None] * sx + c[:, None] * sy
    dx = c[:, None] * rdx - s[:, None] * rdy
    dy = s[:, None] * rdx + c[:, None] * rdy
    return ox, oy, dx, dy


def ray_depths(caster, rays, reach, x, y, c, s):
    """``(B, 8, 3)`` forward depth of the first wall on each ray (inf: none in range)."""
    ox, oy, dx, dy = ray_geometry(rays, x, y, c, s)
    t = caster.cast(ox, oy, dx, dy, rays[5], x, y, reach)
    return (t * rays[4]).reshape(-1, N_SENSORS, RAYS_PER_SENSOR)


def sensor_sums(caster, rays, reach, x, y, c, s):
    """``(B, 8)`` noiseless sums of the three tabled ray values."""
    depth = ray_depths(caster, rays, reach, x, y, c, s)
    return tabled_value(depth[..., 0], CENTRE_DEPTHS, CENTRE_VALUES) \
        + tabled_value(depth[..., 1], SIDE_DEPTHS, SIDE_VALUES) \
        + tabled_value(depth[..., 2], SIDE_DEPTHS, SIDE_VALUES)


def sensor_values(caster, rays, reach, x, y, c, s, u_factor=None, u_low=None):
    """``(B, 8)`` sensor values 0..1023; noiseless (sum clipped to 1023) without draws."""
    v = sensor_sums(caster, rays, reach, x, y, c, s)
    if u_factor is None:
        return np.minimum(v, 1023)
    return michel_noise(v, u_factor, u_low)


class IRSensors:
    """Michel's three-ray IR model for the eight Khepera sensors, over a batch of robots, with
    one ray caster: ``sensor_values`` and its parts on ``ray_table(side_ray_deg)``."""

    def __init__(self, caster, side_ray_deg=SIDE_RAY_DEG):
        self.caster = caster
        self.side_ray_deg = float(side_ray_deg)
        self.rays, self.reach = ray_table(self.side_ray_deg)

    def ray_geometry(self, x, y, c, s):
        return ray_geometry(self.rays, x, y, c, s)

    def ray_depths(self, x, y, c, s):
        return ray_depths(self.caster, self.rays, self.reach, x, y, c, s)

    def sums(self, x, y, c, s):
        return sensor_sums(self.caster, self.rays, self.reach, x, y, c, s)

    def read(self, x, y, c, s, u_factor=None, u_low=None):
        return sensor_values(self.caster, self.rays, self.reach, x, y, c, s, u_factor, u_low)


# ---------------------------------------------------------------------------------------------
# ray casters: first hit distance of many rays, ``inf`` where nothing is hit within ``length``

class NumpyRayCaster:
    """First hit of many rays on a fixed set of segments, vectorised with numpy.

    Only segments that pass within ``reach`` of a ray bundle's centre are tested against that
    bundle's rays, so the cost grows with the walls near each robot, not with the world.
    A robot's result depends on its own rays only (exact minima; no batch-wide arithmetic).
    """

    def __init__(self, segments):
        seg = np.asarray(segments, np.float64).reshape(-1, 2, 2)
        self.ax, self.ay = seg[:, 0, 0].copy(), seg[:, 0, 1].copy()
        self.ex, self.ey = seg[:, 1, 0] - self.ax, seg[:, 1, 1] - self.ay
        self._ee = self.ex * self.ex + self.ey * self.ey

    def near(self, cx, cy, reach):
        """``(B, S)`` bool: segments within ``reach`` of each bundle centre."""
        px = cx[:, None] - self.ax
        py = cy[:, None] - self.ay
        t = np.clip((px * self.ex + py * self.ey) / self._ee, 0.0, 1.0)
        dx = px - t * self.ex
        dy = py - t * self.ey
        return dx * dx + dy * dy <= reach * reach

    def cast(self, ox, oy, dx, dy, length, cx, cy, reach):
        """Hit distance along each ray, ``inf`` where nothing is hit within ``length``.

        ``ox, oy, dx, dy``: ``(B, R)`` origins and unit directions of each bundle's R rays;
        ``length``: ``(R,)``; ``cx, cy``: ``(B,)`` bundle centres (the robots); ``reach``: no
        ray ends farther than this from its bundle's centre.
        """
        B, R = ox.shape
        out = np.full((B, R), np.inf)
        near = self.near(cx, cy, reach)
        k = int(near.sum(1).max()) if B else 0
        if k == 0:
            return out
        cand = np.argsort(~near, axis=1, kind="stable")[:, :k]            # (B, k)
        valid = np.take_along_axis(near, cand, 1)[:, None, :]              # (B, 1, k)
        ax, ay = self.ax[cand][:, None, :], self.ay[cand][:, None, :]
        ex, ey = self.ex[cand][:, None, :], self.ey[cand][:, None, :]
        ox, oy, dx, dy = ox[..., None], oy[..., None], dx[..., None], dy[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = dx * ey - dy * ex
            qx, qy = ax - ox, ay - oy
            t = (qx * ey - qy * ex) / denom
            u = (qx * dy - qy * dx) / denom
            hit = valid & (t >= 0.0) & (t <= length[:, None]) & (u >= 0.0) & (u <= 1.0)
        np.minimum(out, np.where(hit, t, np.inf).min(axis=2), out=out)
        return out


class PymunkRayCaster:
    """The same query answered by ``pymunk`` segment queries on a space's static walls."""

    def __init__(self, space, shape_filter=RAY_FILTER):
        self.space = space
        self.filter = shape_filter

    def cast(self, ox, oy, dx, dy, length, cx=None, cy=None, reach=None):
        B, R = ox.shape
        out = np.full((B, R), np.inf)
        q = self.space.segment_query_first
        for b in range(B):
            for r in range(R):
                L = float(length[r])
                a = (float(ox[b, r]), float(oy[b, r]))
                e = (a[0] + float(dx[b, r]) * L, a[1] + float(dy[b, r]) * L)
                info = q(a, e, 0.0, self.filter)
                if info is not None:
                    out[b, r] = info.alpha * L
        return out


class CompiledRayCaster:
    """``NumpyRayCaster``'s query (same candidates, same float operations, same results)
    answered by the compiled ``kernels.cast_batch``."""

    def __init__(self, segments):
        self.segs = kernels.segment_table(segments)

    def cast(self, ox, oy, dx, dy, length, cx, cy, reach):
        f8 = np.float64
        ox, oy, dx, dy = (np.ascontiguousarray(a, f8) for a in (ox, oy, dx, dy))
        out = np.empty(ox.shape)
        kernels.cast_batch(ox, oy, dx, dy, np.ascontiguousarray(length, f8),
                           np.ascontiguousarray(cx, f8), np.ascontiguousarray(cy, f8),
                           float(reach), self.segs, out)
        return out


# ---------------------------------------------------------------------------------------------
# the batch kernels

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


class ReferenceKernels:
    """``kernels.sense_batch``, ``move_batch`` and ``post_batch`` (the same arguments, the
    same results bit for bit) for one batch of robots, with numpy and one pymunk space.

    ``caster`` ("numpy" or "pymunk") casts the rays; the walls are the world's, in the
    caster and the space, so the kernels' wall table ``segs`` is not read.  The space holds a
    disc per robot, placed at its pose (``x``, ``y``), and decides crashes: a robot whose
    disc touches a wall after a move is put back at its last free pose.  ``select(keep)``
    gives the kernels of the kept robots (their discs; the others' leave the space).
    """

    def __init__(self, world: World, caster, radius, dt, x, y):
        self.space = space = build_space(world)
        if caster == "numpy":
            self.caster = NumpyRayCaster(world.segments)
        elif caster == "pymunk":
            self.caster = PymunkRayCaster(space, RAY_FILTER)
        else:
            raise ValueError(f"the reference casters are 'numpy' and 'pymunk', not {caster!r}")
        self.dt = dt
        self._bodies = []
        for px, py in zip(x.tolist(), y.tolist()):
            body = pymunk.Body(1.0, 1.0)
            body.position = (float(px), float(py))
            shape = pymunk.Circle(body, radius)
            shape.sensor = True
            shape.filter = ROBOT_FILTER
            shape.collision_type = _ROBOT_TYPE
            space.add(body, shape)
            self._bodies.append(body)
        self._watch()

    def _watch(self):
        self._slot = {next(iter(b.shapes)): i for i, b in enumerate(self._bodies)}
        self._touched = []
        self.space.on_collision(_ROBOT_TYPE, _WALL_TYPE, begin=self._on_touch)

    def _on_touch(self, arbiter, space, data):
        a, b = arbiter.shapes
        self._touched.append(a if a.collision_type == _ROBOT_TYPE else b)

    def select(self, keep):
        """The kernels of robots ``keep`` (indices); the others' discs leave the space."""
        keep = np.asarray(keep).tolist()
        kept = set(keep)
        for i, body in enumerate(self._bodies):
            if i not in kept:
                self.space.remove(body, *body.shapes)
        new = object.__new__(ReferenceKernels)
        new.space, new.caster, new.dt = self.space, self.caster, self.dt
        new._bodies = [self._bodies[i] for i in keep]
        new._watch()
        return new

    def sense_batch(self, x, y, theta, noise, row, sensor_noise, rays, reach, segs,
                    sensors, input_sensor, input_ring, t0, t1, drive, values, scaled, drives):
        c, s = _cos_sin(theta)
        if sensor_noise:
            u = noise[:, row]
            values[:] = sensor_values(self.caster, rays, reach, x, y, c, s,
                                      u[:, FACTOR_COLUMN:FACTOR_COLUMN + N_SENSORS],
                                      u[:, LOW_COLUMN:LOW_COLUMN + N_SENSORS])
        else:
            values[:] = sensor_values(self.caster, rays, reach, x, y, c, s)
        if drives.shape[1]:
            drives[:], scaled[:] = sensor_drives(values, sensors, input_sensor, input_ring,
                                                 t0, t1, drive)

    def move_batch(self, left, right, x, y, theta, crashed, noise, row, motor_noise,
                   mm_per_unit, wheel_base, radius, segs, new):
        vl = left * mm_per_unit
        vr = right * mm_per_unit
        if x.size and max(np.abs(vl).max(), np.abs(vr).max()) * 1.1 >= radius:
            return False
        dist = 0.5 * (vl + vr)
        dth = (vr - vl) / wheel_base
        if motor_noise:
            m = noise[:, row, MOTOR_COLUMN:]
            fx, fy, fth = 0.9 + 0.2 * m[:, 0], 0.9 + 0.2 * m[:, 1], 0.95 + 0.1 * m[:, 2]
            dth = dth * fth
        cm, sm = _cos_sin(theta + 0.5 * dth)
        dx, dy = dist * cm, dist * sm
        if motor_noise:
            dx, dy = dx * fx, dy * fy
        moving = ~crashed
        nx = np.where(moving, x + dx, x)
        ny = np.where(moving, y + dy, y)
        nth = np.where(moving, theta + dth, theta)
        nth = np.remainder(nth + math.pi, TWO_PI) - math.pi
        self._touched.clear()
        for body, px, py in zip(self._bodies, nx.tolist(), ny.tolist()):
            body.position = (px, py)
        self.space.step(self.dt)
        touched = np.zeros(x.size, bool)
        for shape in self._touched:
            touched[self._slot[shape]] = True
        # a robot that touched a wall stays at its last free pose (the pose before this step)
        x[:] = np.where(touched, x, nx)
        y[:] = np.where(touched, y, ny)
        theta[:] = np.where(touched, theta, nth)
        for i in np.flatnonzero(touched).tolist():
            self._bodies[i].position = (float(x[i]), float(y[i]))
        new[:] = touched & moving
        crashed |= new
        return True

    def post_batch(self, sums, motor_speed, motors, x, y, theta, crashed, noise, row,
                   motor_noise, mm_per_unit, wheel_base, radius, segs, cx, cy, bearing, total,
                   done):
        motors[:] = np.sign(sums).astype(np.int64) * motor_speed
        moved = np.zeros(x.size, bool)
        if not self.move_batch(motors[:, 0].astype(np.float64), motors[:, 1].astype(np.float64),
                               x, y, theta, crashed, noise, row, motor_noise, mm_per_unit,
                               wheel_base, radius, segs, moved):
            return -1
        clockwise_step(cx, cy, x, y, bearing, total)
        done[:] = crashed | (total >= TWO_PI)
        return int(done.sum())
