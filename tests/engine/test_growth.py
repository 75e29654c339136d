"""Compiled growth (engine.grow) against the golden model (emulator.grow)."""

import numpy as np
import pytest
from hypothesis import given, settings

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator
from machine import MachineConfig, random_chromosomes, ChromosomeError
# ------------------------------------------------------------------------------------------

import engine
from engine_cases import PRESETS, MAIN_PRESETS, machines, assert_same_growth


@settings(max_examples=150, deadline=None)
@given(machines())
def test_random_boxes_grow_as_the_golden_model(m):
    cfg, segs = m
    assert_same_growth(engine.grow(cfg, segs), emulator.grow(cfg, segs), cfg)


@settings(max_examples=40, deadline=None)
@given(machines(max_modules=1))
def test_one_chromosome_grows_as_a_batch_of_one(m):
    cfg, segs = m
    got = engine.grow(cfg, segs[0])
    assert got.phenotype.n_modules == 1
    assert_same_growth(got, emulator.grow(cfg, segs[0]), cfg)


@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("size", [(1, 1, 1), (2, 1, 1), (1, 2, 1), (2, 2, 2), (1, 1, 7)])
def test_tiny_boxes(preset, size):
    cfg = MachineConfig(size, PRESETS[preset])
    segs = random_chromosomes(cfg, 16, np.random.default_rng(7), growth_bit_probability=0.5,
                              seed_probability=1.0)
    assert_same_growth(engine.grow(cfg, segs), emulator.grow(cfg, segs), (preset, size))


@pytest.mark.parametrize("preset,size,B", [("cho-song", (12, 10, 7), 3), ("codi-1bit", (16, 16, 16), 2),
                                           ("codi-1bit", (24, 24, 24), 1), ("cho-song", (8, 8, 8), 40),
                                           ("cho-song-wrap", (9, 7, 5), 3), ("codi-1bit-dense", (10, 6, 6), 3)])
def test_larger_boxes(preset, size, B):
    cfg = MachineConfig(size, PRESETS[preset])
    segs = random_chromosomes(cfg, B, np.random.default_rng(11))
    assert_same_growth(engine.grow(cfg, segs), emulator.grow(cfg, segs), (preset, size))


@pytest.mark.parametrize("preset", MAIN_PRESETS)
def test_every_tick_limit(preset):
    """Growth cut off at every tick count: same phenotype, ticks and stable flags."""
    base = MachineConfig((7, 6, 5), preset)
    segs = random_chromosomes(base, 6, np.random.default_rng(3), seed_probability=0.3)
    longest = int(emulator.grow(base, segs).ticks.max())
    for t in range(1, longest + 2):
        cfg = base.replace(max_growth_ticks=t)
        assert_same_growth(engine.grow(cfg, segs), emulator.grow(cfg, segs), t)


def test_each_module_stops_at_its_own_tick():
    cfg = MachineConfig((8, 8, 8), "cho-song")
    segs = random_chromosomes(cfg, 30, np.random.default_rng(5))
    res = engine.grow(cfg, segs)
    assert len(set(res.ticks.tolist())) > 1 and res.stable.all()
    for b in (0, 7, 29):                    # a module alone grows the same and takes as long
        one = engine.grow(cfg, segs[b])
        assert int(one.ticks[0]) == int(res.ticks[b])
        assert np.array_equal(one.phenotype.type[0], res.phenotype.type[b])


def test_empty_batch():
    cfg = MachineConfig((3, 3, 3), "codi-1bit")
    segs = np.zeros((0, cfg.n_cells), np.uint16)
    assert_same_growth(engine.grow(cfg, segs), emulator.grow(cfg, segs))


@pytest.mark.parametrize("bad", [
    np.zeros(5, np.uint16), np.zeros((2, 3, 4), np.uint16), np.full(27, 1 << 7, np.int64),
    np.full(27, -1), np.zeros(27, float), ["a"] * 27, np.zeros((2, 26), np.uint16)])
def test_bad_segments_raise_as_the_golden_model(bad):
    cfg = MachineConfig((3, 3, 3), "cho-song")
    with pytest.raises(ChromosomeError) as want:
        emulator.grow(cfg, bad)
    with pytest.raises(ChromosomeError) as got:
        engine.grow(cfg, bad)
    assert str(got.value) == str(want.value)
