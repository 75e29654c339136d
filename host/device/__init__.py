"""Where the host runs the CoDi machine: the golden model, the gateware in Amaranth's
simulator, or the generated Verilog under Verilator (see ``host.device.base``).

    dev = open_device("verilator", Design(config, 4), n_modules=3)
    dev.load_genotype(segments); ticks, stable = dev.grow()
    dev.signal(drives, 16); sums = dev.read_outputs()

- ``base``: ``Device`` (the protocol's commands for a batch of modules), ``DeviceModules``;
- ``spec``: ``DeviceSpec``, the device (and its lanes, ports) as one value, read once from
  ``--device`` / ``--lanes``;
- ``registry``: ``open_device``, ``probe_device`` (open and close a device before a command
  writes anything), ``DeviceBackend`` for the robot loop;
- ``emulator``, ``sim``, ``verilator``, ``serial``: the back ends (``serial``: boards built
  by ``cbm build``, ``--device serial:PORT[@BAUD]``);
- ``verilator_serial``: the Verilated serial top behind a loopback TCP port (pyserial
  ``socket://``), with optional byte faults, for testing the serial device without hardware;
- ``protocol``: the host-side encoder of the wire format (``machine.protocol``);
- ``protocol_device``: a device of hardware machines reached through transports;
- ``sim_driver``: driving a ``hdl.machine.Machine`` in Amaranth's simulator;
- ``vector_check``: the golden vectors replayed on any device;
- ``brain``: a brain paged through the gateware, one machine per configuration.
"""

from .base import Device, DeviceError, DeviceModules, DeviceStatus
from .registry import (DEVICES, DeviceBackend, DeviceKind, DeviceSpec, get_backend, open_device,
                       probe_device)

__all__ = ["DEVICES", "DeviceKind", "DeviceSpec", "open_device", "probe_device", "get_backend",
           "Device", "DeviceBackend", "DeviceError", "DeviceModules", "DeviceStatus"]
