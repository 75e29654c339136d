"""Figures: fitness curves and grown modules are written as readable PNG files."""

import numpy as np
from matplotlib.image import imread

from machine import MachineConfig, random_chromosomes
from emulator import grow
from host.plots.figures import plot_fitness, plot_module


def _distinct_colours(path):
    img = imread(path)
    return len({tuple(p) for p in (img[..., :3] * 255).astype(int).reshape(-1, 3)[::7]})


def test_plot_module_draws_every_cell_type(tmp_path):
    cfg = MachineConfig("6x5x3", "cho-song")
    g = grow(cfg, random_chromosomes(cfg, 1, np.random.default_rng(3), seed_probability=0.1))
    assert set(np.unique(g.phenotype.type)) == {0, 1, 2, 3}
    out = tmp_path / "module.png"
    plot_module(g.phenotype, cfg.size, out)
    img = imread(out)
    colours = {tuple(p) for p in (img[..., :3] * 255).round().astype(int).reshape(-1, 3)}
    # the neuron, axon and dendrite colours (matplotlib's tab:red, tab:blue, tab:green) appear
    for rgb in ((214, 39, 40), (31, 119, 180), (44, 160, 44)):
        assert rgb in colours


def test_plot_fitness(tmp_path):
    rows = [{"generation": g, "best": min(1.0, g / 5), "mean": g / 20} for g in range(8)]
    out = tmp_path / "fitness.png"
    plot_fitness(rows, out, title="t")
    assert out.stat().st_size > 5000 and _distinct_colours(out) > 3
