import numpy as np
import pytest

from machine import MachineConfig, random_chromosomes


@pytest.fixture(scope="session")
def small_config():
    """A 4x4x2 box with a few inputs and channels placed where activity is likely."""
    cells = [(x, y, z) for z in range(2) for y in range(4) for x in range(4)]
    return MachineConfig("4x4x2", "cho-song", input_cells=cells[::3], channels=[cells[1::4], cells[2::5]])


@pytest.fixture(scope="session")
def small_population(small_config):
    return random_chromosomes(small_config, 3, np.random.default_rng(11), seed_probability=0.2)
