"""A device specification: where the machine runs and how it is built, as one value.

``--device`` and ``--lanes`` (or an API call's ``device`` and ``lanes``) are read once, where
they enter, into a ``DeviceSpec``; from then on the spec travels as a value (frozen,
comparable, picklable for pool workers and Dask) and ``spec.design(config)`` gives the
``machine.Design`` a device of that spec is opened for, once the configuration is known.

    DeviceSpec.parse("engine")                         # the compiled model
    DeviceSpec.parse("verilator", lanes=4)
    DeviceSpec.parse("serial:/dev/ttyUSB0,/dev/ttyUSB1@3000000")

Text form: a device name (``DeviceKind``), or ``serial:PORT[,PORT...][@BAUD]``: one board
per module, the baud rate after the last ``@`` (default ``DEFAULT_BAUD``).
"""

from dataclasses import dataclass
from enum import StrEnum

from machine.checks import check_int
from machine.design import Design
from machine.errors import ConfigError

from .base import DeviceError

__all__ = ["DeviceKind", "DeviceSpec", "DEVICES", "DEFAULT_BAUD"]

#: the serial link's default baud rate (``cbm build``'s too)
DEFAULT_BAUD = 115200


class DeviceKind(StrEnum):
    """The devices the machine runs on."""

    ENGINE = "engine"
    EMULATOR = "emulator"
    SIM = "sim"
    VERILATOR = "verilator"
    SERIAL = "serial"


#: device name -> one-line description
DEVICES = {
    DeviceKind.ENGINE: "the compiled CoDi engine (numba; the golden model's results, fastest)",
    DeviceKind.EMULATOR: "the numpy golden model (the readable reference, batched)",
    DeviceKind.SIM: "the gateware in Amaranth's simulator (slow; small boxes)",
    DeviceKind.VERILATOR: "the generated Verilog compiled with Verilator",
    DeviceKind.SERIAL: "boards built by cbm build, on serial ports: serial:PORT[@BAUD][,PORT...]",
}


@dataclass(frozen=True)
class DeviceSpec:
    """Which device, and for the hardware devices the lanes of the machine they build
    (None: ``machine.default_lanes`` of the configuration); for ``serial`` its ports (one per
    module) and baud rate."""

    kind: DeviceKind = DeviceKind.ENGINE
    lanes: int = None
    ports: tuple = ()
    baud: int = DEFAULT_BAUD

    @classmethod
    def parse(cls, device="engine", lanes=None):
        """The spec of a ``--device`` text (or a ``DeviceSpec``, given ``lanes`` if any)."""
        if lanes is not None:
            lanes = check_int(lanes, "lanes", lo=1)
        if isinstance(device, DeviceSpec):
            return device if lanes is None else cls(device.kind, lanes, device.ports, device.baud)
        if not isinstance(device, str):
            raise ConfigError(f"a device must be a name such as 'engine', not {device!r}")
        if device.startswith("serial:"):
            ports, baud = _serial(device)
            return cls(DeviceKind.SERIAL, lanes, ports, baud)
        try:
            kind = DeviceKind(device)
        except ValueError:
            raise ConfigError(f"unknown device {device!r}; devices: "
                              f"{', '.join(k.value for k in DeviceKind)}") from None
        return cls(kind, lanes)

    @property
    def name(self):
        """The spec as ``--device`` text (without its lanes)."""
        if self.kind is DeviceKind.SERIAL and self.ports:
            baud = "" if self.baud == DEFAULT_BAUD else f"@{self.baud}"
            return f"serial:{','.join(self.ports)}{baud}"
        return self.kind.value

    def __str__(self):
        return self.name

    def design(self, config, **stages):
        """The ``machine.Design`` a device of this spec is built for (``lanes`` checked
        against the box here: they must divide X)."""
        return Design.of(config, self.lanes, **stages)


def _serial(text):
    """``(ports, baud)`` of ``serial:PORT[,PORT...][@BAUD]``."""
    body = text[len("serial:"):]
    baud = DEFAULT_BAUD
    if "@" in body:
        head, tail = body.rsplit("@", 1)
        if not tail.isdigit() or int(tail) <= 0:
            raise DeviceError(f"serial device {text!r}: the baud rate after '@' must be a "
                              f"positive integer, not {tail!r}")
        body, baud = head, int(tail)
    ports = tuple(p for p in body.split(",") if p)
    if not ports:
        raise DeviceError(f"serial device {text!r} names no port (serial:PORT[@BAUD])")
    return ports, baud
