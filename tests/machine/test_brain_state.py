"""machine.brain_state: a grown brain written and read back, and every refusal."""

import json

import numpy as np
import pytest

import emulator.brain
from machine.brain import Brain
from machine.brain_state import brain_digest, load_brain_state, save_brain_state
from machine.errors import FileFormatError
from machine.files import read_npz, write_npz
from repo_paths import BRAINS


@pytest.fixture(scope="module")
def brain():
    return Brain.load(BRAINS / "loop3.json")


@pytest.fixture(scope="module")
def growth(brain):
    return emulator.brain.BrainState(brain).growth


def test_a_state_reads_back_as_the_growth_it_was_written_from(tmp_path, brain, growth):
    path = tmp_path / "grown.npz"
    save_brain_state(path, brain, growth)
    back = load_brain_state(path, brain)
    for a, b in zip(growth, back):
        for f in ("type", "gate", "acc", "sig"):
            assert np.array_equal(getattr(a.phenotype, f), getattr(b.phenotype, f)), f
        assert a.ticks.tolist() == b.ticks.tolist() and a.stable.tolist() == b.stable.tolist()
    # the same brain and growth: the same bytes
    save_brain_state(tmp_path / "again.npz", brain, growth)
    assert (tmp_path / "again.npz").read_bytes() == path.read_bytes()


def test_a_brain_started_from_its_state_runs_as_one_grown_afresh(brain, growth):
    inputs = brain.load_inputs(BRAINS / "loop3.inputs.json", 20)
    fresh = emulator.brain.run_brain(brain, inputs, 20)
    started = emulator.brain.run_brain(brain, inputs, 20, state=emulator.brain.BrainState(brain, growth))
    assert np.array_equal(fresh.outputs, started.outputs)


def _edit(path, meta=None, words=None):
    m, arrays = read_npz(path, "brain state", ["words"], limit=1 << 24)
    if meta:
        meta(m)
    w = arrays["words"] if words is None else words(arrays["words"].copy())
    write_npz(path, m, words=w)


@pytest.mark.parametrize("edit, words", [
    (lambda p: _edit(p, meta=lambda m: m.update(format="cbm-other")), "is not a brain state file"),
    (lambda p: _edit(p, meta=lambda m: m.update(version=2)), "unsupported brain state version 2"),
    (lambda p: _edit(p, meta=lambda m: m.update(brain="0" * 64)), "was grown from another brain"),
    (lambda p: _edit(p, meta=lambda m: m["ticks"].pop()), "ticks or stable flags do not fit"),
    (lambda p: _edit(p, words=lambda w: w[:-1]), "'words' must be 344 integers"),
    (lambda p: _edit(p, words=lambda w: np.where(np.arange(w.size) == 3, 1 << 13, w).astype(w.dtype)),
     "module 'left''s words are not 12-bit state words"),
    (lambda p: _edit(p, words=lambda w: np.where(np.arange(w.size) == 70, 7 << 2, w).astype(w.dtype)),
     "module 'right' holds a gate beyond 5"),
    (lambda p: p.write_bytes(b"not a zip"), "is corrupt or truncated"),
])
def test_a_bad_state_is_one_error_naming_the_file(tmp_path, brain, growth, edit, words):
    path = tmp_path / "grown.npz"
    save_brain_state(path, brain, growth)
    edit(path)
    with pytest.raises(FileFormatError) as e:
        load_brain_state(path, brain)
    assert str(path) in str(e.value) and words in str(e.value), str(e.value)


def test_an_edited_brain_no_longer_matches_its_state(tmp_path, brain, growth):
    save_brain_state(tmp_path / "grown.npz", brain, growth)
    d = json.loads((BRAINS / "loop3.json").read_text())
    d["connections"][0]["level"] = 2
    (tmp_path / "loop3-hub.json").write_text((BRAINS / "loop3-hub.json").read_text())
    (tmp_path / "edited.json").write_text(json.dumps(d))
    edited = Brain.load(tmp_path / "edited.json")
    assert brain_digest(edited) != brain_digest(brain)
    with pytest.raises(FileFormatError, match="grown from another brain"):
        load_brain_state(tmp_path / "grown.npz", edited)
