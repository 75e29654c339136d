"""The sweep window: delay lines that give each cell its six neighbours.

A pass streams the phenotype (and genotype) memory in raster order, one word of ``L``
consecutive cells per clock, into a chain of delay lines.  The chain's input (delay 0) is
the newest word; the word being updated (the *centre*) sits ``R = X*Y/L`` words behind it,
so that every neighbour of a centre cell, from ``c - X*Y`` to ``c + X*Y``, is held in the
chain at a fixed delay (``P = X/L`` words per row):

=========  ==========  =========================================  ========================
tap        delay       word                                       used by
=========  ==========  =========================================  ========================
``t``      0           ``w + R``                                  +z (T) neighbour
``sw``     P           ``w + (Y-1)*P``                            -y (S) across the y wrap
``n``      R - P       ``w + P``                                  +y (N)
``ww``     R - P + 1   ``w + P - 1``                              -x (W) across the x wrap
``e``      R - 1       ``w + 1``                                  +x (E) of the last lane
``c``      R           ``w`` (the centre)                         the cell itself, +-x
``w``      R + 1       ``w - 1``                                  -x (W) of lane 0
``ew``     R + P - 1   ``w - (P - 1)``                            +x (E) across the x wrap
``s``      R + P       ``w - P``                                  -y (S)
``nw``     2R - P      ``w - (Y-1)*P``                            +y (N) across the y wrap
``b``      2R          ``w - R``                                  -z (B)
=========  ==========  =========================================  ========================

Only the taps the geometry needs are built (no ``e``/``w`` when ``P = 1``, no wrap taps on
closed axes, no ``t``/``b`` when ``Z = 1``...).  Words up to the centre carry the whole cell
(state and segment); words behind it carry only what a neighbour contributes
(``NEIGHBOUR_LAYOUT``: type, gate, sig, growth mask).  Between taps the chain is a
``DelayLine``: a register, or a small ``Memory`` used as a circular buffer.

Because every neighbour value comes from the chain, the sweep may write each new state back
into the phenotype memory in place: a word is never read from memory after it was written
in the same pass.  Neighbours outside a closed boundary (always on z) are presented as
blank (all zero).
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .cell import NEIGHBOUR_LAYOUT

__all__ = ["DelayLine", "Window", "window_taps", "cell_layout"]


def cell_layout(state_layout, segment_bits):
    """One cell as the sweep carries it: its state word and its chromosome segment."""
    return data.StructLayout({"state": state_layout, "seg": unsigned(segment_bits)})


def window_taps(size, lanes, wrap):
    """``{tap name: delay in words}`` of the taps a geometry needs (``"c"`` always)."""
    X, Y, Z = size
    L = lanes
    P = X // L
    R = (X * Y) // L
    taps = {"c": R}
    if Z > 1:
        taps["t"] = 0
        taps["b"] = 2 * R
    if Y > 1:
        taps["n"] = R - P
        taps["s"] = R + P
    if P > 1:
        taps["e"] = R - 1
        taps["w"] = R + 1
    if wrap[0]:
        taps["ww"] = R - P + 1
        taps["ew"] = R + P - 1
    if wrap[1]:
        taps["sw"] = P
        taps["nw"] = 2 * R - P
    return taps


class DelayLine(Elaboratable):
    """``o`` is ``i`` delayed by ``depth`` clock cycles (advancing every cycle).

    ``depth`` 0 is a wire (``o is i``), 1 to 3 registers; a longer line is a ``Memory`` of
    ``depth - 2`` rows written and read at the same, circulating address (the read port
    returns the row's old contents) followed by an output register, so that the line's
    output comes from a flip-flop (or a block RAM's output register), not from a RAM's
    slow read data.  ``i`` is the storage's own write data (or first register), so a chain
    of delay lines costs no extra signals.
    """

    def __init__(self, width, depth):
        if not isinstance(depth, int) or isinstance(depth, bool) or depth < 0:
            raise ValueError(f"depth must be a non-negative integer, not {depth!r}")
        self._depth = depth
        self._width = width
        self._mem = None
        if depth == 0:
            self.i = self.o = Signal(width, name="dl_i")
        elif depth <= 3:
            self.i = Signal(width, name="dl_i")
            self._regs = [Signal(width, name=f"dl_r{n}", reset_less=True) for n in range(depth)]
            self.o = self._regs[-1]
        else:
            self._mem = Memory(shape=width, depth=depth - 2, init=[])
            self._wr = self._mem.write_port()
            self._rd = self._mem.read_port()
            self.i = self._wr.data
            self.o = Signal(width, name="dl_o", reset_less=True)

    depth = property(lambda self: self._depth)

    def elaborate(self, platform):
        m = Module()
        k = self._depth
        if 1 <= k <= 3:
            prev = self.i
            for r in self._regs:
                m.d.sync += r.eq(prev)
                prev = r
        elif k > 3:
            rows = k - 2
            m.submodules.mem = self._mem
            ptr = Signal(range(rows), name="dl_ptr")
            m.d.sync += ptr.eq(Mux(ptr == rows - 1, 0, ptr + 1))
            m.d.comb += [self._wr.addr.eq(ptr), self._wr.en.eq(1),
                         self._rd.addr.eq(ptr), self._rd.en.eq(1)]
            m.d.sync += self.o.eq(self._rd.data)
        return m


class Window(wiring.Component):
    """Delay chain and boundary multiplexers for ``L`` lanes.

    Members
    -------
    i : In(ArrayLayout(cell_layout, L))     the newest word (chain input, advancing every
                                            cycle; the sweep's fe_ register)
    i_valid : In(1)                         ``i`` holds a word of the pass; this bit travels
                                            down the chain with the word
    start : In(1)                           a pass begins: the next valid centre is word 0
    valid : Out(1)                          the centre tap holds a word of the pass (the
                                            ``i_valid`` that came with it)
    own : Out(ArrayLayout(cell_layout, L))  the centre word
    nbr : Out(ArrayLayout(ArrayLayout(NEIGHBOUR_LAYOUT, 6), L))
                                            each centre cell's neighbours, blank outside
    """

    def __init__(self, size, lanes, wrap, state_layout, segment_bits):
        X, Y, Z = size
        self._size = (X, Y, Z)
        self._lanes = lanes
        self._wrap = tuple(bool(w) for w in wrap)
        self._cell = cell_layout(state_layout, segment_bits)
        self._taps = window_taps(self._size, lanes, self._wrap)
        super().__init__({
            "i": In(data.ArrayLayout(self._cell, lanes)),
            "i_valid": In(1),
            "start": In(1),
            "valid": Out(1),
            "own": Out(data.ArrayLayout(self._cell, lanes)),
            "nbr": Out(data.ArrayLayout(data.ArrayLayout(NEIGHBOUR_LAYOUT, 6), lanes)),
        })

    taps = property(lambda self: dict(self._taps))
    centre_delay = property(lambda self: self._taps["c"])

    def elaborate(self, platform):
        m = Module()
        X, Y, Z = self._size
        L = self._lanes
        P = X // L
        R = self._taps["c"]
        full = data.ArrayLayout(self._cell, L)
        short = data.ArrayLayout(NEIGHBOUR_LAYOUT, L)

        # what a neighbour contributes of a cell word: the state's type, gate and sig (its
        # first bits) and the segment's growth mask (its first six), as two slices
        state_field = self._cell["state"]
        seg_at = self._cell["seg"].offset
        head_bits = _neighbour_head_bits(state_field.shape)

        def nbr_of(word, lane):
            """Lane ``lane`` of a full word (a flat value) as a NEIGHBOUR_LAYOUT value."""
            at = lane * self._cell.size
            return Cat(word[at + state_field.offset:at + state_field.offset + head_bits],
                       word[at + seg_at:at + seg_at + 6])

        def shorten(word):
            # full word -> neighbour-only word
            word = Value.cast(word)
            return Cat(*(nbr_of(word, l) for l in range(L)))

        # --- the chain ------------------------------------------------------------------
        # the words' valid bits travel beside them in a shift register of R flip-flops (not
        # in the delay lines' memories: a reset clears it, so no word of a pass cut short by
        # a reset is ever taken as valid)
        vchain = Signal(R, name="win_vchain")
        m.d.sync += vchain.eq(Cat(self.i_valid, vchain[:-1]) if R > 1 else self.i_valid)
        delays = sorted(set(self._taps.values()))
        head = Value.cast(self.i)
        tap_value = {0: head}
        prev_delay, prev = 0, head
        for n, dly in enumerate(delays):
            if dly == 0:
                continue
            # a segment that ends beyond the centre carries only neighbour fields
            if dly <= R or prev_delay > R:
                src = prev
            else:
                src = shorten(full(prev))
            seg = DelayLine(len(src), dly - prev_delay)
            m.submodules[f"win_dl{n}"] = seg
            m.d.comb += seg.i.eq(src)
            tap_value[dly] = seg.o
            prev_delay, prev = dly, seg.o

        def tap_full(name):
            return full(tap_value[self._taps[name]])

        def tap_nbr(name, lane):
            """Lane ``lane`` of tap ``name`` as a NEIGHBOUR_LAYOUT value."""
            dly = self._taps[name]
            if dly <= R:
                return nbr_of(Value.cast(tap_value[dly]), lane)
            return Value.cast(short(tap_value[dly])[lane])

        centre = tap_full("c")
        m.d.comb += [self.own.eq(centre), self.valid.eq(vchain[R - 1])]

        # --- centre coordinates ---------------------------------------------------------
        win_xw = Signal(range(max(P, 2)))
        win_y = Signal(range(max(Y, 2)))
        win_z = Signal(range(max(Z, 2)))
        with m.If(self.start):
            m.d.sync += [win_xw.eq(0), win_y.eq(0), win_z.eq(0)]
        with m.Elif(self.valid):
            with m.If(win_xw == P - 1):
                m.d.sync += win_xw.eq(0)
                with m.If(win_y == Y - 1):
                    m.d.sync += [win_y.eq(0), win_z.eq(win_z + 1)]
                with m.Else():
                    m.d.sync += win_y.eq(win_y + 1)
            with m.Else():
                m.d.sync += win_xw.eq(win_xw + 1)
        x_first, x_last = win_xw == 0, win_xw == P - 1
        y_first, y_last = win_y == 0, win_y == Y - 1
        z_first, z_last = win_z == 0, win_z == Z - 1

        blank = Const(0, NEIGHBOUR_LAYOUT.size)

        def pick(inside, name, lane, wrap_name=None, wrap_lane=None):
            """``name``'s lane where ``inside``, else the wrap tap or blank."""
            if wrap_name is not None:
                outside = tap_nbr(wrap_name, wrap_lane)
            else:
                outside = blank
            if name is None:
                return outside
            return Mux(inside, tap_nbr(name, lane), outside)

        # all the neighbours as one value, assigned at once
        nbrs = []
        for l in range(L):
            # +x (E)
            if l < L - 1:
                e = tap_nbr("c", l + 1)
            else:
                e = pick(~x_last, "e" if P > 1 else None, 0,
                         "ew" if self._wrap[0] else None, 0)
            # -x (W)
            if l > 0:
                w = tap_nbr("c", l - 1)
            else:
                w = pick(~x_first, "w" if P > 1 else None, L - 1,
                         "ww" if self._wrap[0] else None, L - 1)
            wy = self._wrap[1]
            n_ = pick(~y_last, "n" if Y > 1 else None, l, "nw" if wy else None, l)
            s_ = pick(~y_first, "s" if Y > 1 else None, l, "sw" if wy else None, l)
            t_ = pick(~z_last, "t" if Z > 1 else None, l)
            b_ = pick(~z_first, "b" if Z > 1 else None, l)
            nbrs += [e, w, n_, s_, t_, b_]
        assert all(len(v) == NEIGHBOUR_LAYOUT.size for v in nbrs)
        m.d.comb += self.nbr.as_value().eq(Cat(*nbrs))
        return m


def _neighbour_head_bits(state_layout):
    """The state's type, gate and sig are its first bits, in NEIGHBOUR_LAYOUT's order: their
    number (NEIGHBOUR_LAYOUT then adds the growth mask)."""
    names = ("type", "gate", "sig")
    for name in names:
        field, nf = state_layout[name], NEIGHBOUR_LAYOUT[name]
        assert field.offset == nf.offset and Shape.cast(field.shape) == Shape.cast(nf.shape)
    bits = sum(Shape.cast(NEIGHBOUR_LAYOUT[n].shape).width for n in names)
    assert NEIGHBOUR_LAYOUT["grow"].offset == bits
    return bits
