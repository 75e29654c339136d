"""The paper's controller interface: scaling, Fig. 8's input regions, the motor channels."""

import json

import numpy as np
import pytest

from machine import MachineConfig
from emulator import SignalState, grow
from machine.chromosome import pack_segments
from machine.errors import ConfigError, InputError
from host.robot.interface import BrainInterface, InterfaceParams, scale_sensor


def test_scaling_is_inverted_to_1_32():
    v = np.array([0, 6, 31, 32, 63, 64, 511, 512, 992, 1023])
    assert scale_sensor(v).tolist() == [32, 32, 32, 31, 31, 30, 17, 16, 1, 1]


def test_default_regions_sit_in_the_centre_of_the_four_side_faces():
    bi = BrainInterface()
    cfg = bi.config
    assert cfg.size == (8, 8, 8) and cfg.preset.name == "cho-song"
    assert cfg.n_inputs == 4 * 36
    # sensor 0 -> west face x = 0: squares of side 2, 4, 6 centred on (y, z)
    sm, mid, big = bi.regions[0]
    assert {c[0] for c in big} == {0}
    assert {(c[1], c[2]) for c in sm} == {(y, z) for y in (3, 4) for z in (3, 4)}
    assert {(c[1], c[2]) for c in mid} == {(y, z) for y in range(2, 6) for z in range(2, 6)}
    assert {(c[1], c[2]) for c in big} == {(y, z) for y in range(1, 7) for z in range(1, 7)}
    assert set(sm) < set(mid) < set(big)
    faces = [({c[0] for c in r[2]}, {c[1] for c in r[2]}) for r in bi.regions]
    assert faces[1][1] == {7} and faces[2][1] == {0} and faces[3][0] == {7}   # north, south, east
    assert set(cfg.input_cells) == set().union(*(set(r[2]) for r in bi.regions))


def test_output_channels_are_centred_on_top_and_bottom():
    cfg = BrainInterface().config
    assert cfg.channel_names == ("left", "right")
    assert set(cfg.channels[0]) == {(x, y, 7) for x in range(2, 6) for y in range(2, 6)}
    assert set(cfg.channels[1]) == {(x, y, 0) for x in range(2, 6) for y in range(2, 6)}
    cfg = BrainInterface(InterfaceParams(output_size=2)).config
    assert set(cfg.channels[0]) == {(x, y, 7) for x in (3, 4) for y in (3, 4)}
    cfg = BrainInterface(InterfaceParams(output_size=1)).config
    assert cfg.channels[0] == ((3, 3, 7),)


def _reading(scaled_per_sensor):
    """(1, 8) raw sensor values that scale to the given values for sensors 0, 2, 3, 5."""
    raw = np.zeros((1, 8), np.int64)
    for s, v in zip((0, 2, 3, 5), scaled_per_sensor):
        raw[0, s] = (32 - v) * 32
    return raw


@pytest.mark.parametrize("scaled,level,count", [(1, 0, 4), (9, 0, 4), (10, 1, 16), (15, 1, 16),
                                                 (20, 1, 16), (21, 2, 36), (32, 2, 36)])
def test_the_value_picks_how_many_cells_are_driven(scaled, level, count):
    bi = BrainInterface()
    raw = _reading([32, scaled, 32, 32])
    d, sc = bi.drives(raw)
    assert sc.tolist() == [[32, scaled, 32, 32]]
    assert bi.levels(sc)[0, 1] == level
    cells = [c for c, v in zip(bi.config.input_cells, d[0]) if v]
    north = [c for c in cells if c[1] == 7 and 0 < c[0] < 7]
    assert len(north) == count
    assert set(north) == set(bi.regions[1][level])
    assert len(cells) == 3 * 36 + count              # the other sensors see nothing: all driven


def test_drive_value_is_a_parameter_and_faces_are_independent():
    bi = BrainInterface(InterfaceParams(drive=3))
    d, _ = bi.drives(np.vstack([_reading([1, 1, 1, 1]), _reading([32, 1, 15, 32])]))
    assert set(np.unique(d).tolist()) == {0, 3}
    assert (d[0] > 0).sum() == 16 and (d[1] > 0).sum() == 36 + 4 + 16 + 36
    assert bi.config.drive_max >= 3


def test_motor_commands_follow_the_sign_of_the_channel_sums():
    bi = BrainInterface()
    m = bi.motor_commands(np.array([[3, -1], [0, 7], [-20, 0]]))
    assert m.tolist() == [[5, -5], [0, 5], [-5, 0]]
    assert BrainInterface(InterfaceParams(motor_speed=2)).motor_commands(np.array([[1, -1]])).tolist() == [[2, -2]]
    with pytest.raises(InputError):
        bi.motor_commands(np.zeros((2, 3)))
    with pytest.raises(InputError):
        bi.drives(np.zeros((2, 4)))


def test_params_round_trip_through_json():
    p = InterfaceParams(size=(12, 12, 12), region_sizes=(2, 6, 10), burst_steps=24,
                        faces=("east", "south", "north", "west"))
    q = InterfaceParams.from_dict(json.loads(json.dumps(p.to_dict())))
    assert q == p
    assert BrainInterface(q).config == BrainInterface(p).config
    assert BrainInterface(q).config.n_inputs == 4 * 100


@pytest.mark.parametrize("bad,word", [
    ({"region_sizes": (4, 4, 6)}, "region_sizes"),
    ({"region_sizes": (2, 4, 10)}, "region_sizes"),
    ({"region_sizes": (2, 4)}, "region_sizes"),
    ({"faces": ("west", "west", "south", "east")}, "faces"),
    ({"faces": ("west", "up", "south", "east")}, "faces"),
    ({"faces": ("west", "north")}, "faces"),
    ({"sensors": (0, 2, 3, 9)}, "sensors"),
    ({"thresholds": (20, 10)}, "thresholds"),
    ({"drive": 0}, "drive"),
    ({"burst_steps": 0}, "burst_steps"),
    ({"output_size": 9}, "output_size"),
    ({"preset": "nope"}, "preset"),
    ({"size": "8x8"}, "size"),
])
def test_bad_params_name_the_field(bad, word):
    with pytest.raises(ConfigError, match=word):
        InterfaceParams(**bad)


def test_unknown_params_and_overlapping_regions_are_refused():
    with pytest.raises(ConfigError, match="colour"):
        InterfaceParams.from_dict({"colour": 1})
    with pytest.raises(ConfigError, match="overlap"):
        BrainInterface(InterfaceParams(region_sizes=(2, 4, 8)))


def test_drives_reach_input_neurons_of_a_real_module():
    # a module of nothing but neurons (no growth bits): each driven input neuron integrates
    # its drive and fires every third step, so a channel on input cells counts the drive
    bi = BrainInterface()
    cfg = bi.config
    west_small = bi.regions[0][0]
    cfg2 = MachineConfig(cfg.size, cfg.preset, input_cells=cfg.input_cells,
                         channels=[west_small, bi.regions[0][2]])
    segs = pack_segments(np.zeros((1, cfg.n_cells)), np.ones((1, cfg.n_cells)))
    g = grow(cfg2, segs)
    st = SignalState(cfg2, g.phenotype, segs)
    d, _ = bi.drives(_reading([5, 32, 32, 32]))          # sensor 0 close: smallest square only
    out = st.burst(d, 9)
    assert out.tolist() == [[4 * 3, 4 * 3]]
