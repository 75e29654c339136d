"""The compiled robot kernels: sensing, the controller interface, kinematics, crash test,
fitness.

Small ``njit(cache=True)`` functions over plain arrays, nopython, one thread (the evaluation
already runs in a process pool).  ``RobotBatch`` (``host.robot.khepera``) calls them; one
sample of a whole batch is two calls:

- ``sense_batch``: pose -> the eight IR values (Michel's three-ray model and noise) and,
  when the interface's tables are given, the scaled activations and the drives;
- ``post_batch``: channel sums -> motor commands -> motion (motor noise) -> crash test ->
  the clockwise progress; it returns how many robots are done (crashed or lapped);

and ``host.robot.fused`` runs whole samples, the engine's burst between the two, in one
call.  ``move_batch`` (motion and crash test from motor commands: ``RobotBatch.move``) and
``cast_batch`` (first hits of arbitrary rays: ``reference.CompiledRayCaster``, for the tests)
share the same per-robot helpers below (inlined into each kernel: fewer functions to
compile), so every path does the same float operations.  Numbers are arguments, not
closure constants, so one compilation (cached on disk) serves every parameter set.

**Bit-identical to the reference.**  ``host.robot.reference`` does the same work with numpy
and pymunk (``ReferenceKernels``: the same three batch kernels, selected with
``RobotParams(caster="numpy" | "pymunk")``).  Every helper performs, in the same order, the
IEEE operations of the numpy code it mirrors (``NumpyRayCaster.cast``, ``sensor_values``,
``michel_noise``, ``ReferenceKernels.move_batch``, ``fitness.clockwise_step``) and of
chipmunk's circle-segment test (``CircleToSegment``: ``distsq < r * r``) that the reference
uses to decide crashes; ``cos``, ``sin``, ``atan2`` and ``fmod`` are the C library's, as
Python's ``math`` calls.  No fast-math, no reassociation, no SIMD transcendental functions,
so a robot's numbers do not depend on its place in the batch.  With ``NUMBA_DISABLE_JIT=1``
the same functions run as Python.

Array layouts (``segment_table`` below; ``sensors.ray_table``; ``sensors.NOISE_COLUMNS``):

- ``segs (5, S)``: rows ``ax, ay, ex, ey, ee`` of the world's wall segments ``a -> a + e``,
  ``ee = ex**2 + ey**2``;
- ``rays (6, R)``: rows ``sx, sy, rdx, rdy, fwd, length`` of the 24 rays (sensor-major;
  centre, left side, right side): origin and unit direction in the robot frame, the cos of
  the ray's angle to its sensor's axis, and the ray's length;
- noise ``(B, NOISE_BLOCK, 19)``: one row a control step: 0..7 sensor factors, 8..15
  low-reading draws, 16..18 motor factors (x, y, heading).
"""

import math

import numpy as np

from engine.jit import njit
from .sensors import (CENTRE_DEPTHS, CENTRE_VALUES, SIDE_DEPTHS, SIDE_VALUES, N_SENSORS,
                      RAYS_PER_SENSOR, FACTOR_COLUMN, LOW_COLUMN, MOTOR_COLUMN)

__all__ = ["segment_table", "wrap_angle", "drive_step", "touches_wall",
           "cast_batch", "sense_batch", "move_batch", "post_batch"]

PI = math.pi
TWO_PI = 2.0 * math.pi
INF = math.inf
#: Michel's table (frozen into the kernels as constants)
_CENTRE_DEPTHS = np.array(CENTRE_DEPTHS, np.float64)
_CENTRE_VALUES = np.array(CENTRE_VALUES, np.int64)
_SIDE_DEPTHS = np.array(SIDE_DEPTHS, np.float64)
_SIDE_VALUES = np.array(SIDE_VALUES, np.int64)
#: noise columns
_FACTOR, _LOW, _MOTOR = FACTOR_COLUMN, LOW_COLUMN, MOTOR_COLUMN


def segment_table(segments):
    """``(5, S)`` float64 rows ``ax, ay, ex, ey, ee`` of ``(S, 2, 2)`` segments."""
    seg = np.asarray(segments, np.float64).reshape(-1, 2, 2)
    ax, ay = seg[:, 0, 0].copy(), seg[:, 0, 1].copy()
    ex, ey = seg[:, 1, 0] - ax, seg[:, 1, 1] - ay
    return np.ascontiguousarray(np.stack([ax, ay, ex, ey, ex * ex + ey * ey]))


# ---------------------------------------------------------------------------------------------
# per-robot helpers

@njit(cache=True, inline="always")
def wrap_angle(a):
    """``numpy.remainder(a + pi, 2 pi) - pi`` bit for bit (Python's and numba's float ``%``
    are numpy's remainder: ``fmod``, then the sign fixed up)."""
    return (a + PI) % TWO_PI - PI


@njit(cache=True, inline="always")
def drive_step(x, y, theta, left, right, mm_per_unit, wheel_base, fx, fy, fth):
    """One control step of the differential drive (the whole wheel model lives here).

    ``left``, ``right``: motor commands (speed units); ``mm_per_unit``: wheel travel per
    unit in one step (``speed_unit * dt``); ``fx, fy, fth``: motor-noise factors on the x
    and y displacements and the heading change (1.0 without noise: exact).  The heading
    turns by ``dth = (vr - vl) / wheel_base * fth``; the displacement ``(vl + vr) / 2`` is
    taken along the mid-step heading ``theta + dth / 2``.  Returns the new (x, y, heading),
    the heading wrapped into [-pi, pi).
    """
    vl = left * mm_per_unit
    vr = right * mm_per_unit
    dist = 0.5 * (vl + vr)
    dth = (vr - vl) / wheel_base * fth
    hm = theta + 0.5 * dth
    dx = dist * math.cos(hm) * fx
    dy = dist * math.sin(hm) * fy
    return x + dx, y + dy, wrap_angle(theta + dth)


@njit(cache=True, inline="always")
def touches_wall(cx, cy, radius, segs):
    """Whether a disc touches a segment: chipmunk's ``CircleToSegment`` test, op for op."""
    rr = radius * radius
    for j in range(segs.shape[1]):
        ax, ay, ex, ey, ee = segs[0, j], segs[1, j], segs[2, j], segs[3, j], segs[4, j]
        t = (ex * (cx - ax) + ey * (cy - ay)) / ee
        t = max(0.0, min(t, 1.0))
        dx = (ax + ex * t) - cx
        dy = (ay + ey * t) - cy
        if dx * dx + dy * dy < rr:
            return True
    return False


@njit(cache=True, inline="always")
def _near(cx, cy, reach, segs, idx):
    """Indices (into ``idx``) of the segments within ``reach`` of (cx, cy); returns how many."""
    k = 0
    rr = reach * reach
    for j in range(segs.shape[1]):
        ax, ay, ex, ey, ee = segs[0, j], segs[1, j], segs[2, j], segs[3, j], segs[4, j]
        px = cx - ax
        py = cy - ay
        t = (px * ex + py * ey) / ee
        t = min(max(t, 0.0), 1.0)
        dx = px - t * ex
        dy = py - t * ey
        if dx * dx + dy * dy <= rr:
            idx[k] = j
            k += 1
    return k


@njit(cache=True, inline="always")
def _first_hit(ox, oy, dx, dy, length, segs, idx, k):
    """Distance along a ray to the first of the ``k`` candidate segments it hits (inf: none)."""
    best = INF
    for m in range(k):
        j = idx[m]
        ax, ay, ex, ey = segs[0, j], segs[1, j], segs[2, j], segs[3, j]
        denom = dx * ey - dy * ex
        if denom == 0.0:                       # parallel: numpy's t is inf or nan, no hit
            continue
        qx = ax - ox
        qy = ay - oy
        t = (qx * ey - qy * ex) / denom
        u = (qx * dy - qy * dx) / denom
        if t >= 0.0 and t <= length and u >= 0.0 and u <= 1.0 and t < best:
            best = t
    return best


@njit(cache=True, inline="always")
def _tabled(depth, depths, values):
    """Michel's value for the first wall at forward ``depth`` (``reference.tabled_value``)."""
    for m in range(depths.size):
        if depth <= depths[m]:
            return values[m]
    return 0


@njit(cache=True, inline="always")
def _sense_one(x, y, c, s, rays, reach, segs, idx, sums):
    """Noiseless sums of the three tabled ray values of each sensor of one robot."""
    k = _near(x, y, reach, segs, idx)
    for q in range(N_SENSORS):
        v = 0
        for r in range(RAYS_PER_SENSOR):
            j = RAYS_PER_SENSOR * q + r
            sx, sy, rdx, rdy = rays[0, j], rays[1, j], rays[2, j], rays[3, j]
            ox = x + c * sx - s * sy
            oy = y + s * sx + c * sy
            dx = c * rdx - s * rdy
            dy = s * rdx + c * rdy
            depth = _first_hit(ox, oy, dx, dy, rays[5, j], segs, idx, k) * rays[4, j]
            if r == 0:
                v += _tabled(depth, _CENTRE_DEPTHS, _CENTRE_VALUES)
            else:
                v += _tabled(depth, _SIDE_DEPTHS, _SIDE_VALUES)
        sums[q] = v


@njit(cache=True, inline="always")
def _michel(v, u_factor, u_low):
    """Michel's sensor noise on one sum (``reference.michel_noise``)."""
    if v < 7:
        return int(math.floor(u_low * 7.0))
    if v > 1022:
        return 1023
    return min(int(math.floor(v * (0.9 + 0.2 * u_factor))), 1023)


@njit(cache=True, inline="always")
def _bearing_step(cx, cy, x, y, bearing, total, i):
    """Add robot i's clockwise angle round (cx, cy) since its last bearing; True on a lap."""
    b = math.atan2(y - cy, x - cx)
    d = wrap_angle(b - bearing[i])
    total[i] -= d
    bearing[i] = b
    return total[i] >= TWO_PI


# ---------------------------------------------------------------------------------------------
# batch kernels

@njit(cache=True, nogil=True)
def cast_batch(ox, oy, dx, dy, length, cx, cy, reach, segs, out):
    """``reference.NumpyRayCaster.cast``: ``out (B, R)`` hit distances of ``(B, R)`` rays
    (inf: none)."""
    idx = np.empty(segs.shape[1], np.int64)
    for b in range(ox.shape[0]):
        k = _near(cx[b], cy[b], reach, segs, idx)
        for r in range(ox.shape[1]):
            out[b, r] = _first_hit(ox[b, r], oy[b, r], dx[b, r], dy[b, r], length[r], segs, idx, k)


@njit(cache=True, nogil=True)
def sense_batch(x, y, theta, noise, row, sensor_noise, rays, reach, segs,
                sensors, input_sensor, input_ring, t0, t1, drive, values, scaled, drives):
    """Read every robot's eight IR values into ``values (B, 8)``.

    With ``sensor_noise`` the draws are ``noise[:, row]``.  When ``drives`` has columns, the
    interface runs too: ``scaled (B, n_sensors)`` gets ``32 - v // 32`` of the ``sensors``
    used, each sensor's level (0, 1, 2 from the thresholds ``t0``, ``t1``) drives input
    cell j with ``drive`` when it is at least ``input_ring[j]`` (``interface.sensor_drives``).
    """
    idx = np.empty(segs.shape[1], np.int64)
    sums = np.empty(N_SENSORS, np.int64)
    level = np.empty(sensors.size, np.int64)
    n_inputs = drives.shape[1]
    for i in range(x.size):
        th = theta[i]
        _sense_one(x[i], y[i], math.cos(th), math.sin(th), rays, reach, segs, idx, sums)
        for q in range(N_SENSORS):
            if sensor_noise:
                values[i, q] = _michel(sums[q], noise[i, row, _FACTOR + q], noise[i, row, _LOW + q])
            else:
                values[i, q] = min(sums[q], 1023)
        if n_inputs:
            for q in range(sensors.size):
                v = min(max(values[i, sensors[q]], 0), 1023)
                sc = 32 - (v >> 5)
                scaled[i, q] = sc
                level[q] = (1 if sc >= t0 else 0) + (1 if sc > t1 else 0)
            for j in range(n_inputs):
                drives[i, j] = drive if level[input_sensor[j]] >= input_ring[j] else 0


@njit(cache=True, inline="always")
def _move_one(i, left, right, x, y, theta, crashed, noise, row, motor_noise,
              mm_per_unit, wheel_base, radius, segs):
    """Move robot i (unless it has crashed) and test for a crash; True if it crashed now.

    A crashed robot does not move (its heading is re-wrapped, as the reference does); a
    robot whose disc touches a wall after the move is put back (stays at its last free pose)
    and is marked crashed.
    """
    if crashed[i]:
        theta[i] = wrap_angle(theta[i])
        return False
    if motor_noise:
        fx = 0.9 + 0.2 * noise[i, row, _MOTOR]
        fy = 0.9 + 0.2 * noise[i, row, _MOTOR + 1]
        fth = 0.95 + 0.1 * noise[i, row, _MOTOR + 2]
    else:
        fx = fy = fth = 1.0
    nx, ny, nth = drive_step(x[i], y[i], theta[i], left, right, mm_per_unit, wheel_base, fx, fy, fth)
    if touches_wall(nx, ny, radius, segs):
        crashed[i] = True
        return True
    x[i] = nx
    y[i] = ny
    theta[i] = nth
    return False


@njit(cache=True, nogil=True)
def move_batch(left, right, x, y, theta, crashed, noise, row, motor_noise,
               mm_per_unit, wheel_base, radius, segs, new):
    """Motor commands -> move -> crash test: ``new (B,)`` gets whether each robot crashed in
    this step.

    Returns False, moving nothing, if a wheel would move the robot's radius or more.
    """
    m = 0.0
    for i in range(x.size):
        m = max(m, abs(left[i] * mm_per_unit), abs(right[i] * mm_per_unit))
    if m * 1.1 >= radius:
        return False
    for i in range(x.size):
        new[i] = _move_one(i, left[i], right[i], x, y, theta, crashed, noise, row, motor_noise,
                           mm_per_unit, wheel_base, radius, segs)
    return True


@njit(cache=True, nogil=True)
def post_batch(sums, motor_speed, motors, x, y, theta, crashed, noise, row, motor_noise,
               mm_per_unit, wheel_base, radius, segs, cx, cy, bearing, total, done):
    """Channel sums -> motors -> move -> crash test -> clockwise progress, for one sample.

    ``motors (B, 2)`` gets ``motor_speed * sign(sums)``; ``done (B,)`` whether each robot
    has crashed or completed its lap (``crashed | progress.lap``).  Returns how many are
    done, or -1 (nothing moved) if a wheel would move the robot's radius or more.
    """
    n = x.size
    for i in range(n):
        for w in range(2):
            s = sums[i, w]
            motors[i, w] = motor_speed if s > 0 else (-motor_speed if s < 0 else 0)
    if motor_speed * mm_per_unit * 1.1 >= radius:
        for i in range(n):
            if motors[i, 0] != 0 or motors[i, 1] != 0:
                return -1
    n_done = 0
    for i in range(n):
        _move_one(i, float(motors[i, 0]), float(motors[i, 1]), x, y, theta, crashed, noise,
                  row, motor_noise, mm_per_unit, wheel_base, radius, segs)
        lap = _bearing_step(cx, cy, x[i], y[i], bearing, total, i)
        done[i] = crashed[i] or lap
        if done[i]:
            n_done += 1
    return n_done
