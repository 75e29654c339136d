"""Whole samples in one compiled call: the robot loop and the engine's burst together.

With the compiled robot loop (``RobotParams.caster`` "compiled") and the engine device, a
sample is sense -> drives -> burst -> motors -> move -> progress, three compiled calls and
the Python between them.  ``run_samples`` runs up to a noise block of samples of the whole
batch in one call instead (``kernels.sense_batch``, the engine's burst kernel,
``kernels.post_batch``: the same functions, in the same order, so the results are the
same bits), and returns after the first sample in which a robot is done (crashed or
lapped), so that the caller retires it exactly as the sample-by-sample loop does.

The burst is specialised per preset's neuron numbers (``engine._kernels``), so the loop is
too: one compiled version per set of numbers, closing over them (plain integers, so that
the on-disk cache finds it again in the next process: a closure over a compiled function
would not be found, since a dispatcher pickles with a per-process id) and calling
``engine._kernels.burst_steps`` inlined with them as constants.
"""

import numpy as np

from machine.errors import InputError
from engine._kernels import burst_steps
from .jit import njit
from .kernels import post_batch, sense_batch
from .sensors import N_SENSORS

__all__ = ["run_samples"]

_loops = {}


def _sample_loop(numbers):
    loop = _loops.get(numbers)
    if loop is None:
        loop = _loops[numbers] = _make_sample_loop(*numbers)
    return loop


def _make_sample_loop(threshold, reset_below, acc_min, acc_max):
    THR, RESET, AMIN, AMAX = (np.int32(v) for v in (threshold, reset_below, acc_min, acc_max))

    @njit(cache=True, nogil=True)
    def sample_loop(n_max, steps, x, y, theta, crashed, noise, row, sensor_noise, motor_noise,
                    rays, reach, segs, sensors, input_sensor, input_ring, t0, t1, drive,
                    blind, far_drives, values, scaled, drives,
                    bufs, cur, head, tail, drv, out,
                    motor_speed, motors, mm_per_unit, wheel_base, radius, cx, cy, bearing,
                    total, done):
        """Up to ``n_max`` samples from noise row ``row``; returns ``(samples, cur)``, or
        ``(-1, cur)`` if a wheel would move the robot's radius or more."""
        n, n_in = drives.shape
        pad, masks, offs, wire_neg, fire_val, cor_i, cor_src, cor_w, nidx, nacc, ndrv_idx = head
        chan_cells, chan_sign, chan_ptr, chan_rows, cin_row, cin_mod, cin_neuron = tail
        for k in range(n_max):
            r = row + k
            sense_batch(x, y, theta, noise, r, sensor_noise, rays, reach, segs, sensors,
                        input_sensor, input_ring, t0, t1, drive, values, scaled, drives)
            for i in range(n):
                for j in range(n_in):
                    drv[i * n_in + j] = far_drives[j] if blind else drives[i, j]
            out[:] = 0
            cur = burst_steps(THR, RESET, AMIN, AMAX, bufs, cur, pad, masks, offs, wire_neg,
                              fire_val, cor_i, cor_src, cor_w, nidx, nacc, ndrv_idx, drv,
                              chan_cells, chan_sign, chan_ptr, chan_rows, cin_row, cin_mod,
                              cin_neuron, out, steps)
            n_done = post_batch(out, motor_speed, motors, x, y, theta, crashed, noise, r,
                                motor_noise, mm_per_unit, wheel_base, radius, segs, cx, cy,
                                bearing, total, done)
            if n_done < 0:
                return -1, cur
            if n_done > 0:
                return k + 1, cur
        return n_max, cur

    return sample_loop


def run_samples(robots, modules, parts, interface, progress, steps, n_max, far_drives=None):
    """Run up to ``n_max`` samples of ``robots`` (a compiled ``RobotBatch``) with
    ``modules`` (``DeviceModules`` on the engine) through ``parts``, their
    ``burst_parts()``, and ``interface`` (a ``BrainInterface``); ``far_drives``
    ``(n_inputs,)``: the drives of a blinded robot (None: the sensors' own).  Stops after
    the first sample in which a robot is done.  Returns ``(samples, done (B,) bool)``."""
    if parts is None or not robots.compiled:
        raise InputError("run_samples needs the compiled robot loop and the engine device")
    numbers, bufs, cur, head, tail = parts
    n_max = robots.noise_span(n_max)
    sensors, input_sensor, input_ring, t0, t1, drive = interface.tables
    n = robots.n
    values = np.empty((n, N_SENSORS), np.int64)
    scaled = np.empty((n, sensors.size), np.int64)
    drives = np.empty((n, input_sensor.size), np.int64)
    blind = far_drives is not None
    far = np.ascontiguousarray(far_drives if blind else np.zeros(input_sensor.size), np.int64)
    drv = np.empty(n * input_sensor.size, np.int16)
    out = np.empty((n, interface.config.n_channels), np.int64)
    motors = np.empty((n, 2), np.int64)
    done = np.zeros(n, bool)
    p = robots.params
    block, row = robots._noise_block()
    ir = robots.sensors
    k, cur = _sample_loop(numbers)(
        n_max, steps, robots.x, robots.y, robots.theta, robots.crashed, block, row,
        p.sensor_noise, p.motor_noise, ir.rays, ir.reach, robots._segs, sensors, input_sensor,
        input_ring, t0, t1, drive, blind, far, values,
        scaled, drives, bufs, cur, head, tail, drv, out, interface.params.motor_speed, motors,
        robots._mm_per_unit, p.wheel_base, p.radius, progress.cx, progress.cy,
        progress._bearing, progress.total, done)
    if k < 0:
        raise robots._too_fast()
    modules.bursts_done(cur, k, steps, drv.reshape(n, -1), out)
    robots.samples_done(k)
    return k, done
