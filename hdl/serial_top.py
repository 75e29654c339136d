"""The machine on a serial line: ``SerialTop(design, divisor)``.

A ``Machine`` (or, with ``modules`` above 1 or ``resident``, a ``ModuleArray`` of that many
machines, ``resident``: with the resident brain of ``hdl.resident``; the same ports) behind
a ``SerialLink`` (CRC-checked frames, ``machine.serial_format``) and a
UART (``hdl.uart``, 8N1, ``divisor`` clock cycles per bit): the top level of a board build
(``host.toolchain.board``) and of the Verilated serial device's tests.  Ports: ``rx``
(from the host), ``tx`` (to the host), ``busy`` (a command is running, e.g. for a LED) and
``bad_frames`` (host frames refused so far).
"""

from amaranth import *
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out, connect

from machine.checks import check_int

from machine import serial_format as fmt
from machine.protocol import check_modules
from .link import SerialLink
from .machine import Machine
from .uart import UARTRx, UARTTx, check_divisor

__all__ = ["SerialTop"]


class SerialTop(wiring.Component):
    """Machine + serial link + UART.

    Parameters
    ----------
    design : ``machine.Design``
    divisor : clock cycles per UART bit (clock frequency / baud rate), at least 4
    frame_words : words per link frame at most (``machine.serial_format.FRAME_WORDS``)
    timeout_bits : a host frame whose next byte comes more than this many bit times
                   (``timeout_bits * divisor`` cycles, ``SerialLink``'s ``timeout``) after
                   the one before is refused
    modules, resident : a module array behind the link (``hdl.modules.ModuleArray``)
    """

    def __new__(cls, design, divisor, frame_words=fmt.FRAME_WORDS,
                timeout_bits=fmt.TIMEOUT_BITS, modules=1, resident=False, *, src_loc_at=0):
        divisor = check_divisor(divisor)
        frame_words = check_int(frame_words, "frame_words", 1, 255)
        timeout_bits = check_int(timeout_bits, "timeout_bits", 20, 1 << 20)
        if check_modules(modules) == 1 and resident is False:
            machine = Machine(design)                 # refuses a bad design first
        else:
            from .modules import ModuleArray
            machine = ModuleArray(design, modules, resident=resident)
        self = super().__new__(cls, src_loc_at=src_loc_at + 1)
        self._machine = machine
        self._divisor, self._frame_words, self._timeout_bits = divisor, frame_words, timeout_bits
        return self

    def __init__(self, design, divisor, frame_words=fmt.FRAME_WORDS,
                 timeout_bits=fmt.TIMEOUT_BITS, modules=1, resident=False, *, src_loc_at=0):
        super().__init__({
            "rx": In(1, init=1),
            "tx": Out(1, init=1),
            "busy": Out(1),
            "bad_frames": Out(16),
        })

    machine = property(lambda self: self._machine)
    #: machines behind the link, and whether they hold a resident brain
    modules = property(lambda self: getattr(self._machine, "modules", 1))
    resident = property(lambda self: getattr(self._machine, "resident", False))
    design = property(lambda self: self._machine.design)
    divisor = property(lambda self: self._divisor)
    frame_words = property(lambda self: self._frame_words)
    timeout_bits = property(lambda self: self._timeout_bits)

    def elaborate(self, platform):
        m = Module()
        D = self._divisor
        m.submodules.machine = mach = self._machine
        m.submodules.link = link = SerialLink(self._frame_words, self._timeout_bits * D)
        m.submodules.uart_rx = urx = UARTRx(D)
        m.submodules.uart_tx = utx = UARTTx(D)
        connect(m, urx.data, link.rx)
        connect(m, link.tx, utx.data)
        connect(m, link.cmd, mach.cmd)
        connect(m, mach.rsp, link.rsp)
        m.d.comb += [
            urx.rx.eq(self.rx),
            self.tx.eq(utx.tx),
            self.busy.eq(mach.busy),
            self.bad_frames.eq(link.bad_frames),
        ]
        return m
