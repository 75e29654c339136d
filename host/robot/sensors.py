"""The Khepera's eight infra-red proximity sensors, after O. Michel's Khepera Simulator.

Each sensor casts three rays from its position on the body: a centre ray along the sensor's
axis and two side rays at ``±side_ray_deg``.  The first wall on a ray gives a tabled value,
looked up by the wall's depth *measured from the sensor along the sensor's axis* (the
forward component, as in Michel's sample grid); the three values are summed, and the sum goes
through Michel's noise: below 7 it is replaced by a random 0..6, above 1022 it is 1023,
otherwise it is multiplied by a uniform factor in [0.9, 1.1], truncated and clipped to 1023.

Rays are cast against the world's static segments by ``CompiledRayCaster`` (the compiled
kernels of ``host.robot.kernels``, which the default compiled robot loop runs fused with the
rest of a sample), by ``NumpyRayCaster`` (vectorised over every ray of every robot, with the
same float operations) or by ``PymunkRayCaster`` (``segment_query_first`` on the pymunk
space, the reference the tests compare the other two with).
"""

import math

import numpy as np

__all__ = ["SENSOR_LAYOUT", "N_SENSORS", "CENTRE_DEPTHS", "CENTRE_VALUES", "SIDE_DEPTHS",
           "SIDE_VALUES", "SIDE_RAY_DEG", "NumpyRayCaster", "PymunkRayCaster", "CompiledRayCaster",
           "IRSensors", "tabled_value", "michel_noise"]

#: (x, y, facing angle in degrees) of sensors 0..7 in the robot frame (mm; x forward, y left)
SENSOR_LAYOUT = ((9.5, 23.0, 90.0), (18.0, 17.5, 45.0), (24.5, 5.5, 0.0), (24.5, -5.5, 0.0),
                 (18.0, -17.5, -45.0), (9.5, -23.0, -90.0), (-23.0, -9.5, 180.0),
                 (-23.0, 9.5, 180.0))
N_SENSORS = len(SENSOR_LAYOUT)
#: Michel's table: depth (mm, from the sensor, along its axis) of the five samples of a ray
#: and the value the first sample inside an obstacle gives
CENTRE_DEPTHS = (12.0, 20.0, 32.0, 44.0, 58.0)
CENTRE_VALUES = (900, 750, 650, 160, 40)
SIDE_DEPTHS = (4.0, 8.0, 16.0, 26.0, 40.0)
SIDE_VALUES = (1023, 800, 600, 400, 60)
#: angle of the two side rays from the sensor axis (this project's choice; see docs/robot.md)
SIDE_RAY_DEG = 30.0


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


class CompiledRayCaster:
    """``NumpyRayCaster``'s query (same candidates, same float operations, same results)
    answered by the compiled ``kernels.cast_batch``."""

    def __init__(self, segments):
        from . import kernels
        self._kernels = kernels
        self.segs = kernels.segment_table(segments)

    def cast(self, ox, oy, dx, dy, length, cx, cy, reach):
        f8 = np.float64
        ox, oy, dx, dy = (np.ascontiguousarray(a, f8) for a in (ox, oy, dx, dy))
        out = np.empty(ox.shape)
        self._kernels.cast_batch(ox, oy, dx, dy, np.ascontiguousarray(length, f8),
                                 np.ascontiguousarray(cx, f8), np.ascontiguousarray(cy, f8),
                                 float(reach), self.segs, out)
        return out


class PymunkRayCaster:
    """The same query answered by ``pymunk`` segment queries on a space's static walls."""

    def __init__(self, space, shape_filter):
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


class IRSensors:
    """Michel's three-ray IR model for the eight Khepera sensors, over a batch of robots."""

    def __init__(self, caster, side_ray_deg=SIDE_RAY_DEG):
        if not 0.0 < side_ray_deg < 60.0:
            raise ValueError("side_ray_deg must lie in (0, 60) degrees")
        self.caster = caster
        self.side_ray_deg = float(side_ray_deg)
        lay = np.array(SENSOR_LAYOUT, np.float64)
        sa = math.radians(self.side_ray_deg)
        cos_side = math.cos(sa)
        offs = np.array([0.0, sa, -sa])
        ang = np.radians(lay[:, 2])[:, None] + offs                        # (8, 3)
        # rays in the order sensor-major, (centre, left side, right side)
        self._sx = np.repeat(lay[:, 0], 3)
        self._sy = np.repeat(lay[:, 1], 3)
        self._rdx = np.array([math.cos(a) for a in ang.ravel()])
        self._rdy = np.array([math.sin(a) for a in ang.ravel()])
        #: cos of each ray's angle to its sensor axis: along-ray distance -> forward depth
        self._fwd = np.tile([1.0, cos_side, cos_side], N_SENSORS)
        self._is_centre = np.tile([True, False, False], N_SENSORS)
        self._length = np.where(self._is_centre, CENTRE_DEPTHS[-1], SIDE_DEPTHS[-1] / cos_side) + 1e-9
        #: no ray ends farther than this from the robot's centre (mm), with a margin
        self.reach = float(np.hypot(self._sx, self._sy).max() + self._length.max() + 1.0)
        #: the rays' geometry as one ``(6, 24)`` table for the compiled kernels
        self.rays = np.ascontiguousarray(np.stack(
            [self._sx, self._sy, self._rdx, self._rdy, self._fwd, self._length]))

    def ray_geometry(self, x, y, c, s):
        """World origins and directions ``(B, 24)`` of every ray for poses with cos/sin c, s."""
        ox = x[:, None] + c[:, None] * self._sx - s[:, None] * self._sy
        oy = y[:, None] + s[:, None] * self._sx + c[:, None] * self._sy
        dx = c[:, None] * self._rdx - s[:, None] * self._rdy
        dy = s[:, None] * self._rdx + c[:, None] * self._rdy
        return ox, oy, dx, dy

    def ray_depths(self, x, y, c, s):
        """``(B, 8, 3)`` forward depth of the first wall on each ray (inf: none in range)."""
        ox, oy, dx, dy = self.ray_geometry(x, y, c, s)
        t = self.caster.cast(ox, oy, dx, dy, self._length, x, y, self.reach)
        return (t * self._fwd).reshape(-1, N_SENSORS, 3)

    def sums(self, x, y, c, s):
        """``(B, 8)`` noiseless sums of the three tabled ray values."""
        depth = self.ray_depths(x, y, c, s)
        v = tabled_value(depth[..., 0], CENTRE_DEPTHS, CENTRE_VALUES) \
            + tabled_value(depth[..., 1], SIDE_DEPTHS, SIDE_VALUES) \
            + tabled_value(depth[..., 2], SIDE_DEPTHS, SIDE_VALUES)
        return v

    def read(self, x, y, c, s, u_factor=None, u_low=None):
        """``(B, 8)`` sensor values 0..1023; noiseless (sum clipped to 1023) without draws."""
        v = self.sums(x, y, c, s)
        if u_factor is None:
            return np.minimum(v, 1023)
        return michel_noise(v, u_factor, u_low)
