"""Opening a device for a ``machine.Design``, from a ``DeviceSpec``; the robot loop's back end.

``open_device(spec, design, n_modules)`` opens ``n_modules`` machines of ``design`` on the
device ``spec`` names (a ``DeviceSpec``, or its ``--device`` text, read once here).
``probe_device`` opens one and closes it again, so that a command learns that a device
cannot be opened before it writes anything.  ``DeviceBackend`` plugs a device into the robot
loop (``host.robot.episode``): its ``grow(config, segments)`` opens a device of one module per
chromosome, grows them and returns ``DeviceModules``.
"""

from machine.design import Design
from machine.chromosome import validate_segments

from .base import DeviceModules
from .spec import DEVICES, DeviceKind, DeviceSpec

__all__ = ["DEVICES", "DeviceKind", "DeviceSpec", "open_device", "probe_device",
           "DeviceBackend", "get_backend"]


def open_device(spec, design: Design, n_modules, **options):
    """A device of ``n_modules`` machines built for ``design`` on the device ``spec``."""
    spec = DeviceSpec.parse(spec)
    kind = spec.kind
    if kind in (DeviceKind.ENGINE, DeviceKind.EMULATOR):
        from .emulator import EmulatorDevice, EngineDevice
        cls = EngineDevice if kind is DeviceKind.ENGINE else EmulatorDevice
        return cls(design, n_modules, **options)
    if kind is DeviceKind.SERIAL:
        from .serial import SerialDevice
        if spec.ports:
            options = dict(options, ports=spec.ports, baud=spec.baud)
        return SerialDevice(design, n_modules, **options)
    if kind is DeviceKind.SIM:
        from .sim import SimDevice
        return SimDevice(design, n_modules, **options)
    from .verilator import VerilatorDevice
    return VerilatorDevice(design, n_modules, **options)


def probe_device(spec, design: Design, **options):
    """Open the device ``spec`` for ``design`` and close it again: a command calls this
    before it creates any output, so that a device that cannot be opened is one error and
    nothing is written.

    Only the devices that can be missing or wrong are opened: ``serial`` (every port is
    opened, its link reset and its machine's INFO compared with ``design``) and
    ``verilator`` (the machine is compiled, or found in the cache); the others need nothing
    but this toolkit.
    """
    spec = DeviceSpec.parse(spec)
    if spec.kind is DeviceKind.SERIAL:
        n_modules = len(spec.ports or options.get("ports") or ()) or 1
    elif spec.kind is DeviceKind.VERILATOR:
        n_modules = 1
    else:
        return
    open_device(spec, design, n_modules, **options).close()


class DeviceBackend:
    """The robot loop's CoDi back end on a device (a ``DeviceSpec`` or its text, with
    ``lanes`` if given: the ``Design`` it opens once the interface's configuration is known,
    in ``grow``)."""

    def __init__(self, device="engine", lanes=None, **options):
        self.spec = DeviceSpec.parse(device, lanes)
        self.options = options

    @property
    def name(self):
        return self.spec.name

    def grow(self, config, segments):
        segments = validate_segments(segments, config, batched=True)
        dev = open_device(self.spec, self.spec.design(config), segments.shape[0], **self.options)
        return DeviceModules.grow(dev, segments)


def get_backend(device="engine", lanes=None, **options):
    """The robot loop's back end for a device (unknown names are refused)."""
    return DeviceBackend(device, lanes, **options)
