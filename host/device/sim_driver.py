"""Driving the machine in Amaranth's simulator through its host protocol.

``MachineDriver(machine)`` runs ``host.device.protocol`` requests inside an async testbench: it
offers the command's words on ``cmd`` back to back, keeps ``rsp.ready`` high, collects the
response packet and records the cycle in which the command word was accepted and the cycle
in which ``done`` rose (the timing model's definition, ``machine.timing``).  ``simulate``
wraps the simulator set-up (clock, optional VCD).
"""

import contextlib
from dataclasses import dataclass

import numpy as np
from amaranth import Cat, Const, Value
from amaranth.sim import Simulator

from machine.phenotype import word_bits

from .protocol import Protocol

__all__ = ["CommandResult", "MachineDriver", "peek_phenotype", "simulate", "CLOCK_PERIOD"]

#: simulated clock period (seconds); only the VCD time axis depends on it
CLOCK_PERIOD = 10e-9


@dataclass
class CommandResult:
    name: str
    result: object
    packet: list
    #: cycle (since the start of simulation) the command word was accepted
    accepted: int
    #: cycle ``done`` was high (the acknowledge was valid); None if it never was
    done: int

    @property
    def cycles(self):
        return None if self.done is None else self.done - self.accepted


class MachineDriver:
    """Host side of the protocol for a ``Machine`` in simulation (use inside a testbench)."""

    def __init__(self, machine, clock_period=CLOCK_PERIOD):
        self.machine = machine
        #: the simulated clock's period (only bounds a wait of ``run(max_cycles=...)``)
        self.clock_period = clock_period
        self.protocol = Protocol(machine.design)
        #: index of the current clock cycle (number of clock edges so far)
        self.cycle = 0
        self._cmd = Cat(machine.cmd.payload, machine.cmd.valid)
        self._rsp = machine.rsp.payload.as_value()
        #: the machine's free-running cycle counter (counts the cycles the driver sleeps)
        self._cycles = getattr(machine, "cycles", None)
        self._started = False

    async def tick(self, ctx, n=1):
        """Let ``n`` idle cycles pass."""
        await ctx.tick().repeat(n)
        self.cycle += n

    async def run(self, ctx, request, max_cycles=None, watch=None):
        """Send one request and return its ``CommandResult`` (decoded).

        ``watch = (signal, callback)``: after every clock edge that ends a cycle in which
        ``signal`` was high, ``callback(ctx)`` is called (e.g. ``machine.pass_done`` to look
        at the phenotype memory after every pass).

        The testbench looks at every cycle while it offers words or takes response words;
        once the command's words are all accepted it sleeps until the machine answers
        (``rsp.valid`` or ``done`` rises) or ``signal`` rises, and counts the cycles that
        passed on the machine's cycle counter: a long GROW or SIGNAL costs the simulator
        no testbench work per cycle.
        """
        m = self.machine
        if not self._started:
            ctx.set(m.rsp.ready, 1)
            self._started = True
        words = request.words
        i = 0
        ctx.set(self._cmd, words[0] | (1 << 32))
        accepted = done = None
        packet = []
        start = self.cycle
        watched, callback = watch if watch is not None else (Const(0), None)
        wake = Cat(m.rsp.valid, m.done, watched)
        while True:
            ticks = ctx.tick().sample(m.cmd.ready, m.rsp.valid, self._rsp, m.done,
                                      watched).__aiter__()
            try:
                while True:
                    _, _, ready, rvalid, rdata, rdone, hit = await ticks.__anext__()
                    c = self.cycle                     # the cycle that just ended
                    self.cycle += 1
                    if hit:
                        callback(ctx)
                    if i < len(words) and ready:
                        if i == 0:
                            accepted = c
                        i += 1
                        ctx.set(self._cmd, (words[i] | (1 << 32)) if i < len(words) else 0)
                    if rdone and done is None:
                        done = c
                    if rvalid:
                        packet.append(rdata & 0xFFFFFFFF)
                        if rdata >> 32:
                            return CommandResult(request.name, request.decode(packet), packet,
                                                 accepted, done)
                    self._check_cycles(request, start, max_cycles)
                    if (self._cycles is not None and i == len(words) and not rvalid
                            and not ctx.get(wake)):
                        break
            finally:
                await ticks.aclose()
            # nothing to do until the machine answers (or ``signal`` rises)
            at = ctx.get(self._cycles)
            trigger = ctx.posedge(m.rsp.valid).posedge(m.done)
            if watch is not None:
                trigger = trigger.posedge(watched)
            if max_cycles is not None:
                left = max_cycles - (self.cycle - start) + 1
                trigger = trigger.delay(left * self.clock_period)
            await trigger
            self.cycle += (ctx.get(self._cycles) - at) % (1 << len(self._cycles))
            self._check_cycles(request, start, max_cycles)

    def _check_cycles(self, request, start, max_cycles):
        if max_cycles is not None and self.cycle - start > max_cycles:
            raise RuntimeError(f"{request.name}: no acknowledge within {max_cycles} cycles")

    # convenience -------------------------------------------------------------------------
    async def info(self, ctx):
        return await self.run(ctx, self.protocol.info())

    async def status(self, ctx):
        return await self.run(ctx, self.protocol.status())

    async def load_genotype(self, ctx, segments):
        return await self.run(ctx, self.protocol.load_genotype(segments))

    async def write_phenotype(self, ctx, words):
        return await self.run(ctx, self.protocol.write_phenotype(words))

    async def read_phenotype(self, ctx):
        return await self.run(ctx, self.protocol.read_phenotype())

    async def grow(self, ctx):
        return await self.run(ctx, self.protocol.grow())

    async def signal(self, ctx, drives, steps):
        return await self.run(ctx, self.protocol.signal(drives, steps))

    async def read_outputs(self, ctx):
        return await self.run(ctx, self.protocol.read_outputs())


def peek_phenotype(ctx, machine):
    """The phenotype memory's contents, ``(N,)`` uint16 state words, read row by row."""
    L = machine.lanes
    bits = word_bits(machine.config.preset.acc_bits)
    mem = machine.pheno_mem.data
    rows = [ctx.get(Value.cast(mem[i])) for i in range(machine.words)]
    mask = (1 << bits) - 1
    out = np.empty(machine.words * L, np.uint16)
    for i, r in enumerate(rows):
        for l in range(L):
            out[i * L + l] = (r >> (l * bits)) & mask
    return out


def simulate(machine, testbench, vcd=None, gtkw=None):
    """Run ``testbench(ctx, driver)`` against ``machine``; ``vcd``: write a waveform file."""
    sim = Simulator(machine)
    sim.add_clock(CLOCK_PERIOD)
    driver = MachineDriver(machine)

    async def tb(ctx):
        await testbench(ctx, driver)

    sim.add_testbench(tb)
    if vcd is not None:
        ctx = sim.write_vcd(vcd, gtkw, traces=[machine.cmd.valid, machine.cmd.ready,
                                              machine.cmd.payload, machine.rsp.valid,
                                              machine.rsp.payload.as_value(), machine.busy,
                                              machine.done])
    else:
        ctx = contextlib.nullcontext()
    with ctx:
        sim.run()
    return driver
