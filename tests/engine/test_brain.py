"""A brain on the compiled engine (modules batched by configuration) against the golden
model (module by module): random brains, both presets, feedback loops and fan-in, the
example brain; outputs, every channel, growth and final states identical."""

import numpy as np
import pytest

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator.brain as golden
from machine.brain import Brain
# ------------------------------------------------------------------------------------------

import engine.brain as compiled
from brain_cases import random_brain_dict, random_inputs
from repo_paths import BRAINS


def _same_run(brain, inputs, n_steps):
    g, e = golden.BrainState(brain), compiled.BrainState(brain)
    tg = golden.run_brain(brain, inputs, n_steps, channels=True, state=g)
    te = compiled.run_brain(brain, inputs, n_steps, channels=True, state=e)
    np.testing.assert_array_equal(te.outputs, tg.outputs)
    assert te.outputs.shape == (n_steps, len(brain.outputs))
    for a, b in zip(te.channels, tg.channels):
        np.testing.assert_array_equal(a, b)
    for ge, gg in zip(e.growth, g.growth):
        assert ge.phenotype == gg.phenotype
        np.testing.assert_array_equal(ge.ticks, gg.ticks)
    for pe, pg in zip(e.phenotypes(), g.phenotypes()):
        assert pe == pg
    return tg


@pytest.mark.parametrize("seed", range(16))
def test_random_brains_run_as_on_the_golden_model(seed):
    brain = Brain.from_dict(random_brain_dict(seed))
    rng = np.random.default_rng(seed)
    _same_run(brain, random_inputs(brain, 12, rng), 12)


def test_the_random_brains_exercise_what_they_should():
    """Across the seeds above: both presets, batches of several modules, feedback loops,
    fan-in, both drive modes and activity that reaches the outputs."""
    presets, batched, loops, fan_in, modes, active = set(), 0, 0, 0, set(), 0
    for seed in range(16):
        brain = Brain.from_dict(random_brain_dict(seed))
        presets |= {m.config.preset.name for m in brain.modules}
        batched += any(len(ms) > 1 for _, ms in compiled.config_groups(brain))
        edges = {(c.source, c.target) for c in brain.connections}
        loops += any(s == t or (t, s) in edges for s, t in edges)
        fan_in += any(sum(c.target == m for c in brain.connections) > 1 for m in range(len(brain.modules)))
        modes |= {c.mode.value for c in brain.connections}
        t = compiled.run_brain(brain, random_inputs(brain, 12, np.random.default_rng(seed)), 12,
                               channels=True)
        active += any((ch != 0).any() for ch in t.channels)
    assert presets == {"cho-song", "codi-1bit"}
    assert modes == {"spike", "clamp"}
    assert min(batched, loops, fan_in) >= 4 and active >= 10, (batched, loops, fan_in, active)


def test_the_example_brain_runs_as_on_the_golden_model():
    brain = Brain.load(BRAINS / "loop3.json")
    inputs = brain.load_inputs(BRAINS / "loop3.inputs.json", 48)
    t = _same_run(brain, inputs, 48)
    assert (t.outputs > 0).any(axis=0).all()          # every output fires at some step


def test_a_run_continues_where_it_stopped():
    brain = Brain.from_dict(random_brain_dict(3))
    x = random_inputs(brain, 10, np.random.default_rng(0))
    whole = compiled.run_brain(brain, x, 10).outputs
    st = compiled.BrainState(brain)
    first = compiled.run_brain(brain, x[:4], 4, state=st).outputs
    rest = compiled.run_brain(brain, x[4:], 6, state=st).outputs
    np.testing.assert_array_equal(np.concatenate([first, rest]), whole)
