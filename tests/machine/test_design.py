"""machine.design: a configuration with its lane count, validated where it is made."""

import pytest

from machine import Design, MachineConfig, default_lanes
from machine.errors import ConfigError


def test_design_holds_its_config_lanes_words_and_timing():
    cfg = MachineConfig("8x4x2")
    d = Design(cfg, 4)
    assert d.config is cfg and d.lanes == 4 and d.words == 16
    assert (d.timing.config, d.timing.lanes, d.timing.words) == (cfg, 4, 16)
    assert d == Design(cfg, 4) and d != Design(cfg, 2)
    assert repr(d) == "Design(8x4x2, preset='cho-song', lanes=4)"


def test_lanes_must_divide_x():
    with pytest.raises(ConfigError, match=r"lanes \(4\) must divide the box's X size \(6\)"):
        Design(MachineConfig("6x4x2"), 4)


@pytest.mark.parametrize("lanes", [0, -1, 1.5, True, "2"])
def test_lanes_must_be_a_positive_integer(lanes):
    with pytest.raises(ConfigError, match="lanes must be a positive integer"):
        Design(MachineConfig("4x4x4"), lanes)


def test_config_must_be_a_machine_config():
    with pytest.raises(ConfigError, match="config must be a MachineConfig, not dict"):
        Design({"size": "4x4x4"}, 1)


def test_default_lanes():
    assert [default_lanes(MachineConfig((x, 2, 2))) for x in (8, 6, 5, 12)] == [4, 2, 1, 4]
    assert Design.of(MachineConfig("6x2x2")).lanes == 2
    assert Design.of(MachineConfig("6x2x2"), 3).lanes == 3
