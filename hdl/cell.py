"""The CoDi cell rule as one pipelined Amaranth component.

``Cell(preset, drive_bits, stages)`` computes, for one cell, both phases of the rule of
``shared/spec/codi-model.md`` from the cell's own state, its chromosome sign mask and the
previous-step state of its six neighbours (a neighbour outside a closed boundary is
presented as a blank cell, all zero):

- ``grow_next`` / ``changed``: the cell after one growth tick (``tick_a`` / ``tick_d``
  say whether axon- and dendrite-growth signals are emitted on this tick), equal to
  ``emulator.local_rule.growth_update`` (type and gate; acc and sig pass through);
- ``signal_next``: the cell after one signaling step with external input ``drive``, equal
  to ``emulator.local_rule.signal_update`` (acc and sig; type and gate pass through);
- ``next``: one of the two, selected by ``signal``;
- ``inp_sum``: the weighted input sum ``s = sum_d w(d) * in[d]`` over the dendrite
  directions (the axon direction(s) excluded, the drive excluded) that a neuron integrates
  in the signaling step, aligned with ``next`` (what a channel counts of a neuron under
  ``neuron_activity = "input"``; meaningful only for a neuron, unused otherwise).

The preset's numbers (dual axon, sign masks, threshold, reset, accumulator width) are
elaboration parameters of this one implementation, not separate code paths.

``stages`` is the number of pipeline register ranks inside the rule (``latency = stages``
cycles from the inputs to the outputs; 0 is combinational).  The ranks sit at fixed cut
points (``CUTS``): after what the neighbours send and the neuron's weighted terms (1
stage; the inputs then need no registers of their own, so a lane registers 42 bits of
what its neighbours send rather than their 78 bits of state), also after the sums, the
growth update and ``acc + drive`` (2), also after the accumulator's raw sum (3).  A
``valid`` bit travels through the same registers as the data and gates ``changed``.  The
neighbours' emissions (what ``nbr(c, d)`` sends toward ``opp(d)``) are computed inside
the cell from the neighbour's type, gate, sig and growth mask, so a sweep only has to
carry raw neighbour state.
"""

from types import SimpleNamespace

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from machine.checks import check_int
from machine.design import MAX_RULE_STAGES
from machine.phenotype import BLANK, NEURON, AXON, DENDRITE
from machine.presets import get_preset

__all__ = ["state_layout", "NEIGHBOUR_LAYOUT", "Cell", "check_drive_bits", "CUTS", "MAX_STAGES", "tree_sum",
           "INP_SUM_BITS"]

#: where the pipeline registers of a ``stages``-stage rule sit
CUTS = {
    0: frozenset(),
    1: frozenset({"rx"}),
    2: frozenset({"rx", "sum"}),
    3: frozenset({"rx", "sum", "acc"}),
}
MAX_STAGES = MAX_RULE_STAGES
assert set(CUTS) == set(range(MAX_STAGES + 1))
#: width of the signed ``inp_sum`` output: six terms of -2..2 (a 2-bit sig is -2..1)
INP_SUM_BITS = 5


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
    return Cat(*(v == (1 << i) for i in range(len(v)))).any()


def tree_sum(values):
    """Sum of ``values`` as a balanced adder tree (not a chain: fewer logic levels)."""
    values = list(values)
    if not values:
        return Const(0, signed(2))
    while len(values) > 1:
        values = [values[i] + values[i + 1] if i + 1 < len(values) else values[i]
                  for i in range(0, len(values), 2)]
    return values[0]


def _encode(v):
    """Index of the set bit of a one-hot ``v`` (0 when none is set)."""
    out = Const(0, 3)
    for i in range(1, len(v)):
        out = out | Mux(v[i], i, 0)
    return out


class Cell(wiring.Component):
    """One CoDi cell update, both phases, over ``stages`` register ranks.

    Parameters
    ----------
    preset : ``machine.Preset`` or preset name
    drive_bits : width of the external drive input (``MachineConfig.drive_bits``)
    stages : pipeline register ranks, 0 (combinational) .. ``MAX_STAGES``; ``latency = stages``

    Members
    -------
    valid : In(1)                     the inputs hold a cell of the pass
    own : In(state_layout)            the cell's own previous state
    sign : In(6)                      the cell's chromosome sign mask (codi-1bit)
    nbr : In(ArrayLayout(NEIGHBOUR_LAYOUT, 6))   nbr(c, d) for d = 0..5, blank outside
    tick_a, tick_d : In(1)            growth signals of this tick (growth schedule)
    drive : In(drive_bits)            external input (only a neuron uses it)
    signal : In(1)                    0: ``next`` is the growth result, 1: the signaling result
    out_valid : Out(1)                ``valid``, ``latency`` cycles later (with the outputs)
    grow_next, signal_next, next : Out(state_layout)
    changed : Out(1)                  growth: the cell's type changed (blank grew); only
                                      while ``out_valid``
    inp_sum : Out(signed(INP_SUM_BITS))   the neuron's weighted input sum of the signaling
                                      step (drive excluded), with ``next``
    """

    def __new__(cls, preset="cho-song", drive_bits=4, stages=0, *, src_loc_at=0):
        # checked before the object exists, so that a refused Cell is no Elaboratable that
        # Amaranth would later report as never elaborated
        preset, drive_bits = get_preset(preset), check_drive_bits(drive_bits)
        stages = check_int(stages, "stages", 0, MAX_STAGES)
        self = super().__new__(cls, src_loc_at=src_loc_at + 1)
        self._preset, self._drive_bits, self._stages = preset, drive_bits, stages
        return self

    def __init__(self, preset="cho-song", drive_bits=4, stages=0, *, src_loc_at=0):
        layout = state_layout(self._preset.acc_bits)
        super().__init__({
            "valid": In(1),
            "own": In(layout),
            "sign": In(6),
            "nbr": In(data.ArrayLayout(NEIGHBOUR_LAYOUT, 6)),
            "tick_a": In(1),
            "tick_d": In(1),
            "drive": In(self._drive_bits),
            "signal": In(1),
            "out_valid": Out(1),
            "grow_next": Out(layout),
            "signal_next": Out(layout),
            "next": Out(layout),
            "changed": Out(1),
            "inp_sum": Out(signed(INP_SUM_BITS)),
        })

    preset = property(lambda self: self._preset)
    drive_bits = property(lambda self: self._drive_bits)
    stages = property(lambda self: self._stages)
    latency = property(lambda self: self._stages)
    _layout = property(lambda self: state_layout(self._preset.acc_bits))
    #: width of ``acc + drive``
    _acc_drive_bits = property(lambda self: max(self._preset.acc_bits, self._drive_bits + 1) + 1)

    def elaborate(self, platform):
        # Four small blocks written as expressions (what the neighbours send, the weighted
        # sums and the growth update, the accumulator, the output selection), which keeps
        # Amaranth's simulator fast; between them the cut points of CUTS[stages].  No block
        # goes through a signal of its own: a value is a signal only where it is a pipeline
        # register or an output.  (The simulator runs a module's combinational logic as one
        # function, again in every delta cycle in which one of the signals it reads
        # changes, so a signal that the same logic both drives and reads makes it run twice;
        # and what is registered at a cut is computed by the clock edge itself, once.)
        m = Module()
        cut = _Cuts(m, CUTS[self._stages])
        x = self._rx_stage(cut)
        x = self._sum_stage(cut, x)
        x = self._acc_stage(cut, x)
        self._outputs(m, x)
        return m

    def _rx_stage(self, cut):
        """What the neighbours send and the neuron's weighted terms, through the ``rx`` cut."""
        p = self._preset
        sign = self.sign
        a_in, d_in, inp = self._receive()
        g = self.own.gate
        terms = []
        for d in range(6):
            is_axon_dir = g == d
            if p.dual_axon:
                is_axon_dir = is_axon_dir | (g == (d ^ 1))
            w = Mux(sign[d], inp[d], -inp[d]) if p.sign_mask else inp[d]
            terms.append(Mux(is_axon_dir, 0, w))
        return SimpleNamespace(
            valid=cut.valid("rx", self.valid),
            own=cut.reg("rx", self.own, self._layout),
            drive=cut.reg("rx", self.drive, self._drive_bits),
            signal=cut.reg("rx", self.signal, 1),
            a_in=cut.reg("rx", a_in, 6),
            d_in=cut.reg("rx", d_in, 6),
            inp=cut.each("rx", inp, signed(2)),
            terms=cut.each("rx", terms, signed(3)),
        )

    def _sum_stage(self, cut, x):
        """The sums, the growth update and the axon's and dendrite's new sig, through the
        ``sum`` cut."""
        own, inp, a_in, d_in = x.own, x.inp, x.a_in, x.d_in
        g = own.gate
        s_neuron = tree_sum(x.terms)
        acc_drive = own.acc + x.drive
        # dendrite: clamp(sum of the inputs from d != gate, -1, 1)
        total = tree_sum(Mux(g == d, 0, inp[d]) for d in range(6))
        sig_dend = Mux(total > 0, 1, Mux(total < 0, -1, 0))
        # axon: copies its parent (0 for a gate beyond 5), clamped to -1..1 (a written -2)
        sig_axon = Const(0, signed(2))
        for d in reversed(range(6)):
            sig_axon = Mux(g == d, inp[d], sig_axon)
        sig_axon = Mux(sig_axon == -2, -1, sig_axon)
        # growth: a blank cell with exactly one A becomes an axon, with no A and one D a dendrite
        blank = own.type == BLANK
        to_axon = blank & _onehot(a_in)
        to_dend = blank & (a_in == 0) & _onehot(d_in)
        g_type = Mux(to_axon, AXON, Mux(to_dend, DENDRITE, own.type))
        g_gate = Mux(to_axon, _encode(a_in), Mux(to_dend, _encode(d_in), own.gate))
        g_changed = to_axon | to_dend
        return SimpleNamespace(
            valid=cut.valid("sum", x.valid),
            own=cut.reg("sum", own, self._layout),
            signal=cut.reg("sum", x.signal, 1),
            s_neuron=cut.reg("sum", s_neuron, signed(INP_SUM_BITS)),
            acc_drive=cut.reg("sum", acc_drive, signed(self._acc_drive_bits)),
            sig_dend=cut.reg("sum", sig_dend, signed(2)),
            sig_axon=cut.reg("sum", sig_axon, signed(2)),
            g_type=cut.reg("sum", g_type, 2),
            g_gate=cut.reg("sum", g_gate, 3),
            g_changed=cut.reg("sum", g_changed, 1),
        )

    def _acc_stage(self, cut, x):
        """The neuron's accumulator: its raw sum through the ``acc`` cut, then the saturated
        value and the fire and keep comparisons."""
        p = self._preset
        raw = x.acc_drive + x.s_neuron
        y = SimpleNamespace(
            valid=cut.valid("acc", x.valid),
            own=cut.reg("acc", x.own, self._layout),
            signal=cut.reg("acc", x.signal, 1),
            raw=cut.reg("acc", raw, signed(self._acc_drive_bits + 2)),
            s_neuron=cut.reg("acc", x.s_neuron, signed(INP_SUM_BITS)),
            sig_dend=cut.reg("acc", x.sig_dend, signed(2)),
            sig_axon=cut.reg("acc", x.sig_axon, signed(2)),
            g_type=cut.reg("acc", x.g_type, 2),
            g_gate=cut.reg("acc", x.g_gate, 3),
            g_changed=cut.reg("acc", x.g_changed, 1),
        )
        # acc' = sat(raw); fire when acc' > threshold, keep acc' when acc' >= reset_below.
        # The two comparisons of acc' are made on raw, beside the saturation (a constant
        # bound inside the accumulator's range compares the same on raw and on sat(raw)).
        raw = y.raw
        y.acc_sat = Mux(raw > p.acc_max, p.acc_max, Mux(raw < p.acc_min, p.acc_min, raw))
        y.fire = _sat_compare(raw, p.threshold + 1, p.acc_min, p.acc_max)
        y.keep = _sat_compare(raw, p.reset_below, p.acc_min, p.acc_max)
        return y

    def _outputs(self, m, x):
        """The output words: the growth and signaling results and ``next``, ``changed``,
        ``out_valid``, ``inp_sum``."""
        layout = self._layout
        own, fire = x.own, x.fire
        # signaling: a neuron fires (sig 1, acc 0) or keeps acc' (sig 0) or resets (both
        # 0); an axon or dendrite takes its new sig (acc 0); a blank stays all zero but
        # for its type and gate
        is_neuron = own.type == NEURON
        s_sig = Mux(is_neuron, fire,
                    Mux(own.type == AXON, x.sig_axon, Mux(own.type == DENDRITE, x.sig_dend, 0)))
        s_acc = Mux(is_neuron & ~fire & x.keep, x.acc_sat, 0)

        def word(**fields):
            """A state word of the given fields, as one value."""
            return Cat(*(_fit(fields[k], Shape.cast(layout[k].shape).width)
                         for k in sorted(fields, key=lambda k: layout[k].offset)))

        grow_word = word(type=x.g_type, gate=x.g_gate, sig=own.sig, acc=own.acc)
        signal_word = word(type=own.type, gate=own.gate, sig=s_sig, acc=s_acc)
        m.d.comb += [
            self.grow_next.eq(grow_word),
            self.signal_next.eq(signal_word),
            self.next.eq(Mux(x.signal, signal_word, grow_word)),
            self.changed.eq(x.valid & x.g_changed),
            self.out_valid.eq(x.valid),
            self.inp_sum.eq(x.s_neuron),
        ]

    def _receive(self):
        """What the six neighbours send: growth signals ``a_in``/``d_in`` and signals ``inp``.

        ``a_in[d]`` / ``d_in[d]``: ``nbr(c, d)`` emits an axon / dendrite growth signal toward
        ``opp(d)`` on this tick; ``inp[d]``: the value ``nbr(c, d)`` emitted toward ``opp(d)``
        at the end of the previous signaling step (expressions; ``inp`` a list of six).
        Each condition on a neighbour's fields is one comparison of the bits it looks at.
        """
        p = self._preset
        nbr = self.nbr.as_value()
        a_bits, d_bits, inp = [], [], []
        for d in range(6):
            e = d ^ 1
            base = d * NEIGHBOUR_LAYOUT.size

            def has(**fields):
                return _fields_equal(nbr, base, NEIGHBOUR_LAYOUT, fields)

            # a neuron whose axon points at us (gate e, or with dual axons e ^ 1: gate >> 1)
            neuron_axon = has(type=NEURON, gate=e)
            if p.dual_axon:
                neuron_axon = has(type=NEURON, gate_pair=e >> 1)
            is_neuron = has(type=NEURON)
            a_bits.append(neuron_axon | has(type=AXON, grow=1 << e))
            d_bits.append((is_neuron & ~neuron_axon) | has(type=DENDRITE, grow=1 << e))
            v = Const(0, signed(2))
            if p.dual_axon:
                v = Mux(has(type=NEURON, gate=e ^ 1, sig=1), -1, v)
            v = Mux(has(type=NEURON, gate=e, sig=1), 1, v)
            sig = self.nbr[d].sig
            inp.append(Mux(has(type=AXON) | has(type=DENDRITE, gate=e), sig, v))
        a_in = Cat(*a_bits) & self.tick_a.replicate(6)
        d_in = Cat(*d_bits) & self.tick_d.replicate(6)
        return a_in, d_in, inp


class _Cuts:
    """The cut points of one ``Cell`` elaboration: at a cut point a value is itself, or
    a register of its own when the cut is one of ``cuts`` (registers numbered in order)."""

    def __init__(self, m, cuts):
        self._m, self._cuts, self._count = m, cuts, 0

    def reg(self, name, value, shape):
        """``value`` itself, or registered when the cut ``name`` is a pipeline rank."""
        if name not in self._cuts:
            return value
        self._count += 1
        reg = Signal(shape, name=f"{name}_{self._count}", reset_less=True)
        self._m.d.sync += reg.eq(value)
        return reg

    def each(self, name, values, shape):
        """A list of values, each of ``shape``, itself or registered (one array register)."""
        if name not in self._cuts:
            return values
        self._count += 1
        reg = Signal(data.ArrayLayout(shape, len(values)), name=f"{name}_{self._count}",
                     reset_less=True)
        self._m.d.sync += [reg[i].eq(v) for i, v in enumerate(values)]
        return [reg[i] for i in range(len(values))]

    def valid(self, name, value):
        """The valid bit, itself or registered (with a reset) at the cut ``name``."""
        if name not in self._cuts:
            return value
        reg = Signal(name=f"{name}_valid")
        self._m.d.sync += reg.eq(value)
        return reg


def _fields_equal(word, base, layout, fields):
    """``word``'s ``layout`` value at bit ``base`` has the given field values, as one
    comparison of the bits concerned.  ``grow=mask``: those growth bits set (the others
    are not looked at); ``gate_pair=k``: the gate's upper two bits are ``k`` (gate 2k or
    2k + 1); ``sig=1``: the sig field's bits are 01."""
    mask = want = 0
    for name, value in fields.items():
        if name == "grow":
            off, width, fmask = layout["grow"].offset, 6, value
        elif name == "gate_pair":
            off, width, fmask = layout["gate"].offset + 1, 2, 0b11
        else:
            off, width = layout[name].offset, Shape.cast(layout[name].shape).width
            fmask = (1 << width) - 1
        mask |= fmask << off
        want |= (value & fmask) << off
    lo, hi = (mask & -mask).bit_length() - 1, mask.bit_length()
    bits = word[base + lo:base + hi]
    mask, want = mask >> lo, want >> lo
    if mask == (1 << (hi - lo)) - 1:
        return bits == want
    return (bits & mask) == want


def _fit(value, width):
    """``width`` bits of ``value``, as a ``width``-bit signal assigned ``value`` holds them
    (truncated, or extended by its sign)."""
    value = Value.cast(value)
    if len(value) >= width:
        return value[:width]
    pad = width - len(value)
    return Cat(value, value[-1].replicate(pad) if value.shape().signed else Const(0, pad))


def _sat_compare(raw, bound, lo, hi):
    """``sat(raw, lo, hi) >= bound`` for a constant ``bound``, computed on ``raw``."""
    if bound <= lo:
        return Const(1)
    if bound > hi:
        return Const(0)
    return raw >= bound
