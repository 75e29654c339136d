"""The host's view of the CoDi machine: its protocol commands, for a batch of modules.

A ``Device`` holds ``n_modules`` machines of one configuration (one per robot) and offers
the commands of the machine's host protocol (``machine.protocol``), each applied to every
module at once: ``load_genotype``, ``grow``, ``signal``, ``read_outputs``,
``read_phenotype``, ``write_phenotype``, ``status``.  Back ends differ only in where the
machine runs (the golden model, Amaranth's simulator, Verilator on the generated Verilog);
they must give identical results.  Every device is opened for a ``machine.Design`` (the
configuration with its lane count, validated where it was made).  ``DeviceModules`` is what
the robot loop (``host.robot.episode``) holds: grown modules with ``burst`` and ``select``.
"""

from dataclasses import dataclass

import numpy as np

from machine.protocol import MAX_STEPS
from machine.checks import check_int
from machine.chromosome import validate_segments
from machine.config import check_drives
from machine.design import Design
from machine.errors import CbmError, ConfigError, InputError
from machine.phenotype import NEURON, Phenotype

__all__ = ["Device", "DeviceError", "DeviceStatus", "DeviceModules"]


class DeviceError(CbmError):
    """A device that cannot be opened, or a machine that answered wrongly."""


@dataclass
class DeviceStatus:
    """STATUS of every module: ``(B,)`` arrays."""

    ticks: np.ndarray
    stable: np.ndarray
    grown: np.ndarray
    cycles: np.ndarray


class Device:
    """Base class: argument checks shared by every back end."""

    name = "?"

    def __init__(self, design: Design, n_modules):
        if not isinstance(design, Design):
            raise ConfigError(f"a device needs a machine.Design, not {type(design).__name__}")
        self.design = design
        self.config = design.config
        self.lanes = design.lanes
        self.n_modules = check_int(n_modules, "n_modules", lo=0)
        self.timing = design.timing

    # helpers for subclasses -----------------------------------------------------------
    def _segments(self, segments):
        s = validate_segments(segments, self.config, batched=True)
        if s.shape[0] != self.n_modules:
            raise InputError(f"load_genotype needs one chromosome per module ({self.n_modules}), "
                             f"not {s.shape[0]}")
        return s

    def _drives(self, drives):
        return check_drives(self.config, drives, self.n_modules)

    def _steps(self, steps):
        return check_int(steps, "burst steps", 0, MAX_STEPS, InputError)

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
    """Grown modules on a device, as the robot loop sees them.

    ``ticks`` and ``stable`` are the GROW results, ``phenotype`` the grown modules read back
    from the device that grew them (READ_PHENOTYPE) and ``neurons`` their neuron counts, so
    the evolution and the replay report what ran without growing anything a second time.
    """

    def __init__(self, device, ticks, stable, phenotype):
        self.device = device
        self.ticks = np.asarray(ticks)
        self.stable = np.asarray(stable)
        #: the grown modules (``Phenotype``), as the device read them back after GROW
        self.phenotype = phenotype
        self.neurons = (phenotype.type == NEURON).sum(axis=1)

    @classmethod
    def grow(cls, device, segments):
        """Load ``segments`` (one chromosome per module), grow them, count their neurons."""
        device.load_genotype(segments)
        ticks, stable = device.grow()
        grown = Phenotype.from_words(device.read_phenotype(), device.config.preset.acc_bits)
        return cls(device, ticks, stable, grown)

    @property
    def n_modules(self):
        return self.device.n_modules

    def burst(self, drives, steps):
        self.device.signal(drives, steps)
        return self.device.read_outputs()

    def burst_parts(self):
        """The engine's burst for a compiled sample loop (``host.robot.fused``), or None
        where the device has none (every device but the engine)."""
        parts = getattr(self.device, "burst_parts", None)
        return parts() if parts is not None else None

    def bursts_done(self, cur, bursts, steps, drives, outputs):
        """Tell the device what ran through ``burst_parts``."""
        self.device.bursts_done(cur, bursts, steps, drives, outputs)

    def select(self, keep):
        return DeviceModules(self.device.select(keep), self.ticks[keep], self.stable[keep],
                             self.phenotype.select(keep))

    def close(self):
        self.device.close()
