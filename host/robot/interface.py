"""The paper's controller interface between the Khepera and a CoDi module (Cho & Song, Fig. 8).

Four IR sensors (0 left, 2 and 3 front, 5 right) are scaled to 1..32, inverted (32 = far):
``scaled = 32 - value // 32``.  Each feeds one side face of the box through three nested,
centred squares: a scaled value below ``thresholds[0]`` drives the smallest square, one up to
``thresholds[1]`` the middle square, one above it the largest (every cell of a square gets
``drive``).  The module's input cells are the union of the four largest squares.  Two output
channels, a centred square on the top face (z = Z-1) and one on the bottom face (z = 0), give
the left and the right motor: ``+motor_speed``, 0 or ``-motor_speed`` from the sign of the
channel's sum over a burst of ``burst_steps`` signaling steps per sensor sample.
"""

from dataclasses import dataclass, fields

import numpy as np

from machine.config import NEURON_ACTIVITIES
from machine import MachineConfig
from machine.errors import ConfigError, InputError
from machine.geometry import parse_size
from machine.presets import get_preset
from machine.checks import known_fields
from .sensors import N_SENSORS
from machine.checks import check_int

__all__ = ["InterfaceParams", "BrainInterface", "FACES", "scale_sensor", "sensor_drives"]

#: side faces by name: (axis fixed, value at the low or high end)
FACES = {"west": ("x", 0), "east": ("x", 1), "south": ("y", 0), "north": ("y", 1)}


def scale_sensor(values):
    """IR values 0..1023 -> 1..32, inverted (0 -> 32 far, 1023 -> 1 touching)."""
    v = np.asarray(values, np.int64)
    return 32 - (np.clip(v, 0, 1023) >> 5)


def _levels(scaled, t0, t1):
    s = np.asarray(scaled)
    return (s >= t0).astype(np.int64) + (s > t1)


def sensor_drives(values, sensors, input_sensor, input_ring, t0, t1, drive):
    """``(drives (B, n_inputs) int64, scaled (B, n_sensors))`` for ``(B, 8)`` IR values, from
    an interface's ``BrainInterface.tables`` (the numpy form of the interface part of the
    compiled ``kernels.sense_batch``)."""
    sc = scale_sensor(np.asarray(values)[:, sensors])
    driven = _levels(sc, t0, t1)[:, input_sensor] >= input_ring
    return driven.astype(np.int64) * drive, sc


def _int(v, name, lo, hi):
    return check_int(v, f"interface parameter {name}", lo, hi)


@dataclass(frozen=True)
class InterfaceParams:
    """All the choices of the controller interface, with the project's defaults."""

    size: tuple = (8, 8, 8)                          # the CoDi box X, Y, Z
    preset: str = "cho-song"
    sensors: tuple = (0, 2, 3, 5)                    # the IR sensors used, in input order
    faces: tuple = ("west", "north", "south", "east")   # the side face each sensor drives
    region_sizes: tuple = (2, 4, 6)                  # sides of the three nested squares
    thresholds: tuple = (10, 20)                     # < t0 smallest, t0..t1 middle, > t1 largest
    drive: int = 1                                   # drive value of each driven input cell
    #: side of each output channel's square; 4: with 2, 41 % of random modules have no
    #: neuron in a wheel's square at cho-song's 0.2 (docs/robot.md)
    output_size: int = 4
    motor_speed: int = 5                             # |motor command| in speed units
    burst_steps: int = 16                            # signaling steps per sensor sample
    max_growth_ticks: int = 256
    #: what an output neuron contributes to its channel: "input" (its signed input: it can
    #: drive a wheel forwards and backwards, as the paper's robot does) or "fired" (+1 a
    #: firing: 0 or +5 only); every device implements both (machine.MachineConfig)
    neuron_activity: str = "input"

    def __post_init__(self):
        size = parse_size(self.size, "interface parameter size")
        object.__setattr__(self, "size", size)
        X, Y, Z = size
        try:
            preset = get_preset(self.preset)
        except ConfigError as e:
            raise ConfigError(f"interface parameter preset: {e}") from None
        object.__setattr__(self, "preset", preset.name)
        sensors = tuple(self.sensors)
        faces = tuple(self.faces)
        if not sensors:
            raise ConfigError("interface parameter sensors must list at least one sensor")
        sensors = tuple(_int(s, "sensors", 0, N_SENSORS - 1) for s in sensors)
        if len(set(sensors)) != len(sensors):
            raise ConfigError("interface parameter sensors lists a sensor twice")
        if len(faces) != len(sensors):
            raise ConfigError(f"interface parameter faces must name one face per sensor "
                              f"({len(sensors)}), not {len(faces)}")
        for f in faces:
            if f not in FACES:
                raise ConfigError(f"interface parameter faces: unknown face {f!r} "
                                  f"(one of {', '.join(FACES)})")
        if len(set(faces)) != len(faces):
            raise ConfigError("interface parameter faces uses a face twice")
        object.__setattr__(self, "sensors", sensors)
        object.__setattr__(self, "faces", faces)
        rs = tuple(self.region_sizes)
        if len(rs) != 3:
            raise ConfigError("interface parameter region_sizes must give three square sizes")
        rs = tuple(_int(v, "region_sizes", 1, 1 << 20) for v in rs)
        if not rs[0] < rs[1] < rs[2]:
            raise ConfigError(f"interface parameter region_sizes must grow strictly, not {list(rs)}")
        for f in faces:
            axis = FACES[f][0]
            w = (Y if axis == "x" else X)
            if rs[2] > min(w, Z):
                raise ConfigError(
                    f"size {X}x{Y}x{Z} is too small for the controller interface: its {f} face is "
                    f"{w}x{Z} cells, the largest input square (region_sizes {list(rs)}) needs "
                    f"{rs[2]}x{rs[2]}")
        object.__setattr__(self, "region_sizes", rs)
        th = tuple(self.thresholds)
        if len(th) != 2:
            raise ConfigError("interface parameter thresholds must give two values")
        th = tuple(_int(v, "thresholds", 1, 32) for v in th)
        if not th[0] <= th[1]:
            raise ConfigError(f"interface parameter thresholds must not decrease, not {list(th)}")
        object.__setattr__(self, "thresholds", th)
        _int(self.drive, "drive", 1, 127)
        _int(self.output_size, "output_size", 1, min(X, Y))
        _int(self.motor_speed, "motor_speed", 1, 100)
        _int(self.burst_steps, "burst_steps", 1, 1 << 16)
        _int(self.max_growth_ticks, "max_growth_ticks", 1, 65535)
        if self.neuron_activity not in NEURON_ACTIVITIES:
            raise ConfigError(f"interface parameter neuron_activity must be one of "
                              f"{', '.join(NEURON_ACTIVITIES)}, not {self.neuron_activity!r}")

    def to_dict(self):
        return {f.name: (list(v) if isinstance(v, tuple) else v)
                for f in fields(self) for v in [getattr(self, f.name)]}

    @classmethod
    def from_dict(cls, d):
        d = known_fields(cls, d, "interface")
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})


def _square(n, s):
    """Indices of a centred run of ``s`` cells in ``0..n-1`` (offset rounded down)."""
    a = (n - s) // 2
    return range(a, a + s)


def _face_cell(face, u, w, size):
    X, Y, Z = size
    axis, high = FACES[face]
    if axis == "x":
        return ((X - 1) if high else 0, u, w)
    return (u, (Y - 1) if high else 0, w)


class BrainInterface:
    """Sensor values -> drives, channel sums -> motor commands, for one ``InterfaceParams``.

    ``config`` is the ``MachineConfig`` the module runs on: the input cells (sensor-major, each
    sensor's largest square in raster order of its face) and the channels ``left`` (top face)
    and ``right`` (bottom face).  ``regions[k]`` holds sensor k's three squares (cell lists);
    for input cell j, ``input_sensor[j]`` is its sensor's position in ``params.sensors`` and
    ``input_ring[j]`` the smallest square holding it (0, 1, 2): it is driven when that sensor's
    level is at least its ring.
    """

    def __init__(self, params: InterfaceParams = None):
        self.params = p = params or InterfaceParams()
        X, Y, Z = p.size
        cells, sensor_of, ring_of = [], [], []
        self.regions = []                                   # per sensor: three lists of cells
        for k, face in enumerate(p.faces):
            width = Y if FACES[face][0] == "x" else X
            squares = [{_face_cell(face, u, w, p.size) for w in _square(Z, s) for u in _square(width, s)}
                       for s in p.region_sizes]
            self.regions.append([sorted(sq, key=lambda c: (c[2], c[1], c[0])) for sq in squares])
            for c in self.regions[-1][2]:
                cells.append(c)
                sensor_of.append(k)
                ring_of.append(0 if c in squares[0] else 1 if c in squares[1] else 2)
        if len(set(cells)) != len(cells):
            raise ConfigError("interface parameters: the input squares of two faces overlap")
        o = p.output_size
        top = [(x, y, Z - 1) for y in _square(Y, o) for x in _square(X, o)]
        bottom = [(x, y, 0) for y in _square(Y, o) for x in _square(X, o)]
        self.config = MachineConfig(p.size, p.preset, input_cells=cells, channels=[top, bottom],
                                    channel_names=("left", "right"),
                                    max_growth_ticks=p.max_growth_ticks,
                                    drive_max=max(p.drive, 1), neuron_activity=p.neuron_activity)
        self.input_sensor = np.array(sensor_of, np.int64)
        self.input_ring = np.array(ring_of, np.int64)
        self._sensors = np.array(p.sensors, np.int64)

    @property
    def n_inputs(self):
        return self.config.n_inputs

    @property
    def tables(self):
        """``(sensors, input_sensor, input_ring, t0, t1, drive)``: what the compiled kernels
        (``kernels.sense_batch``) need to compute ``drives`` exactly as this class does."""
        t0, t1 = self.params.thresholds
        return self._sensors, self.input_sensor, self.input_ring, int(t0), int(t1), int(self.params.drive)

    @staticmethod
    def _values(sensor_values):
        v = np.asarray(sensor_values)
        if v.ndim != 2 or v.shape[1] != N_SENSORS:
            raise InputError(f"sensor values must have shape (robots, {N_SENSORS}), not {v.shape}")
        return v

    def scaled(self, sensor_values):
        """``(B, n_sensors)`` scaled activations 1..32 of the used sensors (for plots and traces)."""
        return scale_sensor(self._values(sensor_values)[:, self._sensors])

    def levels(self, scaled):
        """``(B, n_sensors)`` which square each activation drives: 0 smallest, 1 middle, 2 largest."""
        return _levels(scaled, *self.params.thresholds)

    def drives(self, sensor_values):
        """``(drives (B, n_inputs) int64, scaled (B, n_sensors))`` for ``(B, 8)`` IR values."""
        return sensor_drives(self._values(sensor_values), *self.tables)

    def motor_commands(self, channel_sums):
        """``(B, 2)`` (left, right) motor commands in speed units from ``(B, 2)`` channel sums."""
        c = np.asarray(channel_sums)
        if c.ndim != 2 or c.shape[1] != 2:
            raise InputError(f"channel sums must have shape (robots, 2), not {c.shape}")
        return np.sign(c).astype(np.int64) * self.params.motor_speed
