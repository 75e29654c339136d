"""hdl.uart in Amaranth's simulator: a loopback, and the receiver driven by a model of the
line (``Line``, pure Python: each bit's level for its share of cycles) whose bit period is
off the divisor, with bad stop bits, glitches and a break: the bytes sent are the bytes
received, and only those."""

import pytest
from amaranth import Module
from amaranth.sim import Simulator

from hdl.uart import UARTRx, UARTTx
from machine.errors import ConfigError


def test_uart_loopback():
    m = Module()
    m.submodules.tx = tx = UARTTx(5)
    m.submodules.rx = rx = UARTRx(5)
    m.d.comb += rx.rx.eq(tx.tx)
    data = [0x00, 0xFF, 0x5A, 0xA5, 0x01, 0x80, 0x3C]
    got = []

    async def send(ctx):
        for b in data:
            ctx.set(tx.data.payload, b)
            ctx.set(tx.data.valid, 1)
            await ctx.tick().until(tx.data.ready)
        ctx.set(tx.data.valid, 0)

    async def receive(ctx):
        ctx.set(rx.data.ready, 1)
        while len(got) < len(data):
            _, _, valid, payload, err = await ctx.tick().sample(rx.data.valid, rx.data.payload,
                                                                rx.error)
            assert not err
            if valid:
                got.append(payload)

    sim = Simulator(m)
    sim.add_clock(1e-6)
    sim.add_testbench(send)
    sim.add_testbench(receive)
    sim.run_until(1e-6 * 60 * 10 * len(data))
    assert got == data


def test_uart_divisor_is_checked():
    with pytest.raises(ConfigError, match=r"divisor \(clock cycles per UART bit\) must be an "
                                          r"integer in 4\.\.16777216, not 3"):
        UARTRx(3)


class Line:
    """The far end of the line, independent of ``hdl.uart``: the level of ``rx`` in each
    clock cycle, for a transmitter of ``period`` cycles a bit (any real number; each bit
    edge falls on the cycle nearest its exact time)."""

    def __init__(self, period):
        self.period = period
        self.t = 0.0
        self.levels = []

    def _hold(self, level, duration):
        end = self.t + duration
        self.levels += [level] * (round(end) - round(self.t))
        self.t = end

    def idle(self, bits=1):
        self._hold(1, bits * self.period)
        return self

    def byte(self, value, stop=1):
        """One 8N1 character (start bit, 8 data bits least significant first, stop bit)."""
        for level in [0] + [value >> i & 1 for i in range(8)] + [stop]:
            self._hold(level, self.period)
        return self

    def pulse(self, cycles):
        """The line low for ``cycles`` clock cycles (a glitch, or a break)."""
        self._hold(0, cycles)
        return self


def receive(levels, divisor):
    """Drive ``UARTRx(divisor)`` with ``levels`` (then idle): the bytes received, and how many
    cycles ``error`` and ``overrun`` strobed."""
    rx = UARTRx(divisor)
    got, count = [], {"error": 0, "overrun": 0}

    async def bench(ctx):
        ctx.set(rx.data.ready, 1)
        for level in levels + [1] * (3 * divisor):
            ctx.set(rx.rx, level)
            _, _, valid, payload, err, ovr = await ctx.tick().sample(
                rx.data.valid, rx.data.payload, rx.error, rx.overrun)
            if valid:
                got.append(payload)
            count["error"] += err
            count["overrun"] += ovr

    sim = Simulator(rx)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    return got, count["error"], count["overrun"]


#: bytes that show a sample taken a bit early or late: bit 7 next to the stop bit both ways,
#: bit 7 unlike bit 6, all zeros (a late stop-bit sample reads the next start bit)
OFF_RATE_BYTES = [0x00, 0x7F, 0x80, 0x55, 0xAA, 0xFF]


@pytest.mark.parametrize("offset", [-0.045, -0.03, 0.0, 0.03, 0.045])
def test_the_receiver_reads_a_transmitter_off_its_rate(offset):
    """A transmitter 3 % and 4.5 % fast or slow, bytes back to back: 8N1 sampled in the middle
    of each bit takes up to about 5 %; a receiver that samples a quarter bit away from the
    middle fails at 3 % already (32 cycles a bit: each sample's place is known to 1/32 bit)."""
    D = 32
    line = Line(D * (1 + offset)).idle(2)
    for b in OFF_RATE_BYTES:
        line.byte(b)
    got, errors, overruns = receive(line.idle(2).levels, D)
    assert (got, errors, overruns) == (OFF_RATE_BYTES, 0, 0)


def test_a_bad_stop_bit_drops_the_byte_and_strobes_error():
    """A character whose stop bit is 0 is no byte (whatever its data bits) and counts one
    framing error; the next good byte is received."""
    D = 16
    line = Line(D).idle(2).byte(0x3C).idle(1)
    for b in (0xFF, 0x00, 0x81):
        line.byte(b, stop=0).idle(2).byte(0x40 | b & 0x0F).idle(1)
    got, errors, _ = receive(line.levels, D)
    assert got == [0x3C, 0x4F, 0x40, 0x41]
    assert errors == 3


@pytest.mark.parametrize("cycles", [1, 4, 8])
def test_a_glitch_shorter_than_half_a_bit_is_no_byte(cycles):
    """A low pulse of at most half a bit (the start bit is checked in its middle) is not a
    start bit: no byte, no error, and the next character is read."""
    D = 16
    got, errors, _ = receive(Line(D).idle(2).pulse(cycles).idle(2).byte(0xC3).levels, D)
    assert (got, errors) == ([0xC3], 0)


@pytest.mark.parametrize("bits", [10.3, 15.5, 31])
def test_a_break_is_one_framing_error_and_no_byte(bits):
    """The line held low (a break) for ``bits`` bit times: one framing error, no byte (not
    one made of the line's return to idle), and the next character is read."""
    D = 16
    got, errors, _ = receive(Line(D).idle(2).pulse(bits * D).idle(12).byte(0x96).levels, D)
    assert (got, errors) == ([0x96], 1)
