"""The golden model's brain run mode: a two-module case worked out by hand (lone neurons,
whose arithmetic is acc + drive, fire above 2), the same semantics checked against the
signaling model driven module by module in the test, and independence of module order."""

import numpy as np
import pytest

import emulator
from emulator.brain import BrainState, run_brain
from machine import MachineConfig, random_chromosomes
from machine.brain import Brain
from machine.chromosome import NS_BIT


def _lone_neuron(name):
    """A 1x1x1 cho-song module: one neuron (NS set, no growth), its cell the input and the
    channel; with drive d its acc grows by d a step and it fires (acc back to 0) above 2."""
    return {"name": name, "size": [1, 1, 1], "preset": "cho-song", "input_cells": [[0, 0, 0]],
            "channels": [[[0, 0, 0]]], "channel_names": ["out"],
            "chromosome": {"segments": [1 << NS_BIT]}}


def _two_neurons(mode="spike", feedback=False):
    conns = [{"from": {"module": "a", "channel": "out"}, "to": {"module": "b", "input": 0}}]
    if mode == "clamp":
        conns[0]["mode"] = "clamp"
    d = {"format": "cbm-brain", "version": 1, "steps": 4,
         "modules": [_lone_neuron("a"), _lone_neuron("b")], "connections": conns,
         "inputs": [{"name": "x", "to": [{"module": "a", "input": 0}]}],
         "outputs": [{"name": "ya", "from": {"module": "a", "channel": "out"}},
                     {"name": "yb", "from": {"module": "b", "channel": "out"}}]}
    return Brain.from_dict(d)


def test_two_lone_neurons_worked_by_hand():
    """x = 3, 0, 1, 0, 0 with 4 signaling steps per brain step.
    step 0: a driven by 3 fires every step: 4; b sees a's value of no step yet: drive 0, 0.
    step 1: a undriven (acc 0): 0; b driven by 1 (a was 4 > 0): acc 1, 2, 3 fires, 1: 1.
    step 2: a driven by 1: acc 1, 2, 3 fires, 1: 1; b undriven (a was 0), acc stays 1: 0.
    step 3: a undriven, acc stays 1: 0; b driven by 1: acc 2, 3 fires, 1, 2: 1.
    step 4: a: 0; b undriven (a was 0), acc stays 2: 0."""
    t = run_brain(_two_neurons(), {"x": [3, 0, 1, 0, 0]}, 5)
    assert t.outputs.tolist() == [[4, 0], [0, 1], [1, 0], [0, 1], [0, 0]]


def test_two_lone_neurons_clamp_worked_by_hand():
    """In clamp mode b's drive is a's value (0..15): step 1 b is driven by 4 and fires on
    every step (4); step 3 by 1: acc 1, 2, 3 fires, 1 (1)."""
    t = run_brain(_two_neurons("clamp"), {"x": [3, 0, 1, 0]}, 4)
    assert t.outputs.tolist() == [[4, 0], [0, 4], [1, 0], [0, 1]]


def test_two_modules_against_their_signaling_states_by_hand():
    """Two random modules, a.c0 -> b input 0 (spike, level 2), b.c0 -> a input 1 (clamp;
    a feedback loop), the external input on a's input 0: the test drives one
    ``emulator.SignalState`` per module itself, step by step from the previous values."""
    rng = np.random.default_rng(7)
    cfgs = {"a": MachineConfig((3, 3, 2), "cho-song", input_cells=[(0, 0, 0), (2, 2, 1)],
                               channels=[[(0, 0, 0), (1, 1, 1), (2, 1, 1)]], drive_max=7),
            "b": MachineConfig((4, 2, 3), "codi-1bit", input_cells=[(0, 0, 0)],
                               channels=[[(0, 0, 0), (2, 0, 2)], [(0, 0, 0), (0, 0, 2)]])}
    segs = {}
    for n, cfg in cfgs.items():
        s = random_chromosomes(cfg, 1, rng, seed_probability=0.8)[0]
        for c in cfg.input_cells:
            s[cfg.box.index(*c)] |= 1 << NS_BIT
        segs[n] = s
    mods = [{"name": n, **{k: v for k, v in cfg.to_dict().items() if k != "preset"},
             "preset": cfg.preset.name, "chromosome": {"segments": [int(v) for v in segs[n]]}}
            for n, cfg in cfgs.items()]
    brain = Brain.from_dict({
        "format": "cbm-brain", "version": 1, "steps": 5, "modules": mods,
        "connections": [
            {"from": {"module": "a", "channel": "ch0"}, "to": {"module": "b", "input": [0, 0, 0]}, "level": 2},
            {"from": {"module": "b", "channel": "ch0"}, "to": {"module": "a", "input": 1}, "mode": "clamp"}],
        "inputs": [{"name": "x", "to": [{"module": "a", "input": 0}]}],
        "outputs": [{"name": "y", "from": {"module": "b", "channel": "ch1"}},
                    {"name": "z", "from": {"module": "a", "channel": "ch0"}}]})
    x = rng.integers(0, 8, 15)
    trace = run_brain(brain, {"x": [int(v) for v in x]}, 15, channels=True)
    st = {n: emulator.SignalState(cfg, emulator.grow(cfg, segs[n]).phenotype, segs[n])
          for n, cfg in cfgs.items()}
    a_prev, b_prev = np.zeros(1, np.int64), np.zeros(2, np.int64)
    want = []
    for t in range(15):
        da = [int(x[t]), min(max(int(b_prev[0]), 0), 7)]
        db = [2 if a_prev[0] > 0 else 0]
        a_now, b_now = st["a"].burst([da], 5)[0], st["b"].burst([db], 5)[0]
        want.append([b_now[1], a_now[0]])
        a_prev, b_prev = a_now, b_now
    assert trace.outputs.tolist() == want
    assert trace.channels[0].shape == (15, 1) and trace.channels[1].shape == (15, 2)
    # the case is alive: both modules' outputs vary, and the feedback reaches a
    assert len({w[0] for w in want}) > 1 and len({w[1] for w in want}) > 1
    assert any(b_prev > 0 for b_prev in trace.channels[1][:, 0])


@pytest.mark.parametrize("seed", [1, 2])
def test_module_order_does_not_matter(seed):
    """The same brain with its modules listed in another order gives the same outputs."""
    from brain_cases import random_brain_dict, random_inputs
    d = random_brain_dict(seed)
    brain = Brain.from_dict(d)
    x = random_inputs(brain, 8, np.random.default_rng(seed))
    d2 = dict(d, modules=d["modules"][::-1])
    np.testing.assert_array_equal(run_brain(Brain.from_dict(d2), x, 8).outputs,
                                  run_brain(brain, x, 8).outputs)


def test_state_holds_every_module():
    st = BrainState(_two_neurons())
    run_brain(st.brain, {"x": 3}, 1, state=st)
    ph = st.phenotypes()
    assert [p.n_modules for p in ph] == [1, 1] and st.brain_steps == 1
    assert int(ph[0].acc[0, 0]) == 0 and int(ph[0].sig[0, 0]) == 1     # a fired on the last step


def test_the_documented_example(tmp_path):
    """docs/brain.md's complete brain file reads and gives its worked table."""
    import re
    from machine import Chromosome
    from repo_paths import REPO
    text = (REPO / "docs" / "brain.md").read_text()
    doc = re.search(r"```json\n(\{\n \"format\": \"cbm-brain\".*?)```", text, re.S).group(1)
    (tmp_path / "two.json").write_text(doc)
    Chromosome(np.array([1 << NS_BIT]), (1, 1, 1), "cho-song").save(tmp_path / "b.json")
    brain = Brain.load(tmp_path / "two.json")
    assert brain.modules[1].chromosome == "b.json" and brain.description == "two lone neurons in a chain"
    t = run_brain(brain, {"x": [3, 0, 1, 0, 0]}, 5)
    assert t.outputs[:, 0].tolist() == [4, 0, 1, 0, 0] and t.outputs[:, 1].tolist() == [0, 1, 0, 1, 0]
