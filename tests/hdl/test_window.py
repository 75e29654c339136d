"""hdl.window: delay lines, and the window's neighbours against Box.neighbour_table.

Each cell is tagged with its index + 1 in the fields a neighbour contributes (type, gate,
sig, growth mask: 13 bits), the words are streamed through the window as the sweep streams
them, and for every centre cell and direction the window must present the tag of
``nbr(c, d)``, or 0 (blank) where the neighbour lies outside a closed boundary.
"""

import pytest
from amaranth import Fragment, Module
from amaranth.sim import Simulator

from machine.geometry import Box
from hdl.cell import state_layout
from hdl.window import DelayLine, Window, window_taps


def test_delay_line_of_depth_0_is_a_wire():
    dl = DelayLine(8, 0)
    Fragment.get(dl, None)
    assert dl.o is dl.i


@pytest.mark.parametrize("depth", [1, 2, 3, 4, 7])
def test_delay_line_delays_by_depth(depth):
    m = Module()
    m.submodules.dl = dl = DelayLine(8, depth)
    seen = []

    async def tb(ctx):
        for t in range(20):
            ctx.set(dl.i, t + 1)
            seen.append(ctx.get(dl.o))
            await ctx.tick()

    sim = Simulator(m)
    sim.add_clock(1e-6)
    sim.add_testbench(tb)
    sim.run()
    want = [t - depth + 1 if t >= depth else None for t in range(20)]
    assert [s for s, w in zip(seen, want) if w is not None] == [w for w in want if w is not None]


def test_window_taps_for_a_wrapped_box():
    # 8x4x3, 2 lanes: P = 4 words per row, R = 16 words per plane
    assert window_taps((8, 4, 3), 2, (True, True, False)) == {
        "c": 16, "t": 0, "b": 32, "n": 12, "s": 20, "e": 15, "w": 17,
        "ww": 13, "ew": 19, "sw": 4, "nw": 28}
    # closed, one word per row and a single plane: only the centre and N/S
    assert window_taps((4, 3, 1), 4, (False, False, False)) == {"c": 3, "n": 2, "s": 4}


def tag_word(L, seg_bits, tags):
    """A window input word whose lanes carry ``tags`` in their neighbour fields."""
    v = 0
    per = 12 + seg_bits
    for l, t in enumerate(tags):
        state = (t & 3) | ((t >> 2) & 7) << 2 | ((t >> 5) & 3) << 5
        seg = (t >> 7) & 0x3F
        v |= (state | seg << 12) << (l * per)
    return v


GEOMETRIES = [
    ((4, 4, 4), 1, (False, False)),
    ((4, 4, 4), 2, (True, True)),
    ((6, 4, 5), 3, (True, True)),
    ((6, 4, 5), 2, (False, False)),
    ((1, 1, 1), 1, (True, True)),
    ((1, 3, 2), 1, (True, True)),
    ((3, 1, 2), 3, (True, True)),
    ((5, 3, 1), 1, (True, False)),
    ((2, 2, 3), 2, (False, True)),
    ((8, 2, 3), 8, (True, True)),
    ((2, 1, 1), 1, (True, True)),
    ((4, 2, 2), 4, (False, False)),
]


@pytest.mark.parametrize("size,lanes,wrap", GEOMETRIES)
def test_window_presents_the_six_neighbours(size, lanes, wrap):
    X, Y, Z = size
    L = lanes
    N = X * Y * Z
    W = N // L
    seg_bits = 7
    box = Box(size, (wrap[0], wrap[1], False))
    table = box.neighbour_table()
    win = Window(size, L, (wrap[0], wrap[1], False), state_layout(5), seg_bits)
    R = win.centre_delay
    words = [tag_word(L, seg_bits, [w * L + l + 1 for l in range(L)]) for w in range(W)]
    errors = []

    async def tb(ctx):
        ctx.set(win.start, 1)
        await ctx.tick()
        ctx.set(win.start, 0)
        for j in range(W + R):
            ctx.set(win.i.as_value(), words[j] if j < W else 0)
            ctx.set(win.i_valid, int(j < W))
            if ctx.get(win.valid) != int(R <= j < W + R):
                errors.append(f"cycle {j}: centre valid {ctx.get(win.valid)}")
            if j >= R:
                w = j - R
                nbr = ctx.get(win.nbr.as_value())
                own = ctx.get(win.own.as_value())
                if own != words[w]:
                    errors.append(f"word {w}: centre {own:#x}, want {words[w]:#x}")
                for l in range(L):
                    c = w * L + l
                    for d in range(6):
                        got = (nbr >> ((l * 6 + d) * 13)) & 0x1FFF
                        want = int(table[c, d]) + 1          # 0 where outside (-1)
                        if got != want:
                            errors.append(f"cell {box.coords(c)} dir {d}: got tag {got}, want {want}")
            await ctx.tick()

    sim = Simulator(win)
    sim.add_clock(1e-6)
    sim.add_testbench(tb)
    sim.run()
    assert not errors, f"{len(errors)} errors, first: {errors[:5]}"
