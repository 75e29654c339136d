"""hdl.sweep: single passes against the whole-box reference built from the local rule.

- Signaling passes start from random phenotypes written with WRITE_PHENOTYPE (any type,
  gate, accumulator and sig at every cell, not only grown ones), every cell an input with
  its own random drive; each pass must equal ``emulator.local_rule.reference_signal_step``.
- Growth with ``max_growth_ticks = t`` stops after exactly ``t`` ticks; the phenotype must
  equal tick ``t`` of ``reference_grow``'s history (seed initialisation on tick 0, every
  growth-schedule phase, the change detection when it stops early).
- A pass takes exactly ``machine.timing.Timing.pass_period`` cycles.
"""

import numpy as np
import pytest

from machine import MachineConfig, Phenotype, random_chromosomes
from emulator.local_rule import reference_grow, reference_signal_step
from hdl.machine import Machine
from host.device.sim_driver import peek_phenotype, simulate
from machine import Design
from gateware_check import chromosomes_for

GEOMETRIES = [
    ((4, 3, 2), "cho-song", 1),
    ((4, 3, 2), "codi-1bit", 2),
    ((6, 4, 3), "codi-1bit", 3),
    ((2, 5, 3), "cho-song", 2),
    ((8, 4, 2), "codi-1bit", 4),
]


def random_phenotype(cfg, rng):
    p = cfg.preset
    N = cfg.n_cells
    t = rng.integers(0, 4, N)
    g = rng.integers(0, 6, N)
    acc = np.where(t == 1, rng.integers(p.acc_min, p.acc_max + 1, N), 0)
    sig = rng.integers(-1, 2, N) if not p.sign_mask else rng.integers(0, 2, N)
    return Phenotype(t[None].astype(np.uint8), g[None].astype(np.uint8),
                     acc[None].astype(np.int8), sig[None].astype(np.int8))


@pytest.mark.parametrize("size,preset,lanes", GEOMETRIES)
def test_signal_passes_from_random_states(size, preset, lanes):
    rng = np.random.default_rng(sum(size) + lanes)
    X, Y, Z = size
    cells = [(x, y, z) for z in range(Z) for y in range(Y) for x in range(X)]
    cfg = MachineConfig(size, preset, input_cells=cells, channels=[cells[::3]], drive_max=15)
    mach = Machine(Design(cfg, lanes))
    ab = cfg.preset.acc_bits
    cases = []
    for _ in range(2):
        pheno = random_phenotype(cfg, rng)
        segs = chromosomes_for(cfg, 1, rng)
        drives = [rng.integers(0, 16, cfg.n_cells) for _ in range(3)]
        cases.append((pheno, segs, drives))
    errors = []

    async def tb(ctx, drv):
        for pheno, segs, drives in cases:
            await drv.load_genotype(ctx, segs[0])
            await drv.write_phenotype(ctx, pheno.words(ab)[0])
            if not np.array_equal(peek_phenotype(ctx, mach), pheno.words(ab)[0]):
                errors.append("WRITE_PHENOTYPE did not write the phenotype")
            state = pheno
            for d in drives:
                state = reference_signal_step(cfg, state, segs, d)
                r = await drv.signal(ctx, d, 1)
                if r.cycles != mach.timing.signal(1):
                    errors.append(f"pass took {r.cycles} cycles, model {mach.timing.signal(1)}")
                got = peek_phenotype(ctx, mach)
                want = state.words(ab)[0]
                if not np.array_equal(got, want):
                    bad = np.flatnonzero(got != want)
                    errors.append(f"{bad.size} cells differ, first cell {cfg.box.coords(int(bad[0]))}: "
                                  f"got {got[bad[0]]:#x}, want {want[bad[0]]:#x}")
            r = await drv.read_phenotype(ctx)
            if not np.array_equal(r.result, state.words(ab)[0]):
                errors.append("READ_PHENOTYPE differs from the memory")

    simulate(mach, tb)
    assert not errors, errors[:3]


@pytest.mark.parametrize("size,preset,lanes", GEOMETRIES[:3])
def test_growth_tick_by_tick(size, preset, lanes):
    rng = np.random.default_rng(7 + lanes)
    base = MachineConfig(size, preset)
    segs = random_chromosomes(base, 1, rng, seed_probability=0.5, growth_bit_probability=0.3)
    _, ticks, stable, history = reference_grow(base, segs)
    assert ticks >= 3, "the chromosome should take a few ticks"
    errors = []
    for t in (1, 2, 3, ticks):
        cfg = base.replace(max_growth_ticks=t)
        mach = Machine(Design(cfg, lanes))

        async def tb(ctx, drv):
            await drv.load_genotype(ctx, segs[0])
            r = await drv.grow(ctx)
            want_stable = t == ticks and stable
            if (r.result.ticks, r.result.stable) != (t, want_stable):
                errors.append(f"max {t}: GROW gave {r.result}")
            if r.cycles != mach.timing.grow(t):
                errors.append(f"max {t}: {r.cycles} cycles, model {mach.timing.grow(t)}")
            got = peek_phenotype(ctx, mach)
            want = history[t - 1].words()[0]
            if not np.array_equal(got, want):
                errors.append(f"tick {t}: {int((got != want).sum())} cells differ")

        simulate(mach, tb)
    assert not errors, errors


def test_pass_period_between_passes():
    cfg = MachineConfig((4, 2, 2), "cho-song")
    mach = Machine(Design(cfg, 2))
    seen = {}

    async def tb(ctx, drv):
        for k in (1, 2, 5):
            r = await drv.signal(ctx, [], k)
            seen[k] = r.cycles

    simulate(mach, tb)
    tm = mach.timing
    assert tm.pass_period == 8 + 4 + mach.design.pipeline_stages + 1 == 8 + 4 + 6 + 1
    assert seen == {1: 1 + tm.pass_period, 2: 1 + 2 * tm.pass_period, 5: 1 + 5 * tm.pass_period}
