"""Every committed golden vector case (emulator/sim_vectors/) replays on the compiled engine: the
phenotype after every growth tick and every signaling step, the tick count, and the
channel sums of every burst."""

import os

import numpy as np
import pytest

# --- golden-model names (kept in one block) ---------------------------------------------
from emulator.vectors import load_vectors
# ------------------------------------------------------------------------------------------

import engine

VECTORS = os.path.join(os.path.dirname(__file__), "..", "..", "emulator", "sim_vectors")
CASES = load_vectors(VECTORS)


def test_the_set_covers_both_presets_wrap_and_a_tick_limit():
    assert {c.config.preset.name for c in CASES} >= {"cho-song", "codi-1bit"}
    assert any(c.config.preset.wrap_x for c in CASES)
    assert any(not c.stable for c in CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case_replays_on_the_engine(case):
    cfg = case.config
    acc_bits = cfg.preset.acc_bits
    segs = case.segments
    res = engine.grow(cfg, segs)
    assert (int(res.ticks[0]), bool(res.stable[0])) == (case.ticks, case.stable)
    # the state after every growth tick: growth cut off at that tick
    for t in range(1, case.ticks + 1):
        words = engine.grow(cfg.replace(max_growth_ticks=t), segs).phenotype.words(acc_bits)[0]
        assert np.array_equal(words, case.growth_words[t - 1]), f"after growth tick {t}"
    assert np.array_equal(res.phenotype.words(acc_bits)[0], case.growth_words[-1])
    # signaling, step by step (the state after every step) and burst by burst (channel sums)
    by_step = engine.SignalState(cfg, res.phenotype, segs[None])
    by_burst = engine.SignalState(cfg, res.phenotype, segs[None])
    s = 0
    for k, b in enumerate(case.bursts):
        by_step.set_drives(np.array([b.drives]))
        sums = np.zeros(cfg.n_channels, np.int64)
        for _ in range(b.steps):
            by_step.step()
            ph = by_step.phenotype()
            assert np.array_equal(ph.words(acc_bits)[0], case.signal_words[s]), f"after step {s + 1}"
            for c in range(cfg.n_channels):
                sums[c] += int(ph.sig[0, cfg.channel_indices(c)].sum())
            s += 1
        assert sums.tolist() == b.channels, f"burst {k} (stepped)"
        got = by_burst.burst(np.array([b.drives]), b.steps)
        assert got.shape == (1, cfg.n_channels)
        assert got[0].tolist() == b.channels, f"burst {k}"
    assert s == case.total_steps
    assert by_burst.phenotype() == by_step.phenotype()
