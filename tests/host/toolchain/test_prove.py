"""host.toolchain.prove and ``cbm prove``: the formal proofs hold, and fail on planted bugs
with a counterexample in words.

The default run proves two cell configurations (the machine's default, cho-song with two
rule stages, and codi-1bit under neuron activity "input") and one window, and plants a bug of each kind to show that a proof can fail and
what it then says; the slow run proves everything ``cbm prove --windows thorough`` does,
plus a custom preset and the widest drive.
"""

import json

import pytest
from amaranth.lib.data import StructLayout

from host.commands.cli import main as cbm
from host.toolchain import prove

import hdl.cell
import hdl.window

CUSTOM = prove.get_preset("cho-song").replace(
    name="custom", wrap_x=True, growth_schedule=((True, False), (False, True), (True, True)),
    seed_lattice=(2, 1, 1), threshold=1, reset_below=-4, acc_bits=6)


def proven(proofs):
    results = prove.prove(proofs, jobs=2)
    assert [r.name for r in results] == [p.name for p in proofs]
    return results


# --- the proofs hold ----------------------------------------------------------------------

def test_the_default_cell_rule_and_a_window_are_proven():
    proofs = (prove.cell_proofs(["cho-song"], ["fired"], [2])
              + prove.cell_proofs(["codi-1bit"], ["input"], [2])
              + prove.window_proofs([((4, 2, 2), 2, (True, True))]))
    for r in proven(proofs):
        assert r.proven, r.counterexample


@pytest.mark.slow
@pytest.mark.parametrize("proof", prove.cell_proofs() + prove.cell_proofs(drive_bits=[1, 7], stages=[0, 3])
                         + prove.cell_proofs([CUSTOM]), ids=lambda p: p.name)
def test_every_cell_rule_is_proven(proof):
    r, = prove.prove([proof])
    assert r.proven, r.counterexample


@pytest.mark.slow
@pytest.mark.parametrize("proof", prove.window_proofs(prove.THOROUGH_WINDOW_BOXES), ids=lambda p: p.name)
def test_every_window_is_proven(proof):
    r, = prove.prove([proof])
    assert r.proven, r.counterexample


# --- planted bugs fail, with a counterexample ---------------------------------------------

def _flipped_compare(raw, bound, lo, hi):
    """``hdl.cell._sat_compare`` with its comparison off by one."""
    from amaranth import Const
    if bound <= lo:
        return Const(1)
    if bound > hi:
        return Const(0)
    return raw > bound


def _skip_acc_register_of_own(reg):
    """``_Cuts.reg`` that forgets the ``acc`` cut's register of the cell's own state."""
    def patched(self, name, value, shape):
        if name == "acc" and isinstance(shape, StructLayout):
            return value
        return reg(self, name, value, shape)
    return patched


@pytest.mark.parametrize("plant, preset, stages, outputs", [
    (lambda mp: mp.setattr(hdl.cell, "_sat_compare", _flipped_compare), "cho-song", 2,
     "signal_next."),
    (lambda mp: mp.setattr(hdl.cell, "_sat_compare", _flipped_compare), "codi-1bit", 1,
     "signal_next."),
    (lambda mp: mp.setattr(hdl.cell._Cuts, "reg", _skip_acc_register_of_own(hdl.cell._Cuts.reg)),
     "cho-song", 3, "next."),
], ids=["threshold-cho-song", "threshold-codi-1bit", "pipeline-register-skipped"])
def test_a_planted_cell_bug_fails_with_the_cells_inputs(monkeypatch, plant, preset, stages, outputs):
    plant(monkeypatch)
    r, = prove.prove(prove.cell_proofs([preset], ["fired"], [stages]))
    assert not r.proven
    text = r.counterexample
    assert text.startswith("the cell: ")
    for d in prove.DIRECTIONS:
        assert f"nbr {d}: " in text
    assert "drive " in text and "signal " in text
    assert outputs in text.splitlines()[-1]


def test_a_planted_window_bug_fails_naming_the_cell_and_direction(monkeypatch):
    taps = hdl.window.window_taps

    def off_by_one(size, lanes, wrap):
        t = taps(size, lanes, wrap)
        t["n"] += 1                                       # +y taken one word late
        return t
    monkeypatch.setattr(hdl.window, "window_taps", off_by_one)
    r, = prove.prove(prove.window_proofs([((4, 2, 2), 4, (False, False))]))
    assert not r.proven
    assert "its +y (N) neighbour is not" in r.counterexample


# --- the command ------------------------------------------------------------------------

def test_cbm_prove_prints_each_proof_and_writes_json(tmp_path, capsys):
    out = tmp_path / "proofs.json"
    rc = cbm(["prove", "--preset", "codi-1bit", "--activity", "input", "--stages", "1",
              "--windows", "none", "--jobs", "1", "--json", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "proven  cell rule, codi-1bit, neuron activity input, 1 stage, 4-bit drive" in text
    assert "proven 1 of 1" in text
    doc = json.loads(out.read_text())
    assert [r["proven"] for r in doc["results"]] == [True]


@pytest.mark.parametrize("argv, message", [
    (["--stages", "4"], "stages must be"),
    (["--stages", "x"], "--stages must be an integer"),
    (["--preset", "nope"], "unknown preset 'nope'"),
    (["--activity", "loud"], "neuron_activity must be one of fired, input"),
    (["--windows", "all"], "--windows must be one of default, thorough, none"),
    (["--jobs", "0"], "--jobs must be at least 1"),
    (["--no-cell", "--windows", "none"], "nothing to prove"),
    (["--drive-bits", "8"], "drive_bits must be"),
])
def test_cbm_prove_refuses_bad_options_in_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "proofs.json"
    rc = cbm(["prove", *argv, "--json", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and message in err
    assert not out.exists()
