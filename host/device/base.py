"""The host's view of the CoDi machine: its protocol commands, for a batch of modules.

A ``Device`` holds ``n_modules`` machines of one configuration (one per robot) and offers
the commands of the machine's host protocol (``hdl.protocol``), each applied to every
module at once: ``load_genotype``, ``grow``, ``signal``, ``read_outputs``,
``read_phenotype``, ``write_phenotype``, ``status``.  Back ends differ only in where the
machine runs (the golden model, Amaranth's simulator, Verilator on the generated Verilog);
they must give identical results.  ``DeviceBackend`` adapts a device to the robot loop's
seam (``host.episode``): ``grow(config, segments)`` returns grown modules with ``burst`` and
``select``.
"""

from dataclasses import dataclass

import numpy as np

from emulator.chromosome import validate_segments
from emulator.config import MachineConfig
from emulator.errors import CbmError, ConfigError, InputError
from emulator.timing import Timing

__all__ = ["Device", "DeviceError", "DeviceStatus", "DeviceBackend", "DeviceModules", "default_lanes"]


class DeviceError(CbmError):
    """A device that cannot be opened, or a machine that answered wrongly."""


@dataclass
class DeviceStatus:
    """STATUS of every module: ``(B,)`` arrays."""

    ticks: np.ndarray
    stable: np.ndarray
    grown: np.ndarray
    cycles: np.ndarray


def default_lanes(config: MachineConfig):
    """The lane count hardware back ends use unless told: 4, 2 or 1, whichever divides X."""
    X = config.size[0]
    return next(L for L in (4, 2, 1) if X % L == 0)


class Device:
    """Base class: argument checks shared by every back end."""

    name = "?"

    def __init__(self, config: MachineConfig, n_modules, lanes=None):
        if not isinstance(config, MachineConfig):
            raise ConfigError(f"config must be an emulator.MachineConfig, not {type(config).__name__}")
        if isinstance(n_modules, bool) or not isinstance(n_modules, (int, np.integer)) or n_modules < 0:
            raise ConfigError(f"n_modules must be a non-negative integer, not {n_modules!r}")
        from hdl.protocol import check_lanes
        self.config = config
        self.n_modules = int(n_modules)
        self.lanes = check_lanes(config, default_lanes(config) if lanes is None else lanes)
        self.timing = Timing(config, self.lanes)

    # helpers for subclasses -----------------------------------------------------------
    def _segments(self, segments):
        s = validate_segments(segments, self.config, batched=True)
        if s.shape[0] != self.n_modules:
            raise InputError(f"load_genotype needs one chromosome per module ({self.n_modules}), "
                             f"not {s.shape[0]}")
        return s

    def _drives(self, drives):
        from emulator.signaling import check_drives
        return check_drives(self.config, drives, self.n_modules)

    def _steps(self, steps):
        from hdl.protocol import MAX_STEPS
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 0 <= steps <= MAX_STEPS:
            raise InputError(f"burst steps must be an integer in 0..{MAX_STEPS}, not {steps!r}")
        return int(steps)

    def _keep(self, keep):
        idx = np.arange(self.n_modules)[keep]
        if len(set(idx.tolist())) != idx.size:
            raise InputError("select: a module cannot be kept twice on a hardware device")
        return idx

    # the protocol, for every module --------------------------------------------------
    def load_genotype(self, segments):
        raise NotImplementedError

    def grow(self):
        """Returns ``(ticks (B,), stable (B,))``."""
        raise NotImplementedError

    def signal(self, drives, steps):
        raise NotImplementedError

    def read_outputs(self):
        """``(B, n_channels)`` channel sums of the last burst."""
        raise NotImplementedError

    def read_phenotype(self):
        """``(B, N)`` packed state words."""
        raise NotImplementedError

    def write_phenotype(self, words):
        raise NotImplementedError

    def status(self) -> DeviceStatus:
        raise NotImplementedError

    def select(self, keep) -> "Device":
        """A device with only the kept modules (the others are released)."""
        raise NotImplementedError

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class DeviceModules:
    """Grown modules on a device, as the robot loop sees them."""

    def __init__(self, device, ticks, stable):
        self.device = device
        self.ticks = np.asarray(ticks)
        self.stable = np.asarray(stable)

    @property
    def n_modules(self):
        return self.device.n_modules

    def burst(self, drives, steps):
        self.device.signal(drives, steps)
        return self.device.read_outputs()

    def select(self, keep):
        return DeviceModules(self.device.select(keep), self.ticks[keep], self.stable[keep])

    def close(self):
        self.device.close()


class DeviceBackend:
    """The robot loop's CoDi back end on a named device (see ``host.device.open_device``)."""

    def __init__(self, name="emulator", lanes=None, **options):
        from . import DEVICES
        if name not in DEVICES:
            raise ConfigError(f"unknown device {name!r}; devices: {', '.join(DEVICES)}")
        self.name = name
        self.lanes = lanes
        self.options = options

    def grow(self, config, segments):
        from . import open_device
        segments = validate_segments(segments, config, batched=True)
        dev = open_device(self.name, config, segments.shape[0], lanes=self.lanes, **self.options)
        dev.load_genotype(segments)
        ticks, stable = dev.grow()
        return DeviceModules(dev, ticks, stable)
