"""The Khepera's eight infra-red proximity sensors, after O. Michel's Khepera Simulator: the
model's numbers, shared by the compiled kernels (``host.robot.kernels``) and the references
(``host.robot.reference``).

Each sensor casts three rays from its position on the body: a centre ray along the sensor's
axis and two side rays at ``±side_ray_deg``.  The first wall on a ray gives a tabled value,
looked up by the wall's depth *measured from the sensor along the sensor's axis* (the
forward component, as in Michel's sample grid); the three values are summed, and the sum goes
through Michel's noise: below 7 it is replaced by a random 0..6, above 1022 it is 1023,
otherwise it is multiplied by a uniform factor in [0.9, 1.1], truncated and clipped to 1023.

This module holds only numbers and tables, no implementation: the sensor layout, Michel's
table, the rays' geometry (``ray_table``) and the layout of a control step's noise draws.
``kernels.sense_batch`` reads the sensors (compiled); ``reference.IRSensors`` does the same
with numpy over the numpy or pymunk ray caster.
"""

import math

import numpy as np

__all__ = ["SENSOR_LAYOUT", "N_SENSORS", "RAYS_PER_SENSOR", "CENTRE_DEPTHS", "CENTRE_VALUES",
           "SIDE_DEPTHS", "SIDE_VALUES", "SIDE_RAY_DEG", "ray_table",
           "NOISE_COLUMNS", "FACTOR_COLUMN", "LOW_COLUMN", "MOTOR_COLUMN"]

#: (x, y, facing angle in degrees) of sensors 0..7 in the robot frame (mm; x forward, y left)
SENSOR_LAYOUT = ((9.5, 23.0, 90.0), (18.0, 17.5, 45.0), (24.5, 5.5, 0.0), (24.5, -5.5, 0.0),
                 (18.0, -17.5, -45.0), (9.5, -23.0, -90.0), (-23.0, -9.5, 180.0),
                 (-23.0, 9.5, 180.0))
N_SENSORS = len(SENSOR_LAYOUT)
#: a centre ray, then the left and the right side ray
RAYS_PER_SENSOR = 3
#: Michel's table: depth (mm, from the sensor, along its axis) of the five samples of a ray
#: and the value the first sample inside an obstacle gives
CENTRE_DEPTHS = (12.0, 20.0, 32.0, 44.0, 58.0)
CENTRE_VALUES = (900, 750, 650, 160, 40)
SIDE_DEPTHS = (4.0, 8.0, 16.0, 26.0, 40.0)
SIDE_VALUES = (1023, 800, 600, 400, 60)
#: angle of the two side rays from the sensor axis (this project's choice; see docs/robot.md)
SIDE_RAY_DEG = 30.0

#: a control step's uniform draws (one row of a robot's noise block): columns
#: ``FACTOR_COLUMN + q`` sensor q's noise factor, ``LOW_COLUMN + q`` its low-reading draw,
#: ``MOTOR_COLUMN + 0, 1, 2`` the motor factors on x, y and the heading; the same layout
#: whatever noise is switched on
FACTOR_COLUMN = 0
LOW_COLUMN = N_SENSORS
MOTOR_COLUMN = 2 * N_SENSORS
NOISE_COLUMNS = 2 * N_SENSORS + 3


def ray_table(side_ray_deg=SIDE_RAY_DEG):
    """``(rays, reach)``: the 24 rays' geometry in the robot frame and how far they reach.

    ``rays (6, 24)`` float64 has rows ``sx, sy, rdx, rdy, fwd, length`` (rays sensor-major;
    centre, left side, right side): each ray's origin and unit direction, the cos of its
    angle to its sensor's axis (along-ray distance -> forward depth) and its length;
    ``reach``: no ray ends farther than this from the robot's centre (mm, with a margin).
    """
    if not 0.0 < side_ray_deg < 60.0:
        raise ValueError("side_ray_deg must lie in (0, 60) degrees")
    lay = np.array(SENSOR_LAYOUT, np.float64)
    sa = math.radians(float(side_ray_deg))
    cos_side = math.cos(sa)
    offs = np.array([0.0, sa, -sa])
    ang = np.radians(lay[:, 2])[:, None] + offs                        # (8, 3)
    sx = np.repeat(lay[:, 0], RAYS_PER_SENSOR)
    sy = np.repeat(lay[:, 1], RAYS_PER_SENSOR)
    rdx = np.array([math.cos(a) for a in ang.ravel()])
    rdy = np.array([math.sin(a) for a in ang.ravel()])
    fwd = np.tile([1.0, cos_side, cos_side], N_SENSORS)
    is_centre = np.tile([True, False, False], N_SENSORS)
    length = np.where(is_centre, CENTRE_DEPTHS[-1], SIDE_DEPTHS[-1] / cos_side) + 1e-9
    reach = float(np.hypot(sx, sy).max() + length.max() + 1.0)
    return np.ascontiguousarray(np.stack([sx, sy, rdx, rdy, fwd, length])), reach
