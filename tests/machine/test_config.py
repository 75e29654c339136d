"""Machine configuration (machine/config.py): validation and round trips."""

import numpy as np
import pytest

from machine import MachineConfig, ConfigError, PRESETS, CbmError


def test_defaults():
    cfg = MachineConfig()
    assert cfg.size == (8, 8, 8) and cfg.n_cells == 512
    assert cfg.preset.name == "cho-song"
    assert cfg.n_inputs == 0 and cfg.n_channels == 0
    assert cfg.max_growth_ticks == 256


def test_input_and_channel_indices_in_raster_order():
    cfg = MachineConfig((4, 3, 2), input_cells=[(1, 2, 1), (3, 0, 0)],
                        channels=[[(0, 0, 0), (3, 2, 1)], [(1, 1, 0)]], channel_names=["L", "R"])
    # i = x + X*(y + Y*z)
    assert cfg.input_indices.tolist() == [1 + 4 * (2 + 3 * 1), 3]
    assert cfg.channel_indices(0).tolist() == [0, 3 + 4 * (2 + 3)]
    assert cfg.channel_indices(1).tolist() == [1 + 4]
    assert cfg.channel_names == ("L", "R")
    assert MachineConfig((4, 3, 2), channels=[[(0, 0, 0)]] * 2).channel_names == ("ch0", "ch1")


@pytest.mark.parametrize("preset", ["nope", "CHO-SONG", ""])
def test_unknown_preset(preset):
    with pytest.raises(ConfigError, match="preset") as ei:
        MachineConfig((3, 3, 3), preset)
    if preset:
        assert repr(preset) in str(ei.value)


def test_preset_object_and_mapping():
    p = PRESETS["codi-1bit"].replace(threshold=3)
    assert MachineConfig((4, 4, 4), p).preset.threshold == 3
    assert MachineConfig((4, 4, 4), {"name": "codi-1bit", "threshold": 5}).preset.threshold == 5
    with pytest.raises(ConfigError, match="preset"):
        MachineConfig((4, 4, 4), 3)


@pytest.mark.parametrize("size", ["0x4x4", "4x-1x4", (4, 0, 4), (-2, 3, 3), 0, -3, "0"])
def test_zero_or_negative_size(size):
    with pytest.raises(ConfigError, match="size") as ei:
        MachineConfig(size)
    assert "positive" in str(ei.value)


@pytest.mark.parametrize("size", ["4x4", "big", (4, 4), (4, 4, 4, 4), (4.0, 4, 4), (True, 4, 4),
                                  None, "4x4x4x4"])
def test_malformed_size(size):
    with pytest.raises(ConfigError, match="size"):
        MachineConfig(size)


def test_too_many_cells():
    with pytest.raises(ConfigError, match="size"):
        MachineConfig((1024, 1024, 2))


@pytest.mark.parametrize("cell", [(3, 0, 0), (0, 3, 0), (0, 0, 3), (-1, 0, 0)])
def test_input_cell_outside_box(cell):
    with pytest.raises(ConfigError, match=r"input_cells\[1\]") as ei:
        MachineConfig((3, 3, 3), input_cells=[(0, 0, 0), cell])
    assert "outside" in str(ei.value)


@pytest.mark.parametrize("cell", [(1, 1), (1, 1, 1, 1), 5, (1.0, 1, 1), ("a", 1, 1)])
def test_input_cell_not_a_triple(cell):
    with pytest.raises(ConfigError, match="input_cells"):
        MachineConfig((3, 3, 3), input_cells=[cell])


def test_duplicate_input_cells():
    with pytest.raises(ConfigError, match="input_cells") as ei:
        MachineConfig((3, 3, 3), input_cells=[(0, 0, 0), (1, 2, 0), (0, 0, 0)])
    assert "twice" in str(ei.value) and "(0, 0, 0)" in str(ei.value)
    # numpy integers are cells too, and equal to the same plain integers
    with pytest.raises(ConfigError, match="input_cells"):
        MachineConfig((3, 3, 3), input_cells=[np.array([1, 1, 1]), (1, 1, 1)])


def test_empty_channel():
    with pytest.raises(ConfigError, match=r"channels\[1\]") as ei:
        MachineConfig((3, 3, 3), channels=[[(0, 0, 0)], []])
    assert "empty" in str(ei.value)


def test_bad_channels():
    with pytest.raises(ConfigError, match=r"channels\[0\]"):
        MachineConfig((3, 3, 3), channels=[[(0, 0, 3)]])
    with pytest.raises(ConfigError, match=r"channels\[0\]"):
        MachineConfig((3, 3, 3), channels=[[(0, 0, 1), (0, 0, 1)]])
    with pytest.raises(ConfigError, match=r"channels\[0\]"):
        MachineConfig((3, 3, 3), channels=[5])
    # a cell may belong to several channels
    cfg = MachineConfig((3, 3, 3), channels=[[(0, 0, 1)], [(0, 0, 1)]])
    assert cfg.n_channels == 2


@pytest.mark.parametrize("names", [["a"], ["a", "b", "c"], ["a", ""], ["a", 3]])
def test_bad_channel_names(names):
    with pytest.raises(ConfigError, match="channel_names"):
        MachineConfig((3, 3, 3), channels=[[(0, 0, 0)], [(1, 0, 0)]], channel_names=names)


@pytest.mark.parametrize("value", [0, -1, 65536, 2.5, True, "10"])
def test_bad_max_growth_ticks(value):
    with pytest.raises(ConfigError, match="max_growth_ticks"):
        MachineConfig((3, 3, 3), max_growth_ticks=value)


@pytest.mark.parametrize("value", [-1, 128, 1.0, False])
def test_bad_drive_max(value):
    with pytest.raises(ConfigError, match="drive_max"):
        MachineConfig((3, 3, 3), drive_max=value)


def test_drive_bits():
    assert MachineConfig((3, 3, 3), drive_max=1).drive_bits == 1
    assert MachineConfig((3, 3, 3), drive_max=15).drive_bits == 4
    assert MachineConfig((3, 3, 3), drive_max=16).drive_bits == 5
    assert MachineConfig((3, 3, 3), drive_max=0).drive_bits == 1


def test_roundtrip_and_equality():
    cfg = MachineConfig((5, 4, 3), PRESETS["codi-1bit"].replace(wrap_y=False),
                        input_cells=[(0, 0, 0), (4, 3, 2)], channels=[[(1, 1, 1)], [(2, 2, 2), (0, 1, 2)]],
                        channel_names=["left", "right"], max_growth_ticks=99, drive_max=3)
    back = MachineConfig.from_dict(cfg.to_dict())
    assert back == cfg
    assert back.preset.wrap == (True, False, False)
    assert back.channels == cfg.channels and back.input_cells == cfg.input_cells
    assert cfg != MachineConfig((5, 4, 3), "codi-1bit")


def test_replace():
    cfg = MachineConfig((3, 3, 3), input_cells=[(0, 0, 0)])
    c2 = cfg.replace(max_growth_ticks=10)
    assert c2.max_growth_ticks == 10 and c2.input_cells == cfg.input_cells
    assert cfg.max_growth_ticks == 256
    # new channels without names get default names
    c3 = MachineConfig((3, 3, 3), channels=[[(0, 0, 0)], [(1, 0, 0)]], channel_names=["a", "b"])
    assert c3.replace(channels=[[(2, 2, 2)]]).channel_names == ("ch0",)
    assert c3.replace(channels=[[(2, 2, 2)], [(0, 0, 0)]]).channel_names == ("a", "b")
    with pytest.raises(ConfigError, match="colour"):
        cfg.replace(colour="red")
    with pytest.raises(ConfigError, match="input_cells"):
        cfg.replace(size=(2, 2, 2), input_cells=[(2, 2, 2)])


def test_from_dict_errors():
    with pytest.raises(ConfigError, match="size"):
        MachineConfig.from_dict({"preset": "cho-song"})
    with pytest.raises(ConfigError, match="bogus"):
        MachineConfig.from_dict({"size": [3, 3, 3], "bogus": 1})
    with pytest.raises(ConfigError):
        MachineConfig.from_dict([3, 3, 3])
    assert issubclass(ConfigError, CbmError)
