"""Compiled signaling (engine.SignalState) against the golden model (emulator.SignalState):
random grown modules, drives, bursts, single steps and selects, every result compared."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator
from machine import MachineConfig, Phenotype, random_chromosomes, InputError
# ------------------------------------------------------------------------------------------

import engine
from engine_cases import (PRESETS, machines, run_side_by_side, io_config,
                          assert_same_phenotype)


@settings(max_examples=150, deadline=None)
@given(machines(), st.integers(0, 2 ** 32 - 1))
def test_random_modules_signal_as_the_golden_model(m, seed):
    cfg, segs = m
    res = emulator.grow(cfg, segs)
    run_side_by_side(cfg, res.phenotype, segs, np.random.default_rng(seed))


@settings(max_examples=60, deadline=None)
@given(machines(), st.integers(0, 2 ** 32 - 1))
def test_any_starting_state(m, seed):
    """A phenotype written from words (any acc, sig -2..1 on any cell type, gates 6 and 7)
    runs as on the golden model, including the switch to the fast encoding."""
    cfg, segs = m
    rng = np.random.default_rng(seed)
    B, N = segs.shape
    grown = emulator.grow(cfg, segs).phenotype
    typ = np.where(rng.random((B, N)) < 0.2, rng.integers(0, 4, (B, N)), grown.type).astype(np.uint8)
    gate = np.where(rng.random((B, N)) < 0.2, rng.integers(0, 8, (B, N)), grown.gate).astype(np.uint8)
    acc = rng.integers(-16, 16, (B, N)).astype(np.int8)
    sig = rng.integers(-2, 2, (B, N)).astype(np.int8)
    pick = rng.random()
    if pick < 0.3:                          # canonical: neurons 0/1, wires -1..1
        sig = np.where(typ == 1, sig & 1, np.clip(sig, -1, 1)).astype(np.int8)
    elif pick < 0.6:                        # 0/1 everywhere
        sig = (sig & 1).astype(np.int8)
    words = Phenotype(typ, gate, acc, sig).words(cfg.preset.acc_bits)
    ph = Phenotype.from_words(words, cfg.preset.acc_bits)
    run_side_by_side(cfg, ph, segs, rng, n_ops=5, max_steps=4)


@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("size", [(1, 1, 1), (2, 1, 1), (1, 2, 3), (2, 2, 2), (3, 1, 1)])
def test_tiny_boxes(preset, size):
    cfg = io_config(preset, size)
    segs = random_chromosomes(cfg, 12, np.random.default_rng(1), growth_bit_probability=0.5,
                              seed_probability=1.0)
    res = emulator.grow(cfg, segs)
    run_side_by_side(cfg, res.phenotype, segs, np.random.default_rng(2), n_ops=8)


@pytest.mark.parametrize("preset,size,B", [("cho-song", (8, 8, 8), 100), ("codi-1bit", (24, 24, 24), 1),
                                           ("codi-1bit", (16, 16, 16), 3), ("cho-song", (12, 10, 7), 3),
                                           ("cho-song-wrap", (9, 7, 5), 4), ("codi-1bit-closed", (10, 9, 8), 2)])
def test_larger_boxes(preset, size, B):
    cfg = io_config(preset, size)
    segs = random_chromosomes(cfg, B, np.random.default_rng(4))
    res = emulator.grow(cfg, segs)
    g = emulator.SignalState(cfg, res.phenotype, segs)
    e = engine.SignalState(cfg, res.phenotype, segs)
    rng = np.random.default_rng(5)
    for k in range(3):
        d = rng.integers(0, 3, (B, cfg.n_inputs))
        assert np.array_equal(e.burst(d, 30), g.burst(d, 30)), k
        assert_same_phenotype(e.phenotype(), g.phenotype(), k)
    keep = rng.integers(0, B, B + 2)
    g, e = g.select(keep), e.select(keep)
    d = rng.integers(0, 3, (B + 2, cfg.n_inputs))
    assert np.array_equal(e.burst(d, 20), g.burst(d, 20))
    assert_same_phenotype(e.phenotype(), g.phenotype(), "after select")


def test_a_long_burst_equals_many_short_ones():
    cfg = io_config("cho-song", (6, 6, 6))
    segs = random_chromosomes(cfg, 5, np.random.default_rng(8), seed_probability=0.1)
    ph = engine.grow(cfg, segs).phenotype
    a = engine.SignalState(cfg, ph, segs)
    b = engine.SignalState(cfg, ph, segs)
    d = np.ones((5, cfg.n_inputs), np.int64)
    total = sum(b.burst(d, 1) for _ in range(50))
    assert np.array_equal(a.burst(d, 50), total)
    assert a.phenotype() == b.phenotype()


def test_select_keeps_drives_and_state():
    cfg = io_config("codi-1bit", (8, 8, 4))
    segs = random_chromosomes(cfg, 4, np.random.default_rng(9))
    ph = emulator.grow(cfg, segs).phenotype
    g = emulator.SignalState(cfg, ph, segs)
    e = engine.SignalState(cfg, ph, segs)
    d = np.random.default_rng(1).integers(0, 4, (4, cfg.n_inputs))
    g.burst(d, 7)
    e.burst(d, 7)
    for keep in (np.array([True, False, True, True]), [3, 3, 0], [], np.array([1])):
        g2, e2 = g.select(keep), e.select(keep)
        for _ in range(3):                  # steps with the drives set before the select
            assert np.array_equal(e2.step(), np.array(g2.step()))
        assert_same_phenotype(e2.phenotype(), g2.phenotype(), keep)
    assert_same_phenotype(e.phenotype(), g.phenotype(), "the original is unchanged")


def test_no_inputs_no_channels_empty_batch():
    cfg = MachineConfig((4, 3, 2), "cho-song")
    segs = random_chromosomes(cfg, 3, np.random.default_rng(2), seed_probability=0.3)
    ph = emulator.grow(cfg, segs).phenotype
    e = engine.SignalState(cfg, ph, segs)
    g = emulator.SignalState(cfg, ph, segs)
    assert e.burst(np.zeros((3, 0)), 5).shape == (3, 0)
    g.burst(np.zeros((3, 0)), 5)
    assert_same_phenotype(e.phenotype(), g.phenotype())
    e0, g0 = e.select([]), g.select([])
    assert e0.n_modules == 0
    assert np.array_equal(e0.burst(np.zeros((0, 0)), 3), g0.burst(np.zeros((0, 0)), 3))
    assert_same_phenotype(e0.phenotype(), g0.phenotype())


# --- bad input: the same errors and messages as the golden model ---------------------------

def _pair():
    cfg = io_config("cho-song", (3, 3, 3)).replace(drive_max=3)
    segs = random_chromosomes(cfg, 2, np.random.default_rng(0))
    ph = emulator.grow(cfg, segs).phenotype
    return cfg, emulator.SignalState(cfg, ph, segs), engine.SignalState(cfg, ph, segs)


BAD_DRIVES = [np.full((2, 9), 4), np.full((2, 9), -1), np.zeros((3, 9)), np.zeros((2, 8)),
              np.zeros(8), np.full((2, 9), 0.5), np.full((2, 9), np.nan), [["a"] * 9] * 2,
              np.zeros((2, 9, 1)), np.full((2, 9), 1 + 0j), "drives", None]
BAD_STEPS = [-1, 1.0, True, "3", None, np.float64(2)]


@pytest.mark.parametrize("drives", BAD_DRIVES, ids=range(len(BAD_DRIVES)))
def test_bad_drives_raise_as_the_golden_model(drives):
    _, g, e = _pair()
    for call in (lambda st: st.burst(drives, 2), lambda st: st.set_drives(drives)):
        with pytest.raises(Exception) as want:
            call(g)
        with pytest.raises(Exception) as got:
            call(e)
        assert type(got.value) is type(want.value)
        assert str(got.value) == str(want.value)


@pytest.mark.parametrize("steps", BAD_STEPS, ids=range(len(BAD_STEPS)))
def test_bad_steps_raise_as_the_golden_model(steps):
    cfg, g, e = _pair()
    d = np.zeros((2, cfg.n_inputs))
    with pytest.raises(InputError) as want:
        g.burst(d, steps)
    with pytest.raises(InputError) as got:
        e.burst(d, steps)
    assert str(got.value) == str(want.value)


def test_accepted_drive_forms_match():
    """Forms the golden model accepts (bools, integral floats, one row broadcast)."""
    cfg, g, e = _pair()
    for d in (np.ones((2, 9), bool), np.full((2, 9), 2.0), np.arange(9) % 4, [1] * 9,
              np.full((2, 9), 3, np.uint8)):
        assert np.array_equal(e.burst(d, 3), g.burst(d, 3))
        assert_same_phenotype(e.phenotype(), g.phenotype())
