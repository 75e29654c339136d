"""Random brains for the tests: a few tiny configurations shared by several modules (so the
engine batches them), active chromosomes, feedback loops and fan-in, both presets."""

import numpy as np

from machine import MachineConfig, random_chromosomes
from machine.chromosome import NS_BIT, seed_lattice_mask

PRESETS = ("cho-song", "codi-1bit")


def _config_spec(rng, k, max_size=5):
    """One module configuration as a brain file gives it: a small box (sides 2..max_size), both presets, input
    cells on the seed lattice (so a seeded neuron can sit there), a few named channels."""
    preset = PRESETS[int(rng.integers(2))]
    size = [int(v) for v in rng.integers(2, max_size + 1, 3)]
    cfg = MachineConfig(size, preset)
    N = cfg.n_cells
    lattice = np.flatnonzero(seed_lattice_mask(cfg))
    n_in = int(rng.integers(1, min(4, lattice.size) + 1))
    box = cfg.box
    coords = np.stack(box.coord_arrays(), 1)
    inputs = [[int(v) for v in coords[i]] for i in rng.choice(lattice, n_in, replace=False)]
    channels = []
    for _ in range(int(rng.integers(1, 4))):
        cells = rng.choice(N, int(rng.integers(1, min(6, N) + 1)), replace=False)
        channels.append([[int(v) for v in coords[i]] for i in cells])
    spec = {"size": size, "preset": preset, "input_cells": inputs, "channels": channels,
            "channel_names": [f"c{j}" for j in range(len(channels))],
            "drive_max": int(rng.choice([1, 3, 15]))}
    if rng.random() < 0.3:
        spec["neuron_activity"] = "input"
    return spec


def _chromosome(spec, rng):
    cfg = MachineConfig.from_dict(spec)
    seg = random_chromosomes(cfg, 1, rng, seed_probability=float(rng.uniform(0.3, 0.9)))[0]
    for c in cfg.input_cells:                      # most input cells are neurons
        if rng.random() < 0.8:
            seg[cfg.box.index(*c)] |= 1 << NS_BIT
    return [int(v) for v in seg]


def random_brain_dict(seed, max_modules=5, max_size=5, one_config=False):
    """A random valid brain as its file's mapping (inline chromosomes): 2..max_modules
    modules of boxes with sides 2..max_size (``one_config``: all of one configuration, as a
    resident brain needs)."""
    rng = np.random.default_rng(seed)
    specs = [_config_spec(rng, k, max_size) for k in range(int(rng.integers(1, 4)))]
    if one_config:
        specs = specs[:1]
    n = int(rng.integers(2, max_modules + 1))
    mods = []
    for m in range(n):
        spec = specs[int(rng.integers(len(specs)))]
        mods.append({"name": f"m{m}", **spec, "chromosome": {"segments": _chromosome(spec, rng)}})
    free = [(m, i) for m in range(n) for i in range(len(mods[m]["input_cells"]))]
    rng.shuffle(free)
    free = [tuple(int(v) for v in f) for f in free]

    def source():
        m = int(rng.integers(n))
        return {"module": f"m{m}", "channel": f"c{int(rng.integers(len(mods[m]['channels'])))}"}

    conns, inputs = [], []
    n_ext = max(1, len(free) // 4)
    for k in range(n_ext):                          # external inputs: one or two cells each
        take = [free.pop() for _ in range(min(len(free), int(rng.integers(1, 3))))]
        if take:
            inputs.append({"name": f"x{k}", "to": [{"module": f"m{m}", "input": i} for m, i in take]})
    while free:                                     # the rest: connections (loops, fan-in)
        m, i = free.pop()
        c = {"from": source(), "to": {"module": f"m{m}", "input": i}}
        if rng.random() < 0.3:
            c["mode"] = "clamp"
        elif rng.random() < 0.5:
            c["level"] = int(rng.integers(0, mods[m]["drive_max"] + 1))
        conns.append(c)
    outputs = [{"name": f"y{k}", "from": source()} for k in range(int(rng.integers(1, 4)))]
    return {"format": "cbm-brain", "version": 1, "steps": int(rng.integers(1, 10)),
            "modules": mods, "connections": conns, "inputs": inputs, "outputs": outputs}


def random_inputs(brain, n_steps, rng):
    """Random drives ``(n_steps, n_inputs)`` within each input's range."""
    return np.stack([rng.integers(0, brain.input_drive_max(k) + 1, n_steps)
                     for k in range(len(brain.inputs))], 1) if brain.inputs else \
        np.zeros((n_steps, 0), np.int64)
