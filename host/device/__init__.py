"""Where the host runs the CoDi machine: the golden model, the gateware in Amaranth's
simulator, or the generated Verilog under Verilator (see ``host.device.base``).

    dev = open_device("verilator", config, n_modules=3)
    dev.load_genotype(segments); ticks, stable = dev.grow()
    dev.signal(drives, 16); sums = dev.read_outputs()

``DeviceBackend(name)`` plugs a device into the robot loop (``host.episode.evaluate``).
"""

from emulator.errors import ConfigError
from .base import Device, DeviceBackend, DeviceError, DeviceModules, DeviceStatus, default_lanes

__all__ = ["DEVICES", "open_device", "get_backend", "Device", "DeviceBackend", "DeviceError",
           "DeviceModules", "DeviceStatus", "default_lanes"]

#: device name -> one-line description
DEVICES = {
    "emulator": "the numpy golden model (fast, batched)",
    "sim": "the gateware in Amaranth's simulator (slow; small boxes)",
    "verilator": "the generated Verilog compiled with Verilator",
}


def open_device(name, config, n_modules, lanes=None, **options):
    """A device of ``n_modules`` machines for ``config``."""
    if name == "emulator":
        from .emulator import EmulatorDevice
        return EmulatorDevice(config, n_modules, lanes)
    if name == "sim":
        from .sim import SimDevice
        return SimDevice(config, n_modules, lanes, **options)
    if name == "verilator":
        from .verilator import VerilatorDevice
        return VerilatorDevice(config, n_modules, lanes, **options)
    raise ConfigError(f"unknown device {name!r}; devices: {', '.join(DEVICES)}")


def get_backend(name="emulator", lanes=None, **options):
    """The robot loop's back end for a device name (unknown names are refused)."""
    return DeviceBackend(name, lanes, **options)
