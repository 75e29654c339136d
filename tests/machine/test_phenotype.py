"""Cell state (machine/phenotype.py): fields, packed words, batches."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from machine import Phenotype, InputError
from machine.phenotype import pack_words, unpack_words, word_bits, BLANK, NEURON, AXON, DENDRITE

from emu_spec import make_phenotype


def test_type_codes():
    assert (BLANK, NEURON, AXON, DENDRITE) == (0, 1, 2, 3)


def test_word_layout_hand_values():
    # documented layout: bits 0..1 type, 2..4 gate, 5..6 sig (2's complement), 7.. acc
    assert word_bits() == 12 and word_bits(6) == 13
    assert int(pack_words(2, 3, -5, -1)) == 2 | (3 << 2) | (3 << 5) | (27 << 7)
    assert int(pack_words(1, 5, 15, 1)) == 1 | (5 << 2) | (1 << 5) | (15 << 7)
    assert int(pack_words(1, 0, -16, 0)) == 1 | (16 << 7)
    t, g, a, s = unpack_words(np.array([2 | (3 << 2) | (3 << 5) | (27 << 7)]))
    assert (int(t[0]), int(g[0]), int(a[0]), int(s[0])) == (2, 3, -5, -1)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 5), st.integers(-16, 15),
                          st.integers(-1, 1)), min_size=1, max_size=20))
def test_word_roundtrip(cells):
    t, g, a, s = (np.array(v) for v in zip(*cells))
    w = pack_words(t, g, a, s)
    assert w.max() < (1 << 12)
    t2, g2, a2, s2 = unpack_words(w)
    assert t2.tolist() == t.tolist() and g2.tolist() == g.tolist()
    assert a2.tolist() == a.tolist() and s2.tolist() == s.tolist()


def test_unpack_rejects_wide_words():
    with pytest.raises(InputError, match="12-bit"):
        unpack_words(np.array([1 << 12]))
    with pytest.raises(InputError):
        unpack_words(np.array([-1]))


def test_phenotype_words_roundtrip_and_grid():
    size = (3, 2, 2)
    ph = make_phenotype(size, {(2, 1, 0): (NEURON, 4, -3, 1), (0, 0, 1): (AXON, 1, 0, -1),
                               (1, 1, 1): (DENDRITE, 5, 0, 1)})
    assert Phenotype.from_words(ph.words()) == ph
    grid = ph.grid("type", 0, size)
    assert grid.shape == (2, 2, 3)                      # (Z, Y, X)
    assert grid[0, 1, 2] == NEURON and grid[1, 0, 0] == AXON and grid[1, 1, 1] == DENDRITE
    assert ph.grid("acc", 0, size)[0, 1, 2] == -3
    assert {k: v.tolist() for k, v in ph.counts().items()} == {"neurons": [1], "axons": [1],
                                                               "dendrites": [1], "blank": [9]}


def test_batch_operations():
    size = (2, 2, 1)
    a = make_phenotype(size, {(0, 0, 0): (NEURON, 0)})
    b = make_phenotype(size, {(1, 1, 0): (AXON, 3, 0, 1)})
    both = Phenotype.concat([a, b, a])
    assert both.n_modules == 3 and both.n_cells == 4
    assert both.module(1) == b and both.module(2) == a
    assert both.select([1]) == b
    assert both.select(np.array([True, False, True])) == Phenotype.concat([a, a])
    c = both.copy()
    c.sig[0, 0] = 1
    assert both.sig[0, 0] == 0 and c != both
    counts = both.counts()
    assert counts["neurons"].tolist() == [1, 0, 1] and counts["axons"].tolist() == [0, 1, 0]
    assert counts["blank"].tolist() == [3, 3, 3]
