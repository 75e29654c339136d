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

from dataclasses import dataclass

import numpy as np

from machine.config import DEFAULT_PRESET, DEFAULT_SIZE, MAX_GROWTH_TICKS, NeuronActivity
from machine import MachineConfig
from machine.errors import ConfigError, InputError
from machine.geometry import parse_size
from machine.presets import get_preset, preset_names
from machine.checks import check_int
from machine.params import Params, checker, choice, integer, param
from .sensors import N_SENSORS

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


@checker(str)
def _size(v, name, obj):
    return parse_size(v, name)


@checker(str, preset_names())
def _preset(v, name, obj):
    try:
        return get_preset(v).name
    except ConfigError as e:
        raise ConfigError(f"{name}: {e}") from None


def _ints(n, lo, hi):
    """A sequence of ``n`` integers (None: any number, at least one) in ``lo..hi``."""
    def check(v, name, obj):
        items = tuple(v)
        if n is not None and len(items) != n:
            raise ConfigError(f"{name} must give {n} values")
        return tuple(check_int(x, name, lo, hi) for x in items)
    return check


def _sensors(v, name, obj):
    sensors = _ints(None, 0, N_SENSORS - 1)(v, name, obj)
    if not sensors:
        raise ConfigError(f"{name} must list at least one sensor")
    if len(set(sensors)) != len(sensors):
        raise ConfigError(f"{name} lists a sensor twice")
    return sensors


def _faces(v, name, obj):
    faces = tuple(v)
    if len(faces) != len(obj.sensors):
        raise ConfigError(f"{name} must name one face per sensor ({len(obj.sensors)}), "
                          f"not {len(faces)}")
    for f in faces:
        if f not in FACES:
            raise ConfigError(f"{name}: unknown face {f!r} (one of {', '.join(FACES)})")
    if len(set(faces)) != len(faces):
        raise ConfigError(f"{name} uses a face twice")
    return faces


def _region_sizes(v, name, obj):
    """Three strictly growing square sides; the largest must fit every face it drives."""
    rs = _ints(3, 1, 1 << 20)(v, name, obj)
    if not rs[0] < rs[1] < rs[2]:
        raise ConfigError(f"{name} must grow strictly, not {list(rs)}")
    X, Y, Z = obj.size
    for f in obj.faces:
        w = Y if FACES[f][0] == "x" else X
        if rs[2] > min(w, Z):
            raise ConfigError(
                f"size {X}x{Y}x{Z} is too small for the controller interface: its {f} face is "
                f"{w}x{Z} cells, the largest input square (region_sizes {list(rs)}) needs "
                f"{rs[2]}x{rs[2]}")
    return rs


def _thresholds(v, name, obj):
    th = _ints(2, 1, 32)(v, name, obj)
    if not th[0] <= th[1]:
        raise ConfigError(f"{name} must not decrease, not {list(th)}")
    return th


@dataclass(frozen=True)
class InterfaceParams(Params):
    """All the choices of the controller interface, with the project's defaults."""

    PREFIX = "interface parameter"
    KIND = "interface"

    size: tuple = param(parse_size(DEFAULT_SIZE), "CoDi box XxYxZ", _size, default_text=DEFAULT_SIZE)
    preset: str = param(DEFAULT_PRESET, "CoDi preset", _preset)
    sensors: tuple = param((0, 2, 3, 5), "the IR sensors used, in input order",
                           _sensors, option=False)
    faces: tuple = param(("west", "north", "south", "east"), "the side face each sensor drives",
                         _faces, option=False)
    region_sizes: tuple = param((2, 4, 6), "sides of the three nested input squares",
                                _region_sizes, option=False)
    thresholds: tuple = param((10, 20), "a scaled sensor value below the first drives the "
                              "smallest square, up to the second the middle one, above it the "
                              "largest", _thresholds, option=False)
    drive: int = param(1, "drive value of each driven input cell", integer(1, 127), option=False)
    #: 4: with 2, 41 % of random modules have no neuron in a wheel's square at cho-song's 0.2
    #: (docs/robot.md)
    output_size: int = param(4, "side of each wheel's square of output cells, centred on the "
                             "top (left wheel) and bottom (right wheel) faces",
                             integer(1, lambda p: min(p.size[0], p.size[1])))
    motor_speed: int = param(5, "|motor command| in speed units", integer(1, 100), option=False)
    burst_steps: int = param(16, "signaling steps per sensor sample", integer(1, 1 << 16))
    max_growth_ticks: int = param(MAX_GROWTH_TICKS, "growth tick limit", integer(1, 65535),
                                  option=False)
    #: INPUT lets an output neuron drive a wheel forwards and backwards, as the paper's robot
    #: does; not the machine's default FIRED; every device implements both
    neuron_activity: NeuronActivity = param(
        NeuronActivity.INPUT, "what an output neuron gives its wheel: input (its signed input: "
        "-5, 0 or +5) or fired (+1 a firing: 0 or +5)", choice(NeuronActivity))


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
