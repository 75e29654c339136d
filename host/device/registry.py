"""The device registry: names, descriptions, and opening a device for a ``machine.Design``.

``DeviceBackend`` plugs a named device into the robot loop (``host.robot.episode``): its
``grow(config, segments)`` opens a device of one module per chromosome, grows them and
returns ``DeviceModules``.
"""

from machine.design import Design
from machine.errors import ConfigError
from machine.chromosome import validate_segments

from .base import DeviceModules

__all__ = ["DEVICES", "open_device", "check_device", "probe_device", "DeviceBackend", "get_backend"]

#: device name -> one-line description
DEVICES = {
    "engine": "the compiled CoDi engine (numba; the golden model's results, fastest)",
    "emulator": "the numpy golden model (the readable reference, batched)",
    "sim": "the gateware in Amaranth's simulator (slow; small boxes)",
    "verilator": "the generated Verilog compiled with Verilator",
    "serial": "boards built by cbm build, on serial ports: serial:PORT[@BAUD][,PORT...]",
}


def check_device(name):
    """``name`` if it is a known device, else a ``ConfigError`` listing the devices."""
    if isinstance(name, str) and name.startswith("serial:"):
        from .serial import parse_serial_spec
        parse_serial_spec(name)
        return name
    if name not in DEVICES:
        raise ConfigError(f"unknown device {name!r}; devices: {', '.join(DEVICES)}")
    return name


def open_device(name, design: Design, n_modules, **options):
    """A device of ``n_modules`` machines built for ``design``."""
    check_device(name)
    if name in ("engine", "emulator"):
        from .emulator import EmulatorDevice, EngineDevice
        return (EngineDevice if name == "engine" else EmulatorDevice)(design, n_modules, **options)
    if name.startswith("serial"):
        from .serial import SerialDevice, parse_serial_spec
        if name.startswith("serial:"):
            port, baud = parse_serial_spec(name)
            options = dict(options, port=port, baud=baud)
        return SerialDevice(design, n_modules, **options)
    if name == "sim":
        from .sim import SimDevice
        return SimDevice(design, n_modules, **options)
    from .verilator import VerilatorDevice
    return VerilatorDevice(design, n_modules, **options)


def probe_device(name, design: Design, **options):
    """Open the device ``name`` for ``design`` and close it again: a command calls this
    before it creates any output, so that a device that cannot be opened is one error and
    nothing is written.

    Only the devices that can be missing or wrong are opened: ``serial`` (every port is
    opened, its link reset and its machine's INFO compared with ``design``) and
    ``verilator`` (the machine is compiled, or found in the cache); the others need nothing
    but this toolkit.
    """
    check_device(name)
    if name.startswith("serial"):
        from .serial import parse_serial_spec, serial_ports
        port = parse_serial_spec(name)[0] if name.startswith("serial:") else options.get("port")
        n_modules = len(serial_ports(port)) if port is not None else 1
    elif name == "verilator":
        n_modules = 1
    else:
        return
    open_device(name, design, n_modules, **options).close()


class DeviceBackend:
    """The robot loop's CoDi back end on a named device.

    ``lanes`` (None: ``machine.default_lanes``) fixes the ``Design`` the device is opened
    for once the interface's configuration is known, in ``grow``.
    """

    def __init__(self, name="engine", lanes=None, **options):
        self.name = check_device(name)
        self.lanes = lanes
        self.options = options

    def grow(self, config, segments):
        segments = validate_segments(segments, config, batched=True)
        dev = open_device(self.name, Design.of(config, self.lanes), segments.shape[0], **self.options)
        return DeviceModules.grow(dev, segments)


def get_backend(name="engine", lanes=None, **options):
    """The robot loop's back end for a device name (unknown names are refused)."""
    return DeviceBackend(name, lanes, **options)
