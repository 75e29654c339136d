"""The CoDi cell rule as one combinational Amaranth component.

``Cell(preset, drive_bits)`` computes, for one cell, both phases of the rule of
``shared/spec/codi-model.md`` from the cell's own state, its chromosome sign mask and the
previous-step state of its six neighbours (a neighbour outside a closed boundary is
presented as a blank cell, all zero):

- ``grow_next`` / ``changed``: the cell after one growth tick (``tick_a`` / ``tick_d``
  say whether axon- and dendrite-growth signals are emitted on this tick), equal to
  ``emulator.local_rule.growth_update`` (type and gate; acc and sig pass through);
- ``signal_next``: the cell after one signaling step with external input ``drive``, equal
  to ``emulator.local_rule.signal_update`` (acc and sig; type and gate pass through);
- ``next``: one of the two, selected by ``signal``.

The preset's numbers (dual axon, sign masks, threshold, reset, accumulator width) are
elaboration parameters of this one implementation, not separate code paths.  The
neighbours' emissions (what ``nbr(c, d)`` sends toward ``opp(d)``) are computed inside
the cell from the neighbour's type, gate, sig and growth mask, so a sweep only has to
carry raw neighbour state.
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from machine.checks import check_int
from machine.phenotype import BLANK, NEURON, AXON, DENDRITE
from machine.presets import get_preset

__all__ = ["state_layout", "NEIGHBOUR_LAYOUT", "Cell", "check_drive_bits"]


def state_layout(acc_bits=5):
    """The packed phenotype word: bits 0..1 type, 2..4 gate, 5..6 sig, 7.. acc.

    Identical to ``machine.phenotype.pack_words``: a memory row of this layout is a
    ``Phenotype.words()`` value.
    """
    return data.StructLayout({
        "type": unsigned(2),
        "gate": unsigned(3),
        "sig":  signed(2),
        "acc":  signed(acc_bits),
    })


#: what a cell needs to know of a neighbour: its state (less acc) and its growth mask
NEIGHBOUR_LAYOUT = data.StructLayout({
    "type": unsigned(2),
    "gate": unsigned(3),
    "sig":  signed(2),
    "grow": unsigned(6),
})


def check_drive_bits(drive_bits):
    return check_int(drive_bits, "drive_bits", 1, 7)


def _onehot(v):
    """1 if exactly one bit of ``v`` is set."""
    return (v != 0) & ((v & (v - 1))[:len(v)] == 0)


def _encode(v):
    """Index of the set bit of a one-hot ``v`` (0 when none is set)."""
    out = Const(0, 3)
    for i in range(1, len(v)):
        out = out | Mux(v[i], i, 0)
    return out


class Cell(wiring.Component):
    """One CoDi cell update, both phases (combinational).

    Parameters
    ----------
    preset : ``machine.Preset`` or preset name
    drive_bits : width of the external drive input (``MachineConfig.drive_bits``)

    Members
    -------
    own : In(state_layout)            the cell's own previous state
    sign : In(6)                      the cell's chromosome sign mask (codi-1bit)
    nbr : In(ArrayLayout(NEIGHBOUR_LAYOUT, 6))   nbr(c, d) for d = 0..5, blank outside
    tick_a, tick_d : In(1)            growth signals of this tick (growth schedule)
    drive : In(drive_bits)            external input (only a neuron uses it)
    signal : In(1)                    0: ``next`` is the growth result, 1: the signaling result
    grow_next, signal_next, next : Out(state_layout)
    changed : Out(1)                  growth: the cell's type changed (blank grew)
    """

    def __new__(cls, preset="cho-song", drive_bits=4, *, src_loc_at=0):
        # checked before the object exists, so that a refused Cell is no Elaboratable that
        # Amaranth would later report as never elaborated
        preset, drive_bits = get_preset(preset), check_drive_bits(drive_bits)
        self = super().__new__(cls, src_loc_at=src_loc_at + 1)
        self._preset, self._drive_bits = preset, drive_bits
        return self

    def __init__(self, preset="cho-song", drive_bits=4, *, src_loc_at=0):
        layout = state_layout(self._preset.acc_bits)
        super().__init__({
            "own": In(layout),
            "sign": In(6),
            "nbr": In(data.ArrayLayout(NEIGHBOUR_LAYOUT, 6)),
            "tick_a": In(1),
            "tick_d": In(1),
            "drive": In(self._drive_bits),
            "signal": In(1),
            "grow_next": Out(layout),
            "signal_next": Out(layout),
            "next": Out(layout),
            "changed": Out(1),
        })

    preset = property(lambda self: self._preset)
    drive_bits = property(lambda self: self._drive_bits)

    def elaborate(self, platform):
        # The rule is split into three small combinational blocks (what the neighbours send,
        # the growth update, the signaling update); each is written as expressions rather
        # than chains of named signals, which keeps the Amaranth simulator fast.
        m = Module()
        m.submodules.receive = rx = _Receive(self)
        m.submodules.grow = _GrowthRule(self, rx)
        m.submodules.accumulate = acc = _Accumulate(self, rx)
        m.submodules.step = _SignalRule(self, rx, acc)
        m.d.comb += self.next.eq(Mux(self.signal, self.signal_next, self.grow_next))
        return m


class _Receive(Elaboratable):
    """What the six neighbours send: growth signals ``a_in``/``d_in`` and signals ``inp``.

    ``a_in[d]`` / ``d_in[d]``: ``nbr(c, d)`` emits an axon / dendrite growth signal toward
    ``opp(d)`` on this tick; ``inp[d]``: the value ``nbr(c, d)`` emitted toward ``opp(d)``
    at the end of the previous signaling step.
    """

    def __init__(self, cell):
        self.cell = cell
        self.a_in = Signal(6)
        self.d_in = Signal(6)
        self.inp = Signal(data.ArrayLayout(signed(2), 6))

    def elaborate(self, platform):
        m = Module()
        c = self.cell
        p = c.preset
        a_bits, d_bits = [], []
        for d in range(6):
            e = d ^ 1
            n = c.nbr[d]
            n_axon_e = n.gate == e
            if p.dual_axon:
                n_axon_e = n_axon_e | (n.gate == (e ^ 1))
            is_neuron = n.type == NEURON
            a_bits.append((is_neuron & n_axon_e) | ((n.type == AXON) & n.grow[e]))
            d_bits.append((is_neuron & ~n_axon_e) | ((n.type == DENDRITE) & n.grow[e]))
            fired = is_neuron & (n.sig == 1)
            with m.If((n.type == AXON) | ((n.type == DENDRITE) & (n.gate == e))):
                m.d.comb += self.inp[d].eq(n.sig)
            with m.Elif(fired & (n.gate == e)):
                m.d.comb += self.inp[d].eq(1)
            if p.dual_axon:
                with m.Elif(fired & (n.gate == (e ^ 1))):
                    m.d.comb += self.inp[d].eq(-1)
        m.d.comb += [
            self.a_in.eq(Cat(*a_bits) & c.tick_a.replicate(6)),
            self.d_in.eq(Cat(*d_bits) & c.tick_d.replicate(6)),
        ]
        return m


def _count(v):
    return sum(v[i] for i in range(len(v)))


class _GrowthRule(Elaboratable):
    """A blank cell with exactly one A becomes an axon; with no A and one D, a dendrite."""

    def __init__(self, cell, rx):
        self.cell, self.rx = cell, rx

    def elaborate(self, platform):
        m = Module()
        c, a_in, d_in = self.cell, self.rx.a_in, self.rx.d_in
        own, out = c.own, c.grow_next
        blank = own.type == BLANK
        to_axon = blank & (_count(a_in) == 1)
        to_dend = blank & (a_in == 0) & (_count(d_in) == 1)
        m.d.comb += [out.acc.eq(own.acc), out.sig.eq(own.sig)]
        with m.If(to_axon):
            m.d.comb += [out.type.eq(AXON), out.gate.eq(_encode(a_in)), c.changed.eq(1)]
        with m.Elif(to_dend):
            m.d.comb += [out.type.eq(DENDRITE), out.gate.eq(_encode(d_in)), c.changed.eq(1)]
        with m.Else():
            m.d.comb += [out.type.eq(own.type), out.gate.eq(own.gate)]
        return m


class _Accumulate(Elaboratable):
    """Neuron: ``acc_sat = sat(acc + sum of weighted dendrite inputs + drive)``."""

    def __init__(self, cell, rx):
        self.cell, self.rx = cell, rx
        self.acc_sat = Signal(signed(cell.preset.acc_bits))

    def elaborate(self, platform):
        m = Module()
        c, inp = self.cell, self.rx.inp
        p = c.preset
        g = c.own.gate
        terms = []
        for d in range(6):
            is_axon_dir = g == d
            if p.dual_axon:
                is_axon_dir = is_axon_dir | (g == (d ^ 1))
            w = Mux(c.sign[d], inp[d], -inp[d]) if p.sign_mask else inp[d]
            terms.append(Mux(is_axon_dir, 0, w))
        raw = (c.own.acc + sum(terms) + c.drive)
        with m.If(raw > p.acc_max):
            m.d.comb += self.acc_sat.eq(p.acc_max)
        with m.Elif(raw < p.acc_min):
            m.d.comb += self.acc_sat.eq(p.acc_min)
        with m.Else():
            m.d.comb += self.acc_sat.eq(raw)
        return m


class _SignalRule(Elaboratable):
    """The new sig and acc of each type after one signaling step."""

    def __init__(self, cell, rx, acc):
        self.cell, self.rx, self.acc = cell, rx, acc

    def elaborate(self, platform):
        m = Module()
        c, inp, acc_sat = self.cell, self.rx.inp, self.acc.acc_sat
        p = c.preset
        own, out = c.own, c.signal_next
        g = own.gate
        m.d.comb += [out.type.eq(own.type), out.gate.eq(own.gate)]
        with m.Switch(own.type):
            with m.Case(NEURON):
                # fire when acc' > threshold (acc' := 0); reset when acc' < reset_below
                with m.If(acc_sat > p.threshold):
                    m.d.comb += out.sig.eq(1)
                with m.Elif(acc_sat >= p.reset_below):
                    m.d.comb += out.acc.eq(acc_sat)
            with m.Case(AXON):
                # copies its parent
                with m.Switch(g):
                    for d in range(6):
                        with m.Case(d):
                            m.d.comb += out.sig.eq(inp[d])
            with m.Case(DENDRITE):
                # clamp(sum of the inputs from d != gate, -1, 1)
                total = sum(Mux(g == d, 0, inp[d]) for d in range(6))
                with m.If(total > 0):
                    m.d.comb += out.sig.eq(1)
                with m.Elif(total < 0):
                    m.d.comb += out.sig.eq(-1)
        return m
