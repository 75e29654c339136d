"""Machine configuration: box, preset, input cells, output channels and limits.

One ``MachineConfig`` describes both the emulator and the gateware (``hdl``) built for it;
it is validated on construction and every error names the parameter at fault.
"""

from enum import StrEnum

import numpy as np

from .checks import check_choice, check_int
from .errors import ConfigError, InputError
from .geometry import Box, parse_size
from .presets import get_preset

__all__ = ["MachineConfig", "NeuronActivity", "check_drives", "face_centre_io", "machine_config",
           "DEFAULT_SIZE", "DEFAULT_PRESET", "MAX_GROWTH_TICKS", "DRIVE_MAX"]

#: a configuration's defaults: the box, the preset, the growth tick limit, the largest drive
DEFAULT_SIZE = "8x8x8"
DEFAULT_PRESET = "cho-song"
MAX_GROWTH_TICKS = 256
DRIVE_MAX = 15


class NeuronActivity(StrEnum):
    """What a neuron cell of an output channel contributes to the channel in a step.

    ``FIRED``: +1 in a step where it fires (the spec's rule, a machine's default);
    ``INPUT``: the signed input it integrates that step, ``sum_d w(d) * in[d]`` over its
    dendrite directions (the drive excluded), so that a neuron output can be negative.
    """

    FIRED = "fired"
    INPUT = "input"


def _cell_tuple(cell, box, what):
    try:
        c = tuple(cell)
    except TypeError:
        raise ConfigError(f"{what} must be an (x, y, z) triple, not {cell!r}") from None
    if len(c) != 3 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) for v in c):
        raise ConfigError(f"{what} must be an (x, y, z) triple of integers, not {cell!r}")
    c = tuple(int(v) for v in c)
    if not box.contains(c):
        raise ConfigError(f"{what} {c} is outside the {box.X}x{box.Y}x{box.Z} box")
    return c


class MachineConfig:
    """Everything that fixes the machine's behaviour besides the chromosome.

    Parameters
    ----------
    size: ``"XxYxZ"``, an int (cube) or a triple.
    preset: preset name or ``Preset``.
    input_cells: cells that take the host's drive values (only where a neuron grew).
    channels: output channels, each a sequence of cells; a channel's value over a burst is
        the sum of its cells' activity over the burst's steps.
    channel_names: one name per channel (default ``ch0``, ``ch1``, ...).
    max_growth_ticks: growth stops after this many ticks even if not stable.
    drive_max: largest drive value the host may give an input cell.
    neuron_activity: what a neuron in a channel contributes in a step, a ``NeuronActivity``
        (or its name); the spec's rule, ``FIRED``, by default.
    """

    def __init__(self, size=DEFAULT_SIZE, preset=DEFAULT_PRESET, input_cells=(), channels=(),
                 channel_names=None, max_growth_ticks=MAX_GROWTH_TICKS, drive_max=DRIVE_MAX,
                 neuron_activity=NeuronActivity.FIRED):
        self._preset = get_preset(preset)
        self._box = Box(parse_size(size), self._preset.wrap)
        box = self._box
        cells = tuple(_cell_tuple(c, box, f"input_cells[{i}]") for i, c in enumerate(input_cells))
        if len(set(cells)) != len(cells):
            dup = next(c for c in cells if cells.count(c) > 1)
            raise ConfigError(f"input_cells lists cell {dup} twice")
        self._input_cells = cells
        chans = []
        for k, ch in enumerate(channels):
            try:
                ch = list(ch)
            except TypeError:
                raise ConfigError(f"channels[{k}] must be a list of cells") from None
            if not ch:
                raise ConfigError(f"channels[{k}] is empty")
            cc = tuple(_cell_tuple(c, box, f"channels[{k}] cell") for c in ch)
            if len(set(cc)) != len(cc):
                raise ConfigError(f"channels[{k}] lists a cell twice")
            chans.append(cc)
        self._channels = tuple(chans)
        if channel_names is None:
            channel_names = tuple(f"ch{k}" for k in range(len(chans)))
        channel_names = tuple(channel_names)
        if len(channel_names) != len(chans) or not all(isinstance(n, str) and n for n in channel_names):
            raise ConfigError("channel_names must give one non-empty name per channel")
        self._channel_names = channel_names
        self._max_growth_ticks = check_int(max_growth_ticks, "max_growth_ticks", 1, 65535)
        self._drive_max = check_int(drive_max, "drive_max", 0, 127)
        self._neuron_activity = check_choice(neuron_activity, NeuronActivity, "neuron_activity")

    # read-only parameters -----------------------------------------------------------------
    preset = property(lambda self: self._preset)
    box = property(lambda self: self._box)
    size = property(lambda self: self._box.size)
    n_cells = property(lambda self: self._box.n_cells)
    input_cells = property(lambda self: self._input_cells)
    channels = property(lambda self: self._channels)
    channel_names = property(lambda self: self._channel_names)
    max_growth_ticks = property(lambda self: self._max_growth_ticks)
    drive_max = property(lambda self: self._drive_max)
    neuron_activity = property(lambda self: self._neuron_activity)

    @property
    def n_inputs(self):
        return len(self._input_cells)

    @property
    def n_channels(self):
        return len(self._channels)

    @property
    def input_indices(self):
        """Raster index of each input cell."""
        return np.array([self._box.index(*c) for c in self._input_cells], np.int64)

    def channel_indices(self, k):
        return np.array([self._box.index(*c) for c in self._channels[k]], np.int64)

    @property
    def drive_bits(self):
        return max(1, int(self._drive_max).bit_length())

    def replace(self, **changes):
        d = dict(size=self.size, preset=self._preset, input_cells=self._input_cells,
                 channels=self._channels, channel_names=self._channel_names,
                 max_growth_ticks=self._max_growth_ticks, drive_max=self._drive_max,
                 neuron_activity=self._neuron_activity)
        unknown = set(changes) - set(d)
        if unknown:
            raise ConfigError(f"unknown configuration parameter {sorted(unknown)[0]!r}")
        if "channels" in changes and "channel_names" not in changes \
                and len(tuple(changes["channels"])) != len(self._channels):
            d["channel_names"] = None
        d.update(changes)
        return MachineConfig(**d)

    def to_dict(self):
        d = {
            "size": list(self.size),
            "preset": self._preset.to_dict(),
            "input_cells": [list(c) for c in self._input_cells],
            "channels": [[list(c) for c in ch] for ch in self._channels],
            "channel_names": list(self._channel_names),
            "max_growth_ticks": self._max_growth_ticks,
            "drive_max": self._drive_max,
        }
        if self._neuron_activity is not NeuronActivity.FIRED:   # the spec's rule when absent
            d["neuron_activity"] = self._neuron_activity.value
        return d

    @classmethod
    def from_dict(cls, d):
        if not isinstance(d, dict):
            raise ConfigError("machine configuration must be a mapping")
        known = {"size", "preset", "input_cells", "channels", "channel_names",
                 "max_growth_ticks", "drive_max", "neuron_activity"}
        unknown = set(d) - known
        if unknown:
            raise ConfigError(f"unknown configuration parameter {sorted(unknown)[0]!r}")
        if "size" not in d:
            raise ConfigError("machine configuration lacks 'size'")
        return cls(**d)

    def __eq__(self, other):
        return isinstance(other, MachineConfig) and self.to_dict() == other.to_dict()

    def __repr__(self):
        X, Y, Z = self.size
        return (f"MachineConfig({X}x{Y}x{Z}, preset={self._preset.name!r}, "
                f"{self.n_inputs} inputs, {self.n_channels} channels)")


def check_drives(config: MachineConfig, drives, n_modules):
    """Validate host drives: ``(B, n_inputs)`` integers in ``0..drive_max``."""
    try:
        d = np.asarray(drives)
    except Exception:
        raise InputError("drives must be an array of integers") from None
    if d.dtype == bool:
        d = d.astype(np.int64)
    if d.size and not np.issubdtype(d.dtype, np.integer):
        if np.issubdtype(d.dtype, np.floating) and np.all(np.isfinite(d)) and np.all(d == np.round(d)):
            d = d.astype(np.int64)
        else:
            raise InputError(f"drives must be integers, not {d.dtype} values")
    if d.ndim == 1 and n_modules == 1:
        d = d[None]
    want = (n_modules, config.n_inputs)
    if d.shape != want:
        if d.ndim == 1 and d.shape[0] == config.n_inputs:
            d = np.broadcast_to(d, want)
        else:
            raise InputError(f"drives must have shape (modules, inputs) = {want}, not {d.shape}")
    if d.size and (d.min() < 0 or d.max() > config.drive_max):
        bad = d.min() if d.min() < 0 else d.max()
        raise InputError(f"drives must lie in 0..drive_max ({config.drive_max}); got {int(bad)}")
    return np.asarray(d, np.int16)


def face_centre_io(size):
    """The robot experiment's layout, one cell per region (this toolkit's default).

    Input cells: the centres of the four side faces, in the order x = 0, x = X-1, y = 0,
    y = Y-1 (at z = Z // 2); output channels: the centre of the top face (z = Z-1, left
    motor) and of the bottom face (z = 0, right motor).  Coinciding cells (a box of width 1
    or 2) are listed once.
    """
    X, Y, Z = parse_size(size)
    xc, yc, zc = X // 2, Y // 2, Z // 2
    inputs = []
    for c in ((0, yc, zc), (X - 1, yc, zc), (xc, 0, zc), (xc, Y - 1, zc)):
        if c not in inputs:
            inputs.append(c)
    top, bottom = (xc, yc, Z - 1), (xc, yc, 0)
    channels = [[top], [bottom]] if top != bottom else [[top]]
    names = ["left", "right"] if top != bottom else ["left"]
    return inputs, channels, names


def machine_config(size=DEFAULT_SIZE, preset=DEFAULT_PRESET, max_growth_ticks=MAX_GROWTH_TICKS,
                   drive_max=DRIVE_MAX,
                   input_cells=None, channels=None, channel_names=None):
    """A ``MachineConfig`` with the face-centre I/O layout unless cells are given."""
    inputs, chans, names = face_centre_io(size)
    if input_cells is not None:
        inputs = input_cells
    if channels is not None:
        chans, names = channels, channel_names
    return MachineConfig(size, preset, input_cells=inputs, channels=chans, channel_names=names,
                         max_growth_ticks=max_growth_ticks, drive_max=drive_max)
