"""The gateware in Amaranth's simulator as a device: one simulated ``Machine`` per module.

Each machine's simulation runs in its own thread, in an async testbench that takes
requests from a queue, drives them through ``host.device.sim_driver.MachineDriver`` (the same driver the
gateware tests use) and hands back the response packet with its cycle stamps.  Between
commands the simulation simply waits; simulated time does not pass.
"""

import queue
import threading

from .base import DeviceError
from .protocol_device import ProtocolDevice

__all__ = ["SimDevice", "SimTransport"]

_STOP = object()


class SimTransport:
    """One simulated machine, or with ``modules`` (and ``resident``) a module array
    (``hdl.modules.ModuleArray``) of that many behind the same ports."""

    def __init__(self, design, vcd=None, modules=1, resident=False):
        from amaranth.sim import Simulator
        from hdl.machine import Machine
        from hdl.modules import ModuleArray
        from host.device.sim_driver import CLOCK_PERIOD, MachineDriver
        if modules == 1 and not resident:
            self.machine = Machine(design)
        else:
            self.machine = ModuleArray(design, modules, resident=resident)
        self._inbox = queue.Queue()
        self._outbox = queue.Queue()
        sim = Simulator(self.machine)
        sim.add_clock(CLOCK_PERIOD)
        driver = MachineDriver(self.machine)

        async def serve(ctx):
            while True:
                req = self._inbox.get()
                if req is _STOP:
                    return
                try:
                    r = await driver.run(ctx, req, max_cycles=50_000_000)
                    self._outbox.put((r.packet, r.accepted, r.done))
                except BaseException as e:               # hand the failure to the host
                    self._outbox.put(e)
                    return

        sim.add_testbench(serve)

        def run():
            try:
                if vcd:
                    with sim.write_vcd(vcd):
                        sim.run()
                else:
                    sim.run()
            except BaseException as e:
                self._outbox.put(e)

        self._thread = threading.Thread(target=run, daemon=True, name="cbm-sim")
        self._thread.start()
        self._closed = False

    def transact(self, request):
        if self._closed:
            raise DeviceError("the simulated machine has been closed")
        self._inbox.put(request)
        got = self._outbox.get()
        if isinstance(got, BaseException):
            self._closed = True
            raise DeviceError(f"simulation failed: {type(got).__name__}: {got}")
        return got

    def close(self):
        if not self._closed:
            self._closed = True
            self._inbox.put(_STOP)
            self._thread.join(timeout=30)


class SimDevice(ProtocolDevice):
    name = "sim"

    def __init__(self, design, n_modules, check_timing=True, vcd=None):
        if vcd and n_modules != 1:
            raise DeviceError("a waveform (vcd) can be written for a single module only")
        transports = [SimTransport(design, vcd) for _ in range(n_modules)]
        super().__init__(design, transports, check_timing)
