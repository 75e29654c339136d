"""Directed corner cases the random tests rarely reach.

- a growth change that only the last word of a pass makes (the pass's change flag must
  include the write-back of its last word, or growth stops a tick early);
- odd lane counts with the codi-1bit seed lattice (lattice cells in different lanes of
  consecutive words);
- the first and last cell of every wrapped row and column, each copying its wrapped
  neighbour;
- a neuron seed whose growth mask is 63 (gate = 63 mod 6 = 3: the last entry of the table);
- a host that pauses: STATUS's ``waits`` makes ``done - accepted - waits`` the model's count.
"""

import numpy as np
import pytest

from emulator import grow
from emulator.local_rule import reference_grow, reference_signal_step
from hdl.machine import Machine
from host.device.sim_driver import peek_phenotype, simulate
from machine import Design, MachineConfig, Phenotype, random_chromosomes
from machine.phenotype import AXON

from gateware_check import chromosomes_for, slow_transaction


def _grow_on_machine(cfg, lanes, segs):
    mach = Machine(Design(cfg, lanes))
    seen = {}

    async def tb(ctx, drv):
        await drv.load_genotype(ctx, segs)
        r = await drv.grow(ctx)
        seen["r"] = r
        seen["pheno"] = peek_phenotype(ctx, mach)

    simulate(mach, tb)
    return mach, seen["r"], seen["pheno"]


@pytest.mark.parametrize("lanes", [1, 2, 4])
def test_a_change_only_the_last_word_makes_counts(lanes):
    # 4x1x1 cho-song: a neuron at x = 0 with gate 1 (-x, outside) sends its axon signal to
    # +x; axons at x = 1, 2 forward it (+x): tick 3's only change is the last cell, x = 3
    cfg = MachineConfig("4x1x1", "cho-song")
    segs = np.array([1 | 1 << 6, 1, 1, 0], np.uint16)
    g = grow(cfg, segs)
    assert (int(g.ticks[0]), bool(g.stable[0])) == (4, True)
    _, _, _, history = reference_grow(cfg, segs[None])
    before, after = history[1].words()[0], history[2].words()[0]
    assert list(np.flatnonzero(before != after)) == [3]
    mach, r, pheno = _grow_on_machine(cfg, lanes, segs)
    assert (r.result.ticks, r.result.stable) == (4, True)
    assert r.cycles == mach.timing.grow(4)
    assert np.array_equal(pheno, g.phenotype.words()[0])


@pytest.mark.parametrize("size,lanes", [((12, 5, 3), 3), ((10, 5, 3), 5), ((6, 8, 2), 3)])
def test_odd_lane_counts_with_the_seed_lattice(size, lanes):
    cfg = MachineConfig(size, "codi-1bit", max_growth_ticks=1)
    rng = np.random.default_rng(sum(size) * lanes)
    segs = chromosomes_for(cfg, 1, rng)[0] | (1 << 6)          # NS everywhere
    _, _, _, history = reference_grow(cfg.replace(max_growth_ticks=256), segs[None])
    want = history[0].words()[0]
    X, Y, Z = size
    lattice = [x + X * (y + Y * z) for z in range(0, Z, 2) for y in range(0, Y, 4)
               for x in range(0, X, 4)]
    assert sorted(np.flatnonzero((want & 3) == 1).tolist()) == sorted(
        i for i in lattice if (want[i] & 3) == 1)
    assert len(lattice) >= 4 and len({i % X % lanes for i in lattice}) > 1   # several lanes
    _, r, pheno = _grow_on_machine(cfg, lanes, segs)
    assert r.result.ticks == 1
    # tick 1 grows from the seed state: the neurons must be exactly the lattice cells
    assert np.array_equal(pheno, history[0].words()[0])


def test_a_seed_with_growth_mask_63():
    cfg = MachineConfig("4x4x4", "cho-song", max_growth_ticks=1)
    segs = np.zeros(64, np.uint16)
    segs[21] = 63 | 1 << 6                                       # gate 63 % 6 = 3
    segs[42] = 62 | 1 << 6                                       # gate 62 % 6 = 2
    _, _, _, history = reference_grow(cfg.replace(max_growth_ticks=256), segs[None])
    _, r, pheno = _grow_on_machine(cfg, 2, segs)
    assert np.array_equal(pheno, history[0].words()[0])
    assert (pheno[21] >> 2 & 7, pheno[42] >> 2 & 7) == (3, 2)


@pytest.mark.parametrize("size,lanes", [((4, 3, 2), 2), ((4, 3, 2), 4), ((6, 4, 1), 3)])
def test_the_first_and_last_cell_of_every_wrapped_row(size, lanes):
    # codi-1bit wraps x and y: every cell an axon; the cells of the first and last column
    # and row copy their wrapped neighbour (x = 0 from x = X-1 and back, y likewise)
    X, Y, Z = size
    cfg = MachineConfig(size, "codi-1bit")
    rng = np.random.default_rng(X * Y * Z + lanes)
    N = cfg.n_cells
    gate = rng.integers(0, 6, N)
    for i in range(N):
        x, y = i % X, (i // X) % Y
        if x == 0:
            gate[i] = 1             # -x: across the wrap from x = X-1
        elif x == X - 1:
            gate[i] = 0             # +x: across the wrap to x = 0
        elif y == 0:
            gate[i] = 3             # -y: across the wrap from y = Y-1
        elif y == Y - 1:
            gate[i] = 2             # +y: across the wrap to y = 0
    sig = rng.integers(0, 2, N)
    pheno = Phenotype(np.full((1, N), AXON, np.uint8), gate[None].astype(np.uint8),
                      np.zeros((1, N), np.int8), sig[None].astype(np.int8))
    segs = chromosomes_for(cfg, 1, rng)
    mach = Machine(Design(cfg, lanes))
    got = []

    async def tb(ctx, drv):
        await drv.load_genotype(ctx, segs[0])
        await drv.write_phenotype(ctx, pheno.words()[0])
        for _ in range(3):
            await drv.signal(ctx, [], 1)
            got.append(peek_phenotype(ctx, mach))

    simulate(mach, tb)
    state = pheno
    for k in range(3):
        state = reference_signal_step(cfg, state, segs, np.zeros(N, np.int64))
        want = state.words()[0]
        bad = np.flatnonzero(got[k] != want)
        assert bad.size == 0, f"step {k + 1}: cells {[cfg.box.coords(int(i)) for i in bad[:4]]}"
    assert len(set(got[0].tolist())) > 1


def test_a_pausing_host_waits_are_reported_so_the_model_still_holds():
    rng = np.random.default_rng(8)
    cfg = MachineConfig("4x2x2", "cho-song", input_cells=[(0, 0, 0), (3, 1, 1)],
                        channels=[[(1, 0, 0)]])
    segs = random_chromosomes(cfg, 1, rng, seed_probability=0.5)[0]
    mach = Machine(Design(cfg, 2))
    tm = mach.timing
    seen = []

    async def tb(ctx, drv):
        p = drv.protocol
        for req, want in ((p.load_genotype(segs), tm.load_genotype()),
                          (p.read_phenotype(), tm.read_phenotype()),
                          (p.signal([3, 1], 2), tm.signal(2)),
                          (p.read_outputs(), tm.read_outputs())):
            await slow_transaction(ctx, mach, req, rng)
            ctx.set(mach.rsp.ready, 1)              # (the slow host leaves it low)
            st = (await drv.status(ctx)).result
            seen.append((req.name, st.last_done - st.last_accepted - st.last_waits, want,
                         st.last_waits))

    simulate(mach, tb)
    for name, got, want, waits in seen:
        assert got == want, name
    assert seen[0][3] > 0 and seen[1][3] > 0           # LOAD and READ_PHENOTYPE waited
