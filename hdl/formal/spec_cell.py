"""The CoDi cell rule transcribed from ``shared/spec/codi-model.md``, as combinational logic.

``SpecCell(preset, drive_bits)`` is the reference side of the cell proof
(``hdl.formal.miters.CellMiter``): it is written from the spec's sentences, one after the
other, and on purpose shares nothing with the gateware cell (``hdl.cell``): no layouts, no
helpers, no cut points, and arithmetic in ``WIDE`` bits so that no sum can wrap.  It
takes the cell and its six neighbours field by field (``nbr_type[d]`` is the type of
``nbr(c, d)``) and gives each result field by field.  Only the preset's numbers come from
``machine.presets`` (the contract every model reads).

The rule is defined on every bit pattern of the inputs, as the golden model and the
gateware are: a gate of 6 or 7 names no direction (no axon direction, no parent), and
every 2-bit sig (-2..1) enters the sums as its value, and an axon copies its parent's
value clamped to -1..1 (``docs/model.md``: a -2 only a written state holds becomes -1);
the spec's rules are sums, except codi-1bit's dendrite, "OR of inputs", which the spec
defines on its signal values 0 and 1 only.  There it is the OR; on any other input values it
is ``docs/model.md``'s one dendrite rule for both presets, the clamp of the sum to -1..1
(which on 0/1 inputs is the OR).
"""

from amaranth import *

from machine.phenotype import AXON, BLANK, DENDRITE, NEURON
from machine.presets import get_preset

__all__ = ["SpecCell", "WIDE"]

#: width of every intermediate number (a sum of six 2-bit values, plus acc and drive, fits)
WIDE = 10


def opp(d):
    """The opposite direction: ``opp(d) = d ^ 1``."""
    return d ^ 1


def _clamp(v):
    """``clamp(v, -1, +1)``."""
    return Mux(v > 1, 1, Mux(v < -1, -1, v))


class SpecCell(Elaboratable):
    """Both phases of the rule for one cell, from the spec.

    Inputs: ``type, gate, sig, acc`` (the cell), ``sign`` (its chromosome sign mask S),
    ``nbr_type[d], nbr_gate[d], nbr_sig[d], nbr_grow[d]`` (``nbr(c, d)``'s state and growth
    mask G; blank outside a closed boundary), ``tick_a``, ``tick_d`` (whether A / D growth
    signals are emitted on this tick), ``drive`` (the external input).

    Outputs: ``grown_type, grown_gate, grown`` (the growth tick: the new type and gate,
    and whether the cell changed), ``new_sig, new_acc, fired`` (the signaling step) and
    ``s`` (a neuron's weighted input sum, the drive excluded).
    """

    def __init__(self, preset="cho-song", drive_bits=4):
        self.preset = get_preset(preset)
        p = self.preset
        self.type = Signal(2)
        self.gate = Signal(3)
        self.sig = Signal(signed(2))
        self.acc = Signal(signed(p.acc_bits))
        self.sign = Signal(6)
        self.nbr_type = [Signal(2, name=f"nbr{d}_type") for d in range(6)]
        self.nbr_gate = [Signal(3, name=f"nbr{d}_gate") for d in range(6)]
        self.nbr_sig = [Signal(signed(2), name=f"nbr{d}_sig") for d in range(6)]
        self.nbr_grow = [Signal(6, name=f"nbr{d}_grow") for d in range(6)]
        self.tick_a = Signal()
        self.tick_d = Signal()
        self.drive = Signal(drive_bits)

        self.grown_type = Signal(2)
        self.grown_gate = Signal(3)
        self.grown = Signal()
        self.new_sig = Signal(signed(2))
        self.new_acc = Signal(signed(p.acc_bits))
        self.fired = Signal()
        self.s = Signal(signed(WIDE))

    def axon_directions(self, gate, d):
        """Whether ``d`` is an axon direction of a neuron with this gate: g, and in
        cho-song also opp(g)."""
        if self.preset.dual_axon:
            return (d == gate) | (d == (gate ^ 1))
        return d == gate

    # --- growth phase ------------------------------------------------------------------
    def growth_signal(self, k, toward):
        """What neighbour ``k`` emits toward direction ``toward`` on this tick: ``(A, D)``.

        Neuron: A toward its axon directions, D toward its dendrite directions; axon: A
        toward every d whose G bit is set; dendrite: D likewise; blank: nothing.  A only on
        axon ticks, D only on dendrite ticks."""
        t, g, grow = self.nbr_type[k], self.nbr_gate[k], self.nbr_grow[k]
        axon_dir = self.axon_directions(g, toward)
        a = ((t == NEURON) & axon_dir) | ((t == AXON) & grow.bit_select(toward, 1))
        n = ((t == NEURON) & ~axon_dir) | ((t == DENDRITE) & grow.bit_select(toward, 1))
        return a & self.tick_a, n & self.tick_d

    def growth(self, m):
        a_from, n_from = [], []
        for d in range(6):                       # nbr(c, d) emitting toward opp(d)
            a, n = self.growth_signal(d, opp(d))
            a_from.append(a)
            n_from.append(n)
        a_count = sum(Value.cast(a).as_unsigned() for a in a_from)
        n_count = sum(Value.cast(n).as_unsigned() for n in n_from)
        blank = self.type == BLANK
        to_axon = blank & (a_count == 1)
        to_dendrite = blank & (a_count == 0) & (n_count == 1)
        m.d.comb += [self.grown_type.eq(self.type), self.grown_gate.eq(self.gate)]
        with m.If(to_axon):
            m.d.comb += self.grown_type.eq(AXON)
            for d in range(6):
                with m.If(a_from[d]):
                    m.d.comb += self.grown_gate.eq(d)
        with m.Elif(to_dendrite):
            m.d.comb += self.grown_type.eq(DENDRITE)
            for d in range(6):
                with m.If(n_from[d]):
                    m.d.comb += self.grown_gate.eq(d)
        m.d.comb += self.grown.eq(to_axon | to_dendrite)

    # --- signaling phase ---------------------------------------------------------------
    def emission(self, k, toward):
        """What neighbour ``k`` emitted toward ``toward`` at the end of the previous step.

        Blank: 0; axon: its sig toward all six directions; dendrite: its sig toward its
        gate only; neuron: if it fired (its sig is 1), the preset's fire values toward its
        axon directions (cho-song: +1 into the g axon, -1 into the opp(g) axon;
        codi-1bit: 1 into the g axon), else 0."""
        t, g, sig = self.nbr_type[k], self.nbr_gate[k], self.nbr_sig[k]
        fired = (t == NEURON) & (sig == 1)
        value = Signal(signed(WIDE), name=f"emit{k}")
        m = self._m
        with m.If((t == AXON) | ((t == DENDRITE) & (g == toward))):
            m.d.comb += value.eq(sig)
        with m.Elif(fired & (g == toward)):
            m.d.comb += value.eq(1)
        with m.Elif(fired & (g == opp(toward)) & self.preset.dual_axon):
            m.d.comb += value.eq(-1)
        with m.Else():
            m.d.comb += value.eq(0)
        return value

    def dendrite(self, inputs):
        """The preset's dendrite function of the inputs from d != gate: cho-song
        ``clamp(sum, -1, +1)``; codi-1bit the OR of its 0/1 inputs (and, where an input is
        neither, the clamp of the sum: see the module)."""
        others = [Mux(self.gate == d, 0, inputs[d]) for d in range(6)]
        clamp = _clamp(sum(others))
        if self.preset.dual_axon:
            return clamp
        binary = Cat(*((v == 0) | (v == 1) for v in others)).all()
        return Mux(binary, Cat(*(v != 0 for v in others)).any(), clamp)

    def signaling(self, m):
        p = self.preset
        self._m = m
        inputs = [self.emission(d, opp(d)) for d in range(6)]    # in[d]
        # a neuron: s = sum of weight(d) * in[d] over its dendrite directions
        terms = []
        for d in range(6):
            weight = Mux(self.sign[d], 1, -1) if p.sign_mask else 1
            terms.append(Mux(self.axon_directions(self.gate, d), 0, weight * inputs[d]))
        m.d.comb += self.s.eq(sum(terms))
        total = Signal(signed(WIDE))
        m.d.comb += total.eq(self.acc + self.s + self.drive)
        acc = Signal(signed(WIDE))                        # sat5(acc + s + drive)
        m.d.comb += acc.eq(Mux(total > p.acc_max, p.acc_max, Mux(total < p.acc_min, p.acc_min, total)))
        fires = acc > p.threshold
        m.d.comb += [self.new_sig.eq(0), self.new_acc.eq(0), self.fired.eq(0)]
        with m.Switch(self.type):
            with m.Case(AXON):                            # copies its parent
                for d in range(6):
                    with m.If(self.gate == d):
                        m.d.comb += self.new_sig.eq(_clamp(inputs[d]))
            with m.Case(DENDRITE):
                m.d.comb += self.new_sig.eq(self.dendrite(inputs))
            with m.Case(NEURON):
                with m.If(fires):
                    m.d.comb += [self.new_sig.eq(1), self.fired.eq(1)]      # acc' = 0
                with m.Elif(acc < p.reset_below):
                    pass                                                  # acc' = 0
                with m.Else():
                    m.d.comb += self.new_acc.eq(acc)
            with m.Case(BLANK):
                pass                                      # stays 0

    def elaborate(self, platform):
        m = Module()
        self.growth(m)
        self.signaling(m)
        return m
