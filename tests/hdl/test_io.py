"""hdl.io: the I/O table, and drives/channel sums in awkward layouts against the model."""

import numpy as np
import pytest

from machine import Design, MachineConfig
from hdl.io import io_table

from gateware_check import check_machine, chromosomes_for


def test_io_table_entries_are_sorted_words_with_lane_masks():
    cfg = MachineConfig("4x2x2", input_cells=[(3, 1, 1), (0, 0, 0), (1, 0, 0)],
                        channels=[[(1, 0, 0), (2, 1, 0)], [(1, 0, 0), (3, 1, 1)]])
    entries, input_map = io_table(cfg, 2)
    # words: cell // 2 -> (0,0,0),(1,0,0) in word 0; (2,1,0) = cell 6 in word 3; (3,1,1) = 15 in word 7
    assert entries == [(0, [0, 0b11]), (3, [0b01, 0]), (7, [0, 0b10])]
    assert input_map == [(2, 1), (0, 0), (0, 1)]


def test_io_table_without_io():
    assert io_table(MachineConfig("2x2x2"), 1) == ([], [])


@pytest.mark.parametrize("preset,activity", [("cho-song", "fired"), ("codi-1bit", "input")])
def test_overlapping_channels_and_crowded_words_match_the_model(preset, activity):
    """Four inputs in one word, cells in two channels, a channel of every cell; with
    neuron_activity "input" the lanes' contributions are a neuron's input sum (up to +-5)."""
    size = (4, 4, 3)
    cells = [(x, y, z) for z in range(3) for y in range(4) for x in range(4)]
    inputs = [(x, 1, 1) for x in range(4)] + [(0, 0, 0), (3, 3, 2), (1, 2, 0)]
    channels = [cells, [(x, 1, 1) for x in range(4)] + [(0, 0, 0)], [(1, 1, 1), (1, 2, 0)]]
    cfg = MachineConfig(size, preset, input_cells=inputs, channels=channels, drive_max=31,
                        neuron_activity=activity)
    rng = np.random.default_rng(21)
    chroms = chromosomes_for(cfg, 2, rng, dense=True)
    stats = check_machine(Design(cfg, 4), chroms, rng, bursts=6, steps=(2, 5))
    assert sum(s["activity"] for s in stats) > 0
