"""The box (machine/geometry.py): raster order, directions, neighbours and boundaries."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from machine import Box, parse_size, ConfigError
from machine.geometry import opp, DIR_VECTORS, DIR_NAMES, E, W, N, S, T, B

from emu_spec import nbr


def test_direction_numbering():
    assert (E, W, N, S, T, B) == (0, 1, 2, 3, 4, 5)
    assert DIR_NAMES == ("E", "W", "N", "S", "T", "B")
    assert DIR_VECTORS == ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
    assert [opp(d) for d in range(6)] == [1, 0, 3, 2, 5, 4]


@pytest.mark.parametrize("text, want", [("3x4x5", (3, 4, 5)), (" 2 X 3 x 4 ", (2, 3, 4)),
                                        ("6", (6, 6, 6)), (7, (7, 7, 7)), ((1, 2, 3), (1, 2, 3)),
                                        ([24, 24, 24], (24, 24, 24)), (np.int64(2), (2, 2, 2)),
                                        ("2×3×4", (2, 3, 4))])
def test_parse_size(text, want):
    assert parse_size(text) == want


@pytest.mark.parametrize("bad", ["0x1x1", "-1", (1, -1, 1), "1x2", "axbxc", (1, 2), 1.5, (1, 2, 3.0)])
def test_parse_size_errors_name_the_parameter(bad):
    with pytest.raises(ConfigError, match="size"):
        parse_size(bad)
    with pytest.raises(ConfigError, match="box_size"):
        parse_size(bad, name="box_size")


def test_raster_index_and_coords():
    box = Box((4, 3, 2))
    assert box.n_cells == 24
    for z in range(2):
        for y in range(3):
            for x in range(4):
                i = x + 4 * (y + 3 * z)
                assert box.index(x, y, z) == i
                assert tuple(int(v) for v in box.coords(i)) == (x, y, z)
    x, y, z = box.coord_arrays()
    assert x.tolist()[:5] == [0, 1, 2, 3, 0] and y.tolist()[:5] == [0, 0, 0, 0, 1]
    assert z.tolist()[11:13] == [0, 1]
    assert box.contains((3, 2, 1)) and not box.contains((4, 0, 0)) and not box.contains((0, 0, -1))


def test_neighbour_table_closed_hand_values():
    box = Box((3, 3, 3))
    t = box.neighbour_table()
    c = box.index(1, 1, 1)
    assert t[c].tolist() == [box.index(2, 1, 1), box.index(0, 1, 1), box.index(1, 2, 1),
                             box.index(1, 0, 1), box.index(1, 1, 2), box.index(1, 1, 0)]
    assert t[box.index(0, 0, 0)].tolist() == [1, -1, 3, -1, 9, -1]
    # x = X-1 is not followed by the next row: closed
    assert t[box.index(2, 0, 0)][E] == -1
    assert box.outside_mask()[box.index(0, 0, 0)] == (1 << W) | (1 << S) | (1 << B)
    assert box.outside_mask()[box.index(2, 2, 2)] == (1 << E) | (1 << N) | (1 << T)
    assert box.outside_mask()[c] == 0


def test_neighbour_table_wrapped_hand_values():
    box = Box((3, 4, 2), wrap=(True, True, False))
    t = box.neighbour_table()
    assert t[box.index(0, 0, 0)].tolist() == [box.index(1, 0, 0), box.index(2, 0, 0),
                                              box.index(0, 1, 0), box.index(0, 3, 0),
                                              box.index(0, 0, 1), -1]
    assert t[box.index(2, 3, 1)].tolist() == [box.index(0, 3, 1), box.index(1, 3, 1),
                                              box.index(2, 0, 1), box.index(2, 2, 1), -1,
                                              box.index(2, 3, 0)]
    assert box.outside_mask()[box.index(0, 0, 0)] == 1 << B


def test_z_never_wraps():
    with pytest.raises(ConfigError, match="z"):
        Box((3, 3, 3), wrap=(False, False, True))


@settings(max_examples=30, deadline=None)
@given(st.tuples(st.integers(1, 5), st.integers(1, 5), st.integers(1, 4)), st.booleans(), st.booleans())
def test_neighbour_table_matches_spec(size, wx, wy):
    box = Box(size, wrap=(wx, wy, False))
    t = box.neighbour_table()
    om = box.outside_mask()
    for i in range(box.n_cells):
        c = tuple(int(v) for v in box.coords(i))
        for d in range(6):
            nb = nbr(size, (wx, wy, False), c, d)
            assert t[i, d] == (-1 if nb is None else box.index(*nb))
            assert bool((om[i] >> d) & 1) == (nb is None)


def test_box_equality():
    assert Box((2, 3, 4)) == Box("2x3x4")
    assert Box((2, 3, 4)) != Box((2, 3, 4), wrap=(True, False, False))
    assert len({Box((2, 3, 4)), Box((2, 3, 4))}) == 1
