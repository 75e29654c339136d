"""hdl.formal.spec_cell.SpecCell, the proof's reference, against the golden model's rule.

The cell proof (``host.toolchain.prove``) shows the gateware equal to ``SpecCell`` for every
input; this shows ``SpecCell`` equal to ``emulator.local_rule`` (written separately, in
numpy) on random and extreme cases of the proof's domain, so that the proven reference is
the model's rule and not a second copy of the gateware's mistakes.
"""

import numpy as np
import pytest
from amaranth.sim import Simulator

from emulator.local_rule import OPP, _axon_dirs, _bits, growth_update, signal_emission, signal_update
from machine.presets import get_preset
from hdl.formal.spec_cell import SpecCell

CASES = 600


def domain_cases(preset, n, rng, drive_max):
    """``n`` cases: gates 0..5 (the golden model's range: beyond it ``SpecCell`` alone defines
    the rule), any 2-bit sig (-2..1; half of the
    codi-1bit cases only its signal values 0 and 1, where the spec's OR applies); a third of
    them extreme: every neighbour an axon or a firing neuron with the same extreme sig, so
    that the sums reach their ends."""
    lo = -2
    c = {
        "type": np.arange(n) % 4, "gate": (np.arange(n) // 4) % 6,
        "acc": rng.integers(preset.acc_min, preset.acc_max + 1, n),
        "sig": rng.integers(lo, 2, n), "sign": rng.integers(0, 64, n),
        "n_type": rng.integers(0, 4, (n, 6)), "n_gate": rng.integers(0, 6, (n, 6)),
        "n_sig": rng.integers(lo, 2, (n, 6)), "n_grow": rng.integers(0, 64, (n, 6)),
        "drive": rng.integers(0, drive_max + 1, n), "tick": rng.integers(0, preset.growth_period, n),
    }
    if not preset.dual_axon:
        binary = rng.random(n) < 0.5
        c["sig"][binary] &= 1
        c["n_sig"][binary] &= 1
    ext = rng.random(n) < 1 / 3
    k = int(ext.sum())
    c["n_type"][ext] = rng.choice([1, 2], (k, 1)).repeat(6, 1)
    c["n_sig"][ext] = rng.choice([lo, 1], (k, 1)).repeat(6, 1)
    c["n_gate"][ext] = OPP[np.arange(6)][None, :].repeat(k, 0)      # neurons aiming at us
    c["acc"][ext] = rng.choice([preset.acc_min, preset.acc_max], k)
    c["drive"][ext] = rng.choice([0, drive_max], k)
    return c


def golden(preset, c):
    """The golden model's results: grown type and gate, new acc and sig, the input sum."""
    n = len(c["type"])
    gt, gg = np.empty(n, np.int64), np.empty(n, np.int64)
    for t in range(preset.growth_period):
        sel = c["tick"] == t
        if sel.any():
            gt[sel], gg[sel] = growth_update(preset, t, c["type"][sel], c["gate"][sel],
                                             c["n_type"][sel], c["n_gate"][sel], c["n_grow"][sel])
    acc, sig = signal_update(preset, c["type"], c["gate"], c["acc"], c["sig"], c["sign"],
                             c["n_type"], c["n_gate"], c["n_sig"], c["drive"])
    em = signal_emission(preset, c["n_type"].reshape(-1), c["n_gate"].reshape(-1),
                         c["n_sig"].reshape(-1)).reshape(n, 6, 6)
    inp = em[:, np.arange(6), OPP]
    w = np.where(_bits(c["sign"]), 1, -1) if preset.sign_mask else np.ones((n, 6), np.int64)
    s = np.where(_axon_dirs(preset, c["gate"]), 0, w * inp).sum(1)
    return gt, gg, acc, sig, s


@pytest.mark.parametrize("preset", ["cho-song", "codi-1bit"])
def test_spec_cell_is_the_golden_models_rule(preset):
    p = get_preset(preset)
    drive_bits = 4
    c = domain_cases(p, CASES, np.random.default_rng(20), (1 << drive_bits) - 1)
    want = golden(p, c)
    dut = SpecCell(p, drive_bits)
    got = [np.empty(CASES, np.int64) for _ in range(5)]

    async def bench(ctx):
        for i in range(CASES):
            for f in ("type", "gate", "acc", "sig", "sign", "drive"):
                ctx.set(getattr(dut, f), int(c[f][i]))
            a, d = p.growth_schedule[c["tick"][i]]
            ctx.set(dut.tick_a, int(a))
            ctx.set(dut.tick_d, int(d))
            for k in range(6):
                for f in ("type", "gate", "sig", "grow"):
                    ctx.set(getattr(dut, f"nbr_{f}")[k], int(c[f"n_{f}"][i, k]))
            for arr, sig in zip(got, (dut.grown_type, dut.grown_gate, dut.new_acc, dut.new_sig, dut.s)):
                arr[i] = ctx.get(sig)

    sim = Simulator(dut)
    sim.add_testbench(bench)
    sim.run()
    neuron = c["type"] == 1
    for name, g, w, where in zip(("grown type", "grown gate", "acc", "sig", "input sum"), got, want,
                                 (True, True, True, True, neuron)):
        bad = np.flatnonzero((g != w) & where)
        assert bad.size == 0, f"{preset}: {name} differs from the golden model in case {bad[0]}: " \
                              f"{ {k: v[bad[0]] for k, v in c.items()} }"
    assert (np.abs(want[4][neuron]) >= (8 if p.dual_axon else 10)).any()   # the sums reached far
