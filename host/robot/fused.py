"""Whole samples in one compiled call: the robot kernels and the engine's burst together.

With the compiled robot kernels (``RobotParams.caster`` "compiled") and the engine device, a
sample is sense -> drives -> burst -> motors -> move -> progress, three compiled calls and
the Python between them.  ``sample_loop`` is a compiled loop that runs up to a noise block
of samples of the whole batch in one call instead (``kernels.sense_batch``, the engine's
``burst_steps``, ``kernels.post_batch``: the same functions, in the same order, so the
results are the same bits), and returns after the first sample in which a robot is done
(crashed or lapped), so that the caller retires it exactly as the sample-by-sample loop
does.  ``RobotBatch.run_samples`` calls it.

The burst is specialised per preset's neuron numbers (``engine.burst_steps`` takes them as
constants), so the loop is too: one compiled version per set of numbers, closing over them
(plain integers, so that the on-disk cache finds it again in the next process: a closure
over a compiled function would not be found, since a dispatcher pickles with a per-process
id) and calling ``engine.burst_steps`` inlined with them as constants.
"""

import numpy as np

from engine import burst_steps
from engine.jit import njit
from .kernels import post_batch, sense_batch

__all__ = ["sample_loop"]

_loops = {}


def sample_loop(numbers):
    """The compiled sample loop for a preset's neuron ``numbers`` (threshold, reset_below,
    acc_min, acc_max: the first item of ``burst_parts()``), compiled (or loaded from the
    disk cache) once per process."""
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

