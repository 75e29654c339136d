"""One scenario every device must pass: the host protocol against the golden model."""

import numpy as np

from emulator import SignalState, grow


def check_device_against_golden(device, config, segments, bursts=12, seed=0):
    rng = np.random.default_rng(seed)
    B = segments.shape[0]
    device.load_genotype(segments)
    ticks, stable = device.grow()
    g = grow(config, segments)
    assert np.array_equal(ticks, g.ticks) and np.array_equal(stable, g.stable)
    assert np.array_equal(device.read_phenotype(), g.phenotype.words())
    st = SignalState(config, g.phenotype, segments)
    for k in range(bursts):
        drives = rng.integers(0, 3, (B, config.n_inputs))
        steps = int(rng.integers(0, 5))
        device.signal(drives, steps)
        assert np.array_equal(device.read_outputs(), st.burst(drives, steps)), f"burst {k}"
    assert np.array_equal(device.read_phenotype(), st.phenotype().words())
    # WRITE_PHENOTYPE then SIGNAL continues from the written state
    words = st.phenotype().words()
    other = words[::-1].copy()
    device.write_phenotype(other)
    from emulator.phenotype import Phenotype
    st2 = SignalState(config, Phenotype.from_words(other), segments)
    drives = rng.integers(0, 2, (B, config.n_inputs))
    device.signal(drives, 3)
    assert np.array_equal(device.read_outputs(), st2.burst(drives, 3))
    s = device.status()
    assert np.array_equal(s.ticks, g.ticks) and s.grown.all()
    # select keeps the chosen modules' machines
    keep = np.array([True, False, True])[:B]
    sub = device.select(keep)
    assert sub.n_modules == int(keep.sum())
    d = rng.integers(0, 2, (sub.n_modules, config.n_inputs))
    sub.signal(d, 2)
    assert np.array_equal(sub.read_outputs(), st2.select(keep).burst(d, 2))
    sub.close()
