"""One scenario every device must pass: the host protocol against the test suite's own
cell-by-cell transcription of the spec (``emu_spec``), independent of the golden model's
code that the emulator device wraps."""

import numpy as np

from emu_spec import spec_activity, spec_grow, spec_signal_step
from machine.phenotype import pack_words, unpack_words


class SpecModules:
    """``B`` modules of ``config`` run by ``emu_spec``: the reference a device is held to."""

    def __init__(self, config, segments):
        self.config = config
        self.segments = [np.asarray(s) for s in segments]
        self.preset = config.preset
        self.size = config.size
        self.state = []                      # per module: [typ, gate, acc, sig] lists

    def grow(self):
        ticks, stable = [], []
        self.state = []
        for seg in self.segments:
            t, g, k, s = spec_grow(self.preset, self.size, seg, self.config.max_growth_ticks)
            n = len(t)
            self.state.append([list(t), list(g), [0] * n, [0] * n])
            ticks.append(k)
            stable.append(s)
        return np.array(ticks), np.array(stable)

    def words(self):
        return np.array([pack_words(*map(np.asarray, st), self.preset.acc_bits) for st in self.state],
                        np.uint16)

    def write(self, words):
        self.state = [[list(v) for v in unpack_words(w, self.preset.acc_bits)] for w in words]

    def burst(self, drives, steps):
        cfg = self.config
        out = np.zeros((len(self.state), cfg.n_channels), np.int64)
        for b, st in enumerate(self.state):
            typ, gate, acc, sig = st
            drive = [0] * cfg.n_cells
            for k, i in enumerate(cfg.input_indices):
                drive[i] = int(drives[b][k])
            for _ in range(steps):
                acc, sig = spec_signal_step(self.preset, self.size, typ, gate, acc, sig,
                                            self.segments[b], drive)
                acc, sig = list(acc), list(sig)
                act = spec_activity(typ, sig)
                for c in range(cfg.n_channels):
                    out[b, c] += int(act[cfg.channel_indices(c)].sum())
            st[2], st[3] = acc, sig
        return out

    def select(self, keep):
        idx = np.arange(len(self.state))[keep]
        new = SpecModules(self.config, [self.segments[i] for i in idx])
        new.state = [[list(v) for v in self.state[i]] for i in idx]
        return new


def check_device_against_golden(device, config, segments, bursts=12, seed=0):
    """Every protocol command of ``device`` against ``SpecModules`` (and the timing-free
    semantics: GROW from the genotype, SIGNAL continuing, WRITE_PHENOTYPE, select)."""
    rng = np.random.default_rng(seed)
    B = segments.shape[0]
    ref = SpecModules(config, segments)
    device.load_genotype(segments)
    ticks, stable = device.grow()
    want_ticks, want_stable = ref.grow()
    assert np.array_equal(ticks, want_ticks) and np.array_equal(stable, want_stable)
    assert np.array_equal(device.read_phenotype(), ref.words())
    for k in range(bursts):
        drives = rng.integers(0, 3, (B, config.n_inputs))
        steps = int(rng.integers(0, 5))
        device.signal(drives, steps)
        assert np.array_equal(device.read_outputs(), ref.burst(drives, steps)), f"burst {k}"
    assert np.array_equal(device.read_phenotype(), ref.words())
    # WRITE_PHENOTYPE then SIGNAL continues from the written state
    other = ref.words()[::-1].copy()
    device.write_phenotype(other)
    ref.write(other)
    drives = rng.integers(0, 2, (B, config.n_inputs))
    device.signal(drives, 3)
    assert np.array_equal(device.read_outputs(), ref.burst(drives, 3))
    s = device.status()
    assert np.array_equal(s.ticks, want_ticks) and s.grown.all()
    # select keeps the chosen modules' machines
    keep = np.array([True, False, True])[:B]
    sub = device.select(keep)
    assert sub.n_modules == int(keep.sum())
    d = rng.integers(0, 2, (sub.n_modules, config.n_inputs))
    sub.signal(d, 2)
    assert np.array_equal(sub.read_outputs(), ref.select(keep).burst(d, 2))
    sub.close()
