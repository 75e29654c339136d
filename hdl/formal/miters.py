"""Miters: the gateware beside an independent reference, with one ``ok`` output to prove.

Two of them, each proven by ``host.toolchain.prove``:

``CellMiter(preset, activity, drive_bits, stages)`` puts the pipelined cell rule
(``hdl.cell.Cell``, ``stages`` register ranks) and the lane's channel contribution
(``hdl.sweep.lane_activity``) beside the spec's transcription (``SpecCell``), which sees the
same inputs ``stages`` cycles later through delay registers of its own.  Every input is a
port, free in every cycle; ``ok`` is 1 when each output of the gateware equals what the
spec says of the inputs of ``stages`` cycles before.  There is no assumption on the inputs:
every bit pattern of every field, gates 6 and 7 and sig -2 included, where ``SpecCell``'s
sentences still define a result (no direction is an axon direction of a gate beyond 5, and
such a gate has no parent to copy), and reset in any cycle.

The cell is a pipeline without feedback, so its outputs depend on the inputs of the last
``stages + 1`` cycles only: ``ok`` holding in cycle ``stages + 1`` from any initial state
(a bounded model check of that depth) proves it in every cycle of every run.

``WindowMiter(size, lanes, wrap, state_layout, segment_bits)`` streams a box of arbitrary
cell words (``AnyConst``: every value at once, to the solver) through the sweep window
(``hdl.window.Window``) from its reset state, one word of ``lanes`` cells per cycle as the
sweep does, and checks every centre the window presents: in raster order, each lane's own
word, and its six neighbours equal to the words ``machine.geometry.Box.neighbour_table``
names (the geometry of the golden model), or blank outside a closed face; and after the
pass exactly ``X*Y*Z / lanes`` centres.  ``cycles`` is the pass's length: proving ``ok``
in each of them is a proof for every box of that size.
"""

from amaranth import *
from amaranth.asserts import AnyConst
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from machine.config import NeuronActivity
from machine.geometry import Box
from machine.phenotype import NEURON
from machine.presets import get_preset

from ..cell import Cell
from ..sweep import lane_activity
from ..window import Window, cell_layout
from .spec_cell import WIDE, SpecCell

__all__ = ["CellMiter", "CELL_CHECKS", "CELL_INPUTS", "WindowMiter"]

#: the cell's inputs as the miter's ports: (name, shape) given ``acc_bits`` and ``drive_bits``
def CELL_INPUTS(acc_bits, drive_bits):
    ports = [("valid", 1), ("signal", 1), ("type", 2), ("gate", 3), ("sig", signed(2)),
             ("acc", signed(acc_bits)), ("sign", 6)]
    for d in range(6):
        ports += [(f"nbr{d}_type", 2), (f"nbr{d}_gate", 3), (f"nbr{d}_sig", signed(2)),
                  (f"nbr{d}_grow", 6)]
    ports += [("tick_a", 1), ("tick_d", 1), ("drive", drive_bits)]
    return ports


#: what ``CellMiter`` compares, in the order of its ``bad`` bits (the inp_sum only of a neuron)
CELL_CHECKS = ("out_valid", "changed", "inp_sum", "activity",
               *(f"{port}.{f}" for port in ("grow_next", "signal_next", "next")
                 for f in ("type", "gate", "sig", "acc")))


class CellMiter(wiring.Component):
    """The gateware cell rule against the spec's, over every input (see the module).

    ``ok``: every check holds; ``bad``: one bit per ``CELL_CHECKS`` entry that fails, and
    ``got{k}`` / ``want{k}`` its two sides (the gateware's value, the spec's).
    """

    def __init__(self, preset="cho-song", activity=NeuronActivity.FIRED, drive_bits=4, stages=0):
        self.preset = get_preset(preset)
        self.activity = NeuronActivity(activity)
        self.drive_bits, self.stages = drive_bits, stages
        self.inputs = CELL_INPUTS(self.preset.acc_bits, drive_bits)
        #: the shape of each check's two sides (``got{k}``: the gateware, ``want{k}``: the spec)
        self.check_shapes = [signed(WIDE) if name in ("inp_sum", "activity") else
                             signed(self.preset.acc_bits) if name.endswith(".acc") else
                             signed(2) if name.endswith(".sig") else
                             unsigned(3) if name.endswith(".gate") else
                             unsigned(2) if name.endswith(".type") else unsigned(1)
                             for name in CELL_CHECKS]
        sides = {f"{side}{k}": Out(shape) for k, shape in enumerate(self.check_shapes)
                 for side in ("got", "want")}
        super().__init__({**{name: In(shape) for name, shape in self.inputs},
                          "ok": Out(1), "bad": Out(len(CELL_CHECKS)), **sides})

    def elaborate(self, platform):
        m = Module()
        p, S = self.preset, self.stages
        m.submodules.cell = cell = Cell(p, self.drive_bits, S)
        m.submodules.spec = spec = SpecCell(p, self.drive_bits)

        # the gateware sees the inputs now ...
        m.d.comb += [
            cell.valid.eq(self.valid), cell.signal.eq(self.signal),
            cell.own.type.eq(self.type), cell.own.gate.eq(self.gate),
            cell.own.sig.eq(self.sig), cell.own.acc.eq(self.acc), cell.sign.eq(self.sign),
            cell.tick_a.eq(self.tick_a), cell.tick_d.eq(self.tick_d), cell.drive.eq(self.drive),
        ]
        for d in range(6):
            for f in ("type", "gate", "sig", "grow"):
                m.d.comb += cell.nbr[d][f].eq(getattr(self, f"nbr{d}_{f}"))

        # ... the spec sees them ``stages`` cycles later
        late = {}
        for name, _ in self.inputs:
            v = getattr(self, name)
            for k in range(S):
                r = Signal.like(v, name=f"late{k}_{name}", reset_less=name != "valid")
                m.d.sync += r.eq(v)
                v = r
            late[name] = v
        for f in ("type", "gate", "sig", "acc", "sign", "tick_a", "tick_d", "drive"):
            m.d.comb += getattr(spec, f).eq(late[f])
        for d in range(6):
            for f in ("type", "gate", "sig", "grow"):
                m.d.comb += getattr(spec, f"nbr_{f}")[d].eq(late[f"nbr{d}_{f}"])

        want_grow = {"type": spec.grown_type, "gate": spec.grown_gate, "sig": late["sig"],
                     "acc": late["acc"]}
        want_signal = {"type": late["type"], "gate": late["gate"], "sig": spec.new_sig,
                       "acc": spec.new_acc}
        want_next = {f: Mux(late["signal"], want_signal[f], want_grow[f]) for f in want_grow}
        # a lane's channel contribution: axon or dendrite its new sig, a neuron +1 when it
        # fired ("fired") or its input sum ("input"), a blank 0
        is_neuron = late["type"] == NEURON
        if self.activity is NeuronActivity.INPUT:
            want_act = Mux(is_neuron, spec.s, spec.new_sig)
        else:
            want_act = Mux(is_neuron, spec.fired, spec.new_sig)

        checks = [("out_valid", cell.out_valid, late["valid"]),
                  ("changed", cell.changed, late["valid"] & spec.grown),
                  ("inp_sum", cell.inp_sum, Mux(is_neuron, spec.s, cell.inp_sum)),
                  ("activity", lane_activity(self.activity, cell.signal_next, cell.inp_sum), want_act)]
        for port, want in (("grow_next", want_grow), ("signal_next", want_signal),
                           ("next", want_next)):
            for f, v in want.items():
                checks.append((f"{port}.{f}", getattr(cell, port)[f], v))
        self._check(m, checks)

        return m

    def _check(self, m, checks):
        assert tuple(name for name, _, _ in checks) == CELL_CHECKS
        bad = Cat(*(got != want for _, got, want in checks))
        m.d.comb += [self.bad.eq(bad), self.ok.eq(~bad.any())]
        for k, (_, got, want) in enumerate(checks):
            m.d.comb += [getattr(self, f"got{k}").eq(got), getattr(self, f"want{k}").eq(want)]


class WindowMiter(wiring.Component):
    """The sweep window against the box's geometry, over every box content (see the module).

    ``ok``: every check holds; ``centre``: the number of centres seen before this cycle (the
    word now at the centre, while the window's ``valid`` is set); ``bad``: bit 0 the centre
    word, bit ``1 + 6*l + d`` lane ``l``'s neighbour in direction ``d``, the last bit the
    number of centres, wrong.
    """

    def __init__(self, size, lanes, wrap, state_layout, segment_bits):
        self.box = Box(size, (*wrap, False))
        self.lanes = lanes
        self.window = Window(size, lanes, wrap, state_layout, segment_bits)
        self.cell = cell_layout(state_layout, segment_bits)
        self.words = self.box.n_cells // lanes
        #: the cycles of a pass: the words, then the centre's delay, then one to spare
        self.cycles = self.words + self.window.centre_delay + 2
        super().__init__({"ok": Out(1), "bad": Out(1 + 6 * lanes + 1),
                          "centre": Out(range(self.words + 2))})

    def elaborate(self, platform):
        m = Module()
        L, W = self.lanes, self.words
        N = self.box.n_cells
        m.submodules.window = win = self.window
        cells = [self.cell(AnyConst(self.cell.size)) for _ in range(N)]
        cell_bits = [Value.cast(c) for c in cells]

        # the feed: word w (cells w*L .. w*L + L - 1) in cycle w + 1, start in cycle 0
        step = Signal(range(self.cycles + 1))
        m.d.sync += step.eq(step + 1)
        m.d.comb += win.start.eq(step == 0)
        with m.Switch(step):
            for w in range(W):
                with m.Case(w + 1):
                    m.d.comb += [win.i.as_value().eq(Cat(*cell_bits[w * L:(w + 1) * L])),
                                 win.i_valid.eq(1)]

        # the check: the k-th valid centre is word k, each neighbour the geometry's cell
        seen = Signal(range(W + 2))
        with m.If(win.valid):
            m.d.sync += seen.eq(seen + 1)
        table = self.box.neighbour_table()
        nbr_fields = win.nbr.shape().elem_shape.elem_shape
        bad = Signal(len(self.bad))        # own words, then lane l's direction d at 1 + 6*l + d
        with m.If(win.valid):
            with m.Switch(seen):
                for w in range(W):
                    with m.Case(w):
                        wrong = [win.own.as_value() != Cat(*cell_bits[w * L:(w + 1) * L])]
                        for l in range(L):
                            for d in range(6):
                                j = int(table[w * L + l, d])
                                want = (Const(0, nbr_fields.size) if j < 0
                                        else _neighbour_view(cells[j], nbr_fields))
                                wrong.append(win.nbr[l][d].as_value() != want)
                        m.d.comb += bad.eq(Cat(*wrong))
                with m.Default():
                    m.d.comb += bad[-1].eq(1)             # more centres than words
        with m.If(step == self.cycles - 1):
            m.d.comb += bad[-1].eq(seen != W)             # the pass's centres counted
        m.d.comb += [self.ok.eq(~bad.any()), self.bad.eq(bad), self.centre.eq(seen)]
        return m


def _neighbour_view(cell, layout):
    """What a neighbour contributes of a cell word: its type, gate and sig, and its
    segment's growth mask (bits 0..5), in the window's neighbour layout."""
    parts = {"type": cell.state.type, "gate": cell.state.gate, "sig": cell.state.sig,
             "grow": cell.seg[:6]}
    return Cat(*(Value.cast(parts[name]) for name, _ in sorted(
        ((n, f) for n, f in layout), key=lambda nf: nf[1].offset)))
