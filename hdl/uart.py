"""A UART (8N1) with byte streams: ``UARTRx`` and ``UARTTx``.

``divisor`` is the number of clock cycles per bit (clock frequency / baud rate, rounded),
at least 4.  The receiver synchronises ``rx`` through two flip-flops, waits for a falling
edge, checks the start bit half a bit later and then samples the eight data bits (least
significant first) and the stop bit in the middle of each bit; a byte whose stop bit is 0 is
dropped and counted as a framing error (``error`` strobes), and the receiver then waits for
the line to be high (idle) again before it looks for the next start bit, so a break (the
line held low) is one error and no byte.  A low pulse of at most ``divisor // 2`` cycles is
a glitch, not a start bit.  Sampling in the middle of each bit, the receiver reads a
transmitter whose bit period is off ``divisor`` by up to 8N1's margin, 5 % less about one
clock cycle in ``10 * divisor`` (4.5 % at 32 cycles a bit).  The transmitter sends a start
bit, the eight data bits and one stop bit for every byte of its stream, back to back.
"""

from amaranth import *
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from machine.checks import check_int

__all__ = ["UARTRx", "UARTTx", "check_divisor"]


def check_divisor(divisor):
    """``divisor`` (clock cycles per bit) as an int, at least 4."""
    return check_int(divisor, "divisor (clock cycles per UART bit)", 4, 1 << 24)


class _Serial(wiring.Component):
    """What both ends of the line share: ``divisor`` clock cycles per bit, checked before
    the object exists (a refused component is no Elaboratable left unused)."""

    def __new__(cls, divisor, *, src_loc_at=0):
        divisor = check_divisor(divisor)
        self = super().__new__(cls, src_loc_at=src_loc_at + 1)
        self._divisor = divisor
        return self

    divisor = property(lambda self: self._divisor)


class UARTRx(_Serial):
    """8N1 receiver.

    Members
    -------
    rx : In(1)                       the serial line (idle high)
    data : Out(stream.Signature(8))  received bytes; a byte not taken before the next one is
                                     complete is replaced (``overrun`` strobes)
    error : Out(1)                   strobe: a byte with a bad stop bit was dropped
    overrun : Out(1)                 strobe: a byte was lost because ``data`` was not taken
    """

    def __init__(self, divisor, *, src_loc_at=0):
        super().__init__({
            "rx": In(1, init=1),
            "data": Out(stream.Signature(8)),
            "error": Out(1),
            "overrun": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        D = self._divisor
        sync1 = Signal(init=1)
        line = Signal(init=1)
        m.d.sync += [sync1.eq(self.rx), line.eq(sync1)]
        timer = Signal(range(D))
        bit = Signal(range(9))
        shift = Signal(8)

        with m.If(self.data.valid & self.data.ready):
            m.d.sync += self.data.valid.eq(0)

        with m.FSM():
            with m.State("IDLE"):
                with m.If(~line):
                    m.d.sync += timer.eq(D // 2 - 1)
                    m.next = "START"
            with m.State("START"):
                with m.If(timer == 0):
                    with m.If(line):
                        m.next = "IDLE"                 # a glitch, not a start bit
                    with m.Else():
                        m.d.sync += [timer.eq(D - 1), bit.eq(0)]
                        m.next = "DATA"
                with m.Else():
                    m.d.sync += timer.eq(timer - 1)
            with m.State("DATA"):
                with m.If(timer == 0):
                    m.d.sync += [timer.eq(D - 1), shift.eq(Cat(shift[1:], line)),
                                 bit.eq(bit + 1)]
                    with m.If(bit == 7):
                        m.next = "STOP"
                with m.Else():
                    m.d.sync += timer.eq(timer - 1)
            with m.State("STOP"):
                with m.If(timer == 0):
                    with m.If(line):
                        m.d.sync += [self.data.payload.eq(shift), self.data.valid.eq(1)]
                        m.d.comb += self.overrun.eq(self.data.valid & ~self.data.ready)
                        m.next = "IDLE"
                    with m.Else():
                        m.d.comb += self.error.eq(1)
                        m.next = "BREAK"
                with m.Else():
                    m.d.sync += timer.eq(timer - 1)
            with m.State("BREAK"):
                # after a bad stop bit, the line back to idle before the next start bit: a
                # break (the line held low) is one error, not a byte made of its end
                with m.If(line):
                    m.next = "IDLE"
        return m


class UARTTx(_Serial):
    """8N1 transmitter.

    Members
    -------
    data : In(stream.Signature(8))   bytes to send
    tx : Out(1)                      the serial line (idle high)
    """

    def __init__(self, divisor, *, src_loc_at=0):
        super().__init__({
            "data": In(stream.Signature(8)),
            "tx": Out(1, init=1),
        })

    def elaborate(self, platform):
        m = Module()
        D = self._divisor
        timer = Signal(range(D))
        shift = Signal(10, init=0x3FF)
        bits = Signal(range(11))
        m.d.comb += self.tx.eq(shift[0])
        with m.If(bits == 0):
            m.d.comb += self.data.ready.eq(1)
            with m.If(self.data.valid):
                m.d.sync += [shift.eq(Cat(Const(0, 1), self.data.payload, Const(1, 1))),
                             bits.eq(10), timer.eq(D - 1)]
        with m.Elif(timer == 0):
            m.d.sync += [shift.eq(Cat(shift[1:], Const(1, 1))), bits.eq(bits - 1),
                         timer.eq(D - 1)]
        with m.Else():
            m.d.sync += timer.eq(timer - 1)
        return m
