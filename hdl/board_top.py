"""The top level of a board build: a PLL, a reset synchroniser and the serial machine.

``BoardTop(design, freq_hz, baud, pll, modules=1, resident=False)`` elaborates for an Amaranth platform (an
``amaranth-boards`` board: ``host.toolchain.board`` picks it): the board's clock
(``platform.default_clk``) feeds a PLL (``pll``: an ``Ecp5Pll`` or ``Ice40Pll`` worked out
for the target frequency, or None to run at the board clock), whose output clocks the
``sync`` domain; the domain's reset is held until the PLL locks and released through a
two-flip-flop synchroniser; the ``SerialTop`` (machine, link, UART at ``baud``) takes the
board's first UART, and its ``busy`` lights the first LED.  ``modules`` and ``resident``:
a module array of that many machines behind the link (``hdl.modules.ModuleArray``;
``resident``: with the resident brain, ``host.device.resident``'s ``serial:PORT``).
"""

from dataclasses import dataclass

from amaranth import *
from amaranth.lib import io
from amaranth.lib.cdc import ResetSynchronizer

from machine.checks import check_int
from machine.errors import ConfigError

from .serial_top import SerialTop

__all__ = ["BoardTop", "Ecp5Pll", "Ice40Pll"]


@dataclass(frozen=True)
class Ecp5Pll:
    """ECP5 EHXPLLL settings: ``out = in * fb_div / in_div``, VCO = out * op_div (400..800
    MHz), phase detector ``in / in_div`` at least 3.125 MHz."""
    in_hz: float
    in_div: int
    fb_div: int
    op_div: int

    @property
    def out_hz(self):
        return self.in_hz * self.fb_div / self.in_div

    @classmethod
    def for_freq(cls, in_hz, out_hz):
        best = None
        for in_div in range(1, 129):
            if in_hz / in_div < 3.125e6:
                break
            for fb_div in range(1, 81):
                out = in_hz * fb_div / in_div
                for op_div in range(1, 129):
                    vco = out * op_div
                    if 400e6 <= vco <= 800e6:
                        err = abs(out - out_hz)
                        if best is None or err < best[0]:
                            best = (err, cls(in_hz, in_div, fb_div, op_div))
                        break
        if best is None:
            raise ConfigError(f"no ECP5 PLL setting makes {out_hz / 1e6:g} MHz from "
                              f"{in_hz / 1e6:g} MHz")
        return best[1]

    def instance(self, clk_in, clk_out, locked):
        return Instance(
            "EHXPLLL",
            p_PLLRST_ENA="DISABLED", p_INTFB_WAKE="DISABLED", p_STDBY_ENABLE="DISABLED",
            p_DPHASE_SOURCE="DISABLED", p_OUTDIVIDER_MUXA="DIVA", p_OUTDIVIDER_MUXB="DIVB",
            p_OUTDIVIDER_MUXC="DIVC", p_OUTDIVIDER_MUXD="DIVD",
            p_CLKI_DIV=self.in_div, p_CLKOP_ENABLE="ENABLED", p_CLKOP_DIV=self.op_div,
            p_CLKOP_CPHASE=self.op_div - 1, p_CLKOP_FPHASE=0,
            p_FEEDBK_PATH="CLKOP", p_CLKFB_DIV=self.fb_div,
            i_CLKI=clk_in, i_CLKFB=clk_out, i_RST=0, i_STDBY=0, i_PHASESEL0=0, i_PHASESEL1=0,
            i_PHASEDIR=1, i_PHASESTEP=1, i_PHASELOADREG=1, i_PLLWAKESYNC=0, i_ENCLKOP=0,
            o_CLKOP=clk_out, o_LOCK=locked,
            a_FREQUENCY_PIN_CLKI=f"{self.in_hz / 1e6:g}",
            a_FREQUENCY_PIN_CLKOP=f"{self.out_hz / 1e6:g}",
            a_ICP_CURRENT="12", a_LPF_RESISTOR="8", a_MFG_ENABLE_FILTEROPAMP="1",
            a_MFG_GMCREF_SEL="2")


@dataclass(frozen=True)
class Ice40Pll:
    """iCE40 PLL settings (as icepll works them out): ``out = in * (divf + 1) /
    ((divr + 1) * 2**divq)``, phase detector 10..133 MHz, VCO 533..1066 MHz.

    ``pad``: the board's clock pin is a PLL's own pad, and the PLL takes it directly
    (``SB_PLL40_PAD``, e.g. the iCEBreaker); else the clock comes in through an input
    buffer to ``SB_PLL40_CORE`` (the iCE40-HX8K Breakout's 12 MHz pin, J3, is no PLL pad).
    """
    in_hz: float
    divr: int
    divf: int
    divq: int
    pad: bool = True

    @property
    def out_hz(self):
        return self.in_hz * (self.divf + 1) / ((self.divr + 1) * 2 ** self.divq)

    @property
    def filter_range(self):
        pfd = self.in_hz / (self.divr + 1)
        for k, limit in enumerate((17e6, 26e6, 44e6, 66e6, 101e6)):
            if pfd < limit:
                return k + 1
        return 6

    @classmethod
    def for_freq(cls, in_hz, out_hz, pad=True):
        best = None
        for divr in range(16):
            pfd = in_hz / (divr + 1)
            if not 10e6 <= pfd <= 133e6:
                continue
            for divf in range(128):
                vco = pfd * (divf + 1)
                if not 533e6 <= vco <= 1066e6:
                    continue
                for divq in range(1, 7):
                    out = vco / 2 ** divq
                    err = abs(out - out_hz)
                    if best is None or err < best[0]:
                        best = (err, cls(in_hz, divr, divf, divq, bool(pad)))
        if best is None:
            raise ConfigError(f"no iCE40 PLL setting makes {out_hz / 1e6:g} MHz from "
                              f"{in_hz / 1e6:g} MHz")
        return best[1]

    def instance(self, clk_in, clk_out, locked):
        """The PLL: ``clk_in`` is the clock pad itself (``pad``) or a buffered clock."""
        params = dict(p_FEEDBACK_PATH="SIMPLE", p_DIVR=self.divr, p_DIVF=self.divf,
                      p_DIVQ=self.divq, p_FILTER_RANGE=self.filter_range, i_RESETB=1,
                      i_BYPASS=0, o_PLLOUTGLOBAL=clk_out, o_LOCK=locked)
        if self.pad:
            return Instance("SB_PLL40_PAD", io_PACKAGEPIN=clk_in, **params)
        return Instance("SB_PLL40_CORE", i_REFERENCECLK=clk_in, **params)


class BoardTop(Elaboratable):
    """See the module docstring."""

    def __new__(cls, design, freq_hz, baud, pll=None, modules=1, resident=False):
        # checked before the object exists (no Elaboratable left unused by a refusal)
        baud = check_int(baud, "baud", 300, 50_000_000)
        divisor = int(round(freq_hz / baud))
        if divisor < 4:
            raise ConfigError(f"baud {baud} is too fast for a {freq_hz / 1e6:g} MHz clock "
                              f"(at least 4 clock cycles per bit)")
        serial = SerialTop(design, divisor, modules=modules, resident=resident)
        self = super().__new__(cls)
        self._serial, self._baud, self._divisor = serial, baud, divisor
        return self

    def __init__(self, design, freq_hz, baud, pll=None, modules=1, resident=False):
        self.freq_hz, self.pll = freq_hz, pll

    serial = property(lambda self: self._serial)
    baud = property(lambda self: self._baud)
    divisor = property(lambda self: self._divisor)

    def elaborate(self, platform):
        m = Module()
        m.domains.sync = cd = ClockDomain("sync")
        def buffer(direction, port, name):
            m.submodules[name] = buf = io.Buffer(direction, port)
            return buf

        clk_port = platform.request(platform.default_clk, dir="-")
        if self.pll is None:
            m.d.comb += cd.clk.eq(buffer("i", clk_port, "clk_buf").i)
            locked = Const(1)
        else:
            if getattr(self.pll, "pad", False):
                clk_in = clk_port.io
            else:
                clk_in = buffer("i", clk_port, "clk_buf").i
            locked = Signal()
            m.submodules.pll = self.pll.instance(clk_in, cd.clk, locked)
            platform.add_clock_constraint(cd.clk, self.pll.out_hz)
        m.submodules.reset_sync = ResetSynchronizer(~locked, domain="sync")
        m.submodules.serial = top = self.serial
        uart = platform.request("uart", 0, dir="-")
        m.d.comb += [top.rx.eq(buffer("i", uart.rx, "uart_rx_buf").i),
                     buffer("o", uart.tx, "uart_tx_buf").o.eq(top.tx)]
        try:
            led = platform.request("led", 0, dir="-")
        except Exception:                       # a board without LEDs
            led = None
        if led is not None:
            m.d.comb += buffer("o", led, "led_buf").o.eq(top.busy)
        return m
