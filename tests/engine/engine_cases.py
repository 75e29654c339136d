"""Shared strategies and helpers for the engine tests: random machines, run side by side
on the golden model (``emulator``) and the compiled engine (``engine``)."""

import numpy as np
from hypothesis import strategies as st

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator
from machine import MachineConfig, Phenotype, random_chromosomes
# ------------------------------------------------------------------------------------------

import engine

_CHO = MachineConfig((1, 1, 1), "cho-song").preset
_CODI = MachineConfig((1, 1, 1), "codi-1bit").preset

#: the two presets (with their own boundaries) and a few variants of their parameters
PRESETS = {
    "cho-song": _CHO,
    "codi-1bit": _CODI,
    "cho-song-wrap": _CHO.replace(name="cho-song-wrap", wrap_x=True, wrap_y=True),
    "cho-song-wrap-x": _CHO.replace(name="cho-song-wrap-x", wrap_x=True),
    "codi-1bit-closed": _CODI.replace(name="codi-1bit-closed", wrap_x=False, wrap_y=False),
    "codi-1bit-dense": _CODI.replace(name="codi-1bit-dense", seed_lattice=(2, 1, 2)),
}
#: presets whose signals are 0/1 (no dual axon): the bit-parallel state applies
BIT_PRESETS = {
    **{k: v for k, v in PRESETS.items() if not v.dual_axon},
    "codi-1bit-wrap-x": _CODI.replace(name="codi-1bit-wrap-x", wrap_y=False),
    "single-axon": _CHO.replace(name="single-axon", dual_axon=False),
}
MAIN_PRESETS = ("cho-song", "codi-1bit")


def assert_same_phenotype(got: Phenotype, want: Phenotype, what=""):
    for f in ("type", "gate", "acc", "sig"):
        a, b = getattr(got, f), getattr(want, f)
        assert a.dtype == b.dtype, (what, f, a.dtype, b.dtype)
        assert a.shape == b.shape, (what, f, a.shape, b.shape)
        if not np.array_equal(a, b):
            bad = np.argwhere(a != b)[0]
            raise AssertionError(f"{what}: {f} differs at (module, cell) {tuple(bad)}: "
                                 f"engine {a[tuple(bad)]}, golden {b[tuple(bad)]}")


def assert_same_growth(got, want, what=""):
    assert_same_phenotype(got.phenotype, want.phenotype, what)
    assert got.ticks.dtype == want.ticks.dtype and np.array_equal(got.ticks, want.ticks), \
        (what, got.ticks, want.ticks)
    assert got.stable.dtype == want.stable.dtype and np.array_equal(got.stable, want.stable), \
        (what, got.stable, want.stable)


@st.composite
def machines(draw, presets=tuple(PRESETS), max_size=(6, 5, 4), max_modules=4):
    """``(config, segments (B, N))``: a random box, preset, I/O layout and population."""
    preset = {**PRESETS, **BIT_PRESETS}[draw(st.sampled_from(presets))]
    size = tuple(draw(st.integers(1, m)) for m in max_size)
    max_ticks = draw(st.one_of(st.just(256), st.integers(1, 12)))
    drive_max = draw(st.sampled_from([1, 3, 15, 127]))
    activity = draw(st.sampled_from(["fired", "input"]))
    base = MachineConfig(size, preset, max_growth_ticks=max_ticks, drive_max=drive_max,
                         neuron_activity=activity)
    box = base.box
    N = base.n_cells
    cells = [tuple(int(v) for v in box.coords(i)) for i in range(N)]
    idx = st.integers(0, N - 1)
    inputs = draw(st.lists(idx, unique=True, max_size=min(N, 8)))
    chans = draw(st.lists(st.lists(idx, unique=True, min_size=1, max_size=min(N, 5)), max_size=3))
    cfg = base.replace(input_cells=[cells[i] for i in inputs],
                       channels=[[cells[i] for i in ch] for ch in chans])
    B = draw(st.integers(1, max_modules))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    pg = draw(st.sampled_from([0.1, 0.194, 0.35, 0.6]))
    ps = draw(st.sampled_from([0.05, 0.2, 0.5, 1.0]))
    segs = random_chromosomes(cfg, B, np.random.default_rng(seed), growth_bit_probability=pg,
                              seed_probability=ps)
    return cfg, segs


def random_drives(cfg, B, rng):
    d = rng.integers(0, cfg.drive_max + 1, (B, cfg.n_inputs))
    d[rng.random(d.shape) < 0.4] = 0
    return d


def io_config(preset, size, n_channels=2):
    """The benchmark's layout: the x = 0 face as inputs, the top face and a middle slab as
    channels."""
    cfg = MachineConfig(size, PRESETS.get(preset, preset))
    X, Y, Z = cfg.size
    face = [(0, y, z) for z in range(Z) for y in range(Y)]
    top = [(x, y, Z - 1) for y in range(Y) for x in range(X)]
    mid = [(x, Y // 2, z) for z in range(Z) for x in range(X)]
    return cfg.replace(input_cells=face, channels=[top, mid][:n_channels])


def run_side_by_side(cfg, phenotype, segs, rng, n_ops=6, max_steps=8, select=True, **kw):
    """Random bursts, single steps and selects on both models; compares every result
    (``kw``: options of ``engine.SignalState``, such as ``kernel``)."""
    g = emulator.SignalState(cfg, phenotype, segs)
    e = engine.SignalState(cfg, phenotype, segs, **kw)
    assert e.n_modules == g.n_modules
    assert_same_phenotype(e.phenotype(), g.phenotype(), "initial")
    for k in range(n_ops):
        op = rng.choice(["burst", "burst", "burst", "step", "select"] if select else ["burst", "step"])
        B = g.n_modules
        if op == "burst":
            d = random_drives(cfg, B, rng)
            steps = int(rng.integers(0, max_steps + 1))
            want = g.burst(d, steps)
            got = e.burst(d, steps)
            assert got.dtype == want.dtype and got.shape == want.shape, (got, want)
            assert np.array_equal(got, want), (k, steps, got, want)
        elif op == "step":
            if rng.random() < 0.5:
                d = random_drives(cfg, B, rng)
                g.set_drives(d)
                e.set_drives(d)
            want = np.array(g.step())
            got = e.step()
            assert np.array_equal(got, want), k
        elif B:
            if rng.random() < 0.5:
                keep = rng.random(B) < 0.7
            else:
                keep = rng.integers(0, B, int(rng.integers(0, 2 * B + 1)))   # repeats copy
            g = g.select(keep)
            e = e.select(keep)
            assert e.n_modules == g.n_modules
        assert e.steps == g.steps
        assert_same_phenotype(e.phenotype(), g.phenotype(), f"after op {k} ({op})")
    return e, g
