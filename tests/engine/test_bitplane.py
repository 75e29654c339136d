"""The bit-parallel signaling state (engine.bitplane) against the golden model
(emulator.SignalState) and the byte kernel (engine.ByteSignalState): random modules of
presets without dual axons, boxes of many shapes (rows and modules that are not whole
words, 1-wide boxes, wrapped and closed faces), bursts, steps, drives, selects, both
neuron-activity modes, threads, concatenation and plain Python (NUMBA_DISABLE_JIT=1)."""

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator
from machine import InputError, Phenotype, random_chromosomes
# ------------------------------------------------------------------------------------------

import engine
from engine.bitplane import BitSignalState
from engine.signaling import ByteSignalState
from engine_cases import (BIT_PRESETS, machines, run_side_by_side, io_config,
                          assert_same_phenotype)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


@settings(max_examples=120, deadline=None)
@given(machines(presets=tuple(BIT_PRESETS), max_size=(9, 5, 4)), st.integers(0, 2 ** 32 - 1))
def test_random_modules_signal_as_the_golden_model(m, seed):
    cfg, segs = m
    res = emulator.grow(cfg, segs)
    run_side_by_side(cfg, res.phenotype, segs, np.random.default_rng(seed), kernel="bits")


@settings(max_examples=50, deadline=None)
@given(machines(presets=tuple(BIT_PRESETS)), st.integers(0, 2 ** 32 - 1))
def test_any_01_starting_state(m, seed):
    """A written phenotype (any type, gates 6 and 7, any acc, sig 0 or 1 on any cell)."""
    cfg, segs = m
    rng = np.random.default_rng(seed)
    B, N = segs.shape
    grown = emulator.grow(cfg, segs).phenotype
    typ = np.where(rng.random((B, N)) < 0.3, rng.integers(0, 4, (B, N)), grown.type).astype(np.uint8)
    gate = np.where(rng.random((B, N)) < 0.3, rng.integers(0, 8, (B, N)), grown.gate).astype(np.uint8)
    acc = rng.integers(-16, 16, (B, N)).astype(np.int8)
    sig = rng.integers(0, 2, (B, N)).astype(np.int8)
    ph = Phenotype.from_words(Phenotype(typ, gate, acc, sig).words(cfg.preset.acc_bits),
                              cfg.preset.acc_bits)
    assert isinstance(engine.SignalState(cfg, ph, segs), BitSignalState)
    run_side_by_side(cfg, ph, segs, rng, n_ops=5, max_steps=5, kernel="bits")


@pytest.mark.parametrize("preset", ["codi-1bit", "codi-1bit-closed", "codi-1bit-wrap-x"])
@pytest.mark.parametrize("size", [(65, 1, 1), (1, 70, 1), (1, 1, 66), (1, 9, 8), (13, 5, 3),
                                  (8, 8, 8), (2, 2, 1)])
def test_shapes_against_golden_and_byte_kernel(preset, size):
    cfg = io_config(BIT_PRESETS[preset], size)
    segs = random_chromosomes(cfg, 5, np.random.default_rng(3), growth_bit_probability=0.35,
                              seed_probability=0.9)
    ph = emulator.grow(cfg, segs).phenotype
    g = emulator.SignalState(cfg, ph, segs)
    b = BitSignalState(cfg, ph, segs)
    r = ByteSignalState(cfg, ph, segs)
    rng = np.random.default_rng(4)
    for k in range(4):
        d = rng.integers(0, 4, (5, cfg.n_inputs))
        want = g.burst(d, 9)
        assert np.array_equal(b.burst(d, 9), want), k
        assert np.array_equal(r.burst(d, 9), want), k
        assert_same_phenotype(b.phenotype(), g.phenotype(), k)
    keep = [4, 0, 0, 2]
    g, b = g.select(keep), b.select(keep)
    d = rng.integers(0, 4, (4, cfg.n_inputs))
    assert np.array_equal(b.burst(d, 6), g.burst(d, 6))
    assert_same_phenotype(b.phenotype(), g.phenotype(), "after select")


@pytest.mark.parametrize("activity", ["fired", "input"])
def test_threads_and_concat_give_the_same_results(activity):
    cfg = io_config("codi-1bit", (10, 9, 6)).replace(neuron_activity=activity)
    segs = random_chromosomes(cfg, 13, np.random.default_rng(6), seed_probability=1.0)
    ph = engine.grow(cfg, segs).phenotype
    g = emulator.SignalState(cfg, ph, segs)
    par = BitSignalState(cfg, ph, segs, parallel=True)
    cat = BitSignalState.concat([BitSignalState(cfg, ph.select(list(range(a, z))), segs[a:z])
                                 for a, z in ((0, 5), (5, 6), (6, 13))])
    rng = np.random.default_rng(7)
    for k in range(3):
        d = rng.integers(0, 3, (13, cfg.n_inputs))
        want = g.burst(d, 11)
        assert np.array_equal(par.burst(d, 11), want), k
        assert np.array_equal(cat.burst(d, 11), want), k
    assert_same_phenotype(par.phenotype(), g.phenotype())
    assert_same_phenotype(cat.phenotype(), g.phenotype())
    assert cat.steps == g.steps


@pytest.mark.parametrize("activity", ["fired", "input"])
def test_chunks_of_modules_cross_over(activity):
    """More modules than a kernel chunk holds (8x8x8: 8 words a module, 32 a chunk), a
    last chunk part-full, serial and threaded, a select of an odd count, the largest drive
    and written acc at both ends of its range (the acc table's edges)."""
    from engine.bitplane import CHUNK_WORDS
    cfg = io_config("codi-1bit", (8, 8, 8)).replace(neuron_activity=activity, drive_max=127)
    B = 2 * (CHUNK_WORDS // 8) + 5
    segs = random_chromosomes(cfg, B, np.random.default_rng(8), seed_probability=1.0)
    grown = emulator.grow(cfg, segs).phenotype
    rng = np.random.default_rng(9)
    acc = rng.choice(np.array([cfg.preset.acc_min, cfg.preset.acc_max, -1, 0, 2, 3], np.int8),
                     grown.acc.shape).astype(np.int8)
    ph = Phenotype(grown.type, grown.gate, acc, grown.sig)
    g = emulator.SignalState(cfg, ph, segs)
    serial, par = BitSignalState(cfg, ph, segs), BitSignalState(cfg, ph, segs, parallel=True)
    assert serial._lay.C * 2 < B
    for k in range(3):
        d = np.where(rng.random((B, cfg.n_inputs)) < 0.5, 127, rng.integers(0, 4, (B, cfg.n_inputs)))
        want = g.burst(d, 7)
        assert np.array_equal(serial.burst(d, 7), want), k
        assert np.array_equal(par.burst(d, 7), want), k
        assert_same_phenotype(serial.phenotype(), g.phenotype(), k)
    assert_same_phenotype(par.phenotype(), g.phenotype())
    keep = rng.integers(0, B, B - 3)
    g, par = g.select(keep), par.select(keep)
    d = rng.integers(0, 128, (keep.size, cfg.n_inputs))
    assert np.array_equal(par.burst(d, 5), g.burst(d, 5))
    assert_same_phenotype(par.phenotype(), g.phenotype(), "after select")


@pytest.mark.parametrize("activity", ["fired", "input"])
def test_quiet_chunks_are_skipped_and_wake_as_the_golden_model(activity):
    """Three full chunks and a part one (8x8x8: 32 modules a chunk), grown, so every sig
    and acc 0: undriven bursts leave every chunk quiet (both rows known 0, nothing read
    again); then drives on the second chunk alone wake it while the others stay skipped,
    then off, then on the others, single steps between: every burst, step and state the
    golden model's, serial and threaded."""
    from engine.bitplane import CHUNK_WORDS
    cfg = io_config("codi-1bit", (8, 8, 8)).replace(neuron_activity=activity, drive_max=127)
    per = CHUNK_WORDS // 8
    B = 3 * per + 5
    segs = random_chromosomes(cfg, B, np.random.default_rng(11), seed_probability=1.0)
    ph = emulator.grow(cfg, segs).phenotype
    g = emulator.SignalState(cfg, ph, segs)
    states = [BitSignalState(cfg, ph, segs), BitSignalState(cfg, ph, segs, parallel=True)]
    none = np.zeros((B, cfg.n_inputs), np.int64)
    second = none.copy()
    second[per:2 * per] = 127
    others = 127 - second
    woke = False
    for k, (d, steps) in enumerate([(none, 6), (none, 3), (second, 9), (second, 1), (none, 12),
                                    (others, 5), (none, 4), (second, 0), (none, 7)]):
        want = g.burst(d, steps)
        for e in states:
            assert np.array_equal(e.burst(d, steps), want), k
            assert_same_phenotype(e.phenotype(), g.phenotype(), k)
            if k < 2:                           # nothing driven yet: every chunk quiet
                assert (e._zero == 1).all() and (e._rest == 1).all(), k
            if k == 3:                          # the first and third chunks stayed quiet
                assert (e._zero[:, [0, 2]] == 1).all()
                woke |= bool(e._rest[1] == 0 or (e._zero[:, 1] == 0).any())
        if k % 3 == 2:
            g.set_drives(d)
            want = np.array(g.step())
            for e in states:
                e.set_drives(d)
                assert np.array_equal(e.step(), want), k
    assert woke and (want != 0).any()


@pytest.mark.parametrize("parallel", [False, True])
def test_chunks_that_fall_quiet_are_zeroed_and_skipped_as_the_golden_model(parallel):
    """Chunks of neuron-free modules with random sig (written, as WRITE_PHENOTYPE would):
    their signals run out along the trees within about 16 steps, module by module, so each
    chunk falls quiet at some step while the row being written still holds its state of two
    steps before; a chunk of grown modules between them, driven now and then.  Every step
    and burst the golden model's, and at the end the quiet chunks are known 0 in both rows."""
    from engine.bitplane import CHUNK_WORDS
    from machine.phenotype import NEURON
    cfg = io_config("codi-1bit", (8, 8, 8)).replace(drive_max=127)
    per = CHUNK_WORDS // 8
    B = 2 * per + 5
    segs = random_chromosomes(cfg, B, np.random.default_rng(12), seed_probability=1.0)
    ph = emulator.grow(cfg, segs).phenotype
    rng = np.random.default_rng(13)
    free = np.ones(B, bool)
    free[per:2 * per] = False                   # the middle chunk keeps its neurons
    typ = np.where(free[:, None] & (ph.type == NEURON), 0, ph.type).astype(np.uint8)
    sig = (free[:, None] & (rng.random(typ.shape) < 0.3)).astype(np.int8)
    start = Phenotype(typ, ph.gate, np.zeros_like(ph.acc), sig)
    g = emulator.SignalState(cfg, start, segs)
    e = BitSignalState(cfg, start, segs, parallel=parallel)
    for k in range(30):
        d = np.where((~free[:, None]) & (rng.random((B, cfg.n_inputs)) < 0.3), 127, 0)
        if k % 2:
            want = g.burst(d, int(k % 4))
            assert np.array_equal(e.burst(d, int(k % 4)), want), k
        else:
            g.set_drives(d)
            e.set_drives(d)
            assert np.array_equal(e.step(), np.array(g.step())), k
        assert_same_phenotype(e.phenotype(), g.phenotype(), k)
    assert not (g.phenotype().sig[free] != 0).any()          # the free chunks did fall quiet
    assert (e._zero[:, [0, 2]] == 1).all()


def test_weight_and_acc_tables_against_the_rule():
    """The kernel's look-up tables against the rule written out: every weight class and
    neighbour pattern, every acc, sum and drive."""
    from engine._bitkernels import weight_sums, weight_class, acc_table, ACC_OFFSET
    sums = weight_sums()
    rng = np.random.default_rng(10)
    for _ in range(300):
        w = rng.integers(-1, 2, 6)
        pos = sum(1 << d for d in range(6) if w[d] == 1)
        neg = sum(1 << d for d in range(6) if w[d] == -1)
        cls = int(weight_class([pos], [neg])[0])
        for x in range(64):
            assert sums[64 * cls + x] == sum(int(w[d]) for d in range(6) if (x >> d) & 1)
    p = io_config("codi-1bit", (2, 2, 1)).preset
    step = acc_table(p.threshold, p.reset_below, p.acc_min, p.acc_max).astype(np.int64)
    for acc in range(-128, 128):
        for s in range(-6, 7):
            for drive in (0, 1, 5, 127):
                a = min(max(acc + s + drive, p.acc_min), p.acc_max)
                f = a > p.threshold
                i = acc + s + drive + ACC_OFFSET
                assert step[i] == 2 * (0 if f or a < p.reset_below else a) + f


def test_auto_choice_and_refusals():
    cfg = io_config("codi-1bit", (4, 4, 2))
    segs = random_chromosomes(cfg, 2, np.random.default_rng(0))
    ph = emulator.grow(cfg, segs).phenotype
    assert isinstance(engine.SignalState(cfg, ph, segs), BitSignalState)
    assert isinstance(engine.SignalState(cfg, ph, segs, kernel="bytes"), ByteSignalState)
    assert isinstance(engine.SignalState(cfg, ph, segs), engine.SignalState)
    sig = ph.sig.copy()
    sig[1, 5] = -1                                 # a written -1: only the byte kernel has it
    odd = Phenotype(ph.type, ph.gate, ph.acc, sig)
    assert isinstance(engine.SignalState(cfg, odd, segs), ByteSignalState)
    msg = "the bit-parallel signaling state needs a preset without dual axons and every sig 0 or 1"
    with pytest.raises(InputError) as e:
        engine.SignalState(cfg, odd, segs, kernel="bits")
    assert str(e.value) == msg
    cho = io_config("cho-song", (4, 4, 2))
    segs = random_chromosomes(cho, 2, np.random.default_rng(0))
    ph = emulator.grow(cho, segs).phenotype
    assert isinstance(engine.SignalState(cho, ph, segs), ByteSignalState)
    with pytest.raises(InputError) as e:
        engine.SignalState(cho, ph, segs, kernel="bits")
    assert str(e.value) == msg
    with pytest.raises(InputError) as e:
        engine.SignalState(cho, ph, segs, kernel="fast")
    assert str(e.value) == "kernel must be one of auto, bits, bytes, not 'fast'"


def test_memory_is_a_few_bits_a_cell():
    cfg = io_config("codi-1bit", (24, 24, 24))
    segs = random_chromosomes(cfg, 2, np.random.default_rng(1))
    ph = engine.grow(cfg, segs).phenotype
    st_ = BitSignalState(cfg, ph, segs)
    # 6 mask bits + 2 sig bits + a byte of type and gate a cell, and the neurons
    assert st_.nbytes() < 2 * (24 ** 3) * (8 / 8 + 1) + 2 * 1000 * 20


_NOJIT = r"""
import numpy as np, emulator, engine
from machine import MachineConfig, random_chromosomes
from engine.bitplane import BitSignalState
for size, preset, act in (((5, 3, 2), "codi-1bit", "fired"), ((65, 1, 1), "codi-1bit", "input")):
    cfg = MachineConfig(size, preset, input_cells=[(0, 0, 0), (2, 0, 0)],
                        channels=[[(1, 0, 0), (3, 0, 0)], [(0, 0, 0)]], neuron_activity=act)
    segs = random_chromosomes(cfg, 3, 2, seed_probability=1.0, growth_bit_probability=0.4)
    ph = emulator.grow(cfg, segs).phenotype
    g = emulator.SignalState(cfg, ph, segs)
    for e in (BitSignalState(cfg, ph, segs), BitSignalState(cfg, ph, segs, parallel=True)):
        assert (e.burst(np.array([[1, 0], [2, 1], [0, 3]]), 6) ==
                emulator.SignalState(cfg, ph, segs).burst(np.array([[1, 0], [2, 1], [0, 3]]), 6)).all()
    e = BitSignalState(cfg, ph, segs).select([2, 0])
    g = g.select([2, 0])
    assert (e.burst(np.ones((2, 2), int), 5) == g.burst(np.ones((2, 2), int), 5)).all()
    assert e.phenotype() == g.phenotype()
print("ok")
"""


def test_plain_python_gives_the_same_results():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    p = subprocess.run([sys.executable, "-c", _NOJIT], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.strip().endswith("ok")
