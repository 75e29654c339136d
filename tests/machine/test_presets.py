"""Rule presets (machine/presets.py): the spec's parameter table and parameter validation.

The behaviour each parameter stands for is checked in test_growth / test_signaling; here we
check the two named bundles hold the spec's values and that bad parameters are refused.
"""

import pytest

from machine import PRESETS, get_preset, ConfigError, MachineConfig
from machine.presets import preset_names


def test_preset_names():
    assert preset_names() == ["cho-song", "codi-1bit"]
    assert get_preset("cho-song") is PRESETS["cho-song"]


def test_cho_song_table():
    p = PRESETS["cho-song"]
    assert p.dual_axon and not p.sign_mask
    assert p.growth_period == 1 and p.growth_schedule == ((True, True),)
    assert p.wrap == (False, False, False)
    assert p.seed_lattice == (1, 1, 1)
    assert (p.threshold, p.reset_below, p.acc_bits) == (2, -8, 5)
    assert (p.acc_min, p.acc_max) == (-16, 15)
    assert p.segment_bits == 7


def test_codi_1bit_table():
    p = PRESETS["codi-1bit"]
    assert not p.dual_axon and p.sign_mask
    assert p.growth_schedule == ((True, False), (True, False), (True, False), (False, True))
    assert p.growth_period == 4
    assert p.wrap == (True, True, False)
    assert p.seed_lattice == (4, 4, 2)
    assert (p.threshold, p.reset_below, p.acc_bits) == (2, -8, 5)
    assert p.segment_bits == 13


@pytest.mark.parametrize("g", range(6))
def test_axon_and_dendrite_directions(g):
    cho, codi = PRESETS["cho-song"], PRESETS["codi-1bit"]
    assert cho.axon_mask(g) == (1 << g) | (1 << (g ^ 1))
    assert cho.dendrite_mask(g) == 0x3F & ~((1 << g) | (1 << (g ^ 1)))
    assert bin(cho.dendrite_mask(g)).count("1") == 4
    assert codi.axon_mask(g) == 1 << g
    assert codi.dendrite_mask(g) == 0x3F & ~(1 << g)


def test_replace_returns_validated_copy():
    p = PRESETS["cho-song"]
    q = p.replace(threshold=5, wrap_x=True)
    assert (q.threshold, q.wrap) == (5, (True, False, False))
    assert p.threshold == 2 and p.wrap_x is False
    assert q.name == "cho-song"


@pytest.mark.parametrize("changes, name", [
    (dict(threshold=15), "threshold"),          # must be < acc_max so that a neuron can fire
    (dict(threshold=-17), "threshold"),
    (dict(threshold=2.5), "threshold"),
    (dict(threshold=True), "threshold must be an integer in -16..14, not True"),   # a bool is no number
    (dict(acc_bits=True), "acc_bits"),
    (dict(reset_below=False), "reset_below"),
    (dict(seed_lattice=(True, 1, 1)), "seed_lattice"),
    (dict(seed_probability=True), "seed_probability must be a probability"),
    (dict(reset_below=3), "reset_below"),       # above the threshold
    (dict(reset_below=-17), "reset_below"),
    (dict(seed_lattice=(0, 1, 1)), "seed_lattice"),
    (dict(seed_lattice=(1, 1)), "seed_lattice"),
    (dict(acc_bits=2), "acc_bits"),
    (dict(growth_schedule=((True, False),)), "growth_schedule"),
    (dict(growth_schedule=()), "growth_schedule"),
    (dict(growth_schedule=((True, True, True),)), "growth_schedule"),
    (dict(growth_bit_probability=1.2), "growth_bit_probability"),
    (dict(seed_probability=-0.5), "seed_probability"),
    (dict(name=""), "name"),
    (dict(colour="red"), "colour"),
])
def test_replace_rejects_bad_parameters(changes, name):
    with pytest.raises(ConfigError, match=name):
        PRESETS["cho-song"].replace(**changes)


def test_get_preset_forms():
    p = PRESETS["codi-1bit"]
    assert get_preset(p) is p
    assert get_preset({"name": "codi-1bit"}) == p
    assert get_preset({"name": "codi-1bit", "threshold": 4}) == p.replace(threshold=4)
    assert get_preset(p.to_dict()) == p
    custom = p.replace(name="mine", seed_lattice=(2, 2, 2))
    assert get_preset(custom.to_dict()) == custom
    with pytest.raises(ConfigError, match="unknown preset 'x'") as ei:
        get_preset("x")
    assert "cho-song" in str(ei.value) and "codi-1bit" in str(ei.value)
    with pytest.raises(ConfigError, match="preset"):
        get_preset(None)
    with pytest.raises(ConfigError, match="preset"):
        get_preset({"threshold": 3})
    with pytest.raises(ConfigError):
        get_preset({"name": "mine", "dual_axon": True})     # unknown name lacks fields


def test_presets_are_frozen():
    with pytest.raises(Exception):
        PRESETS["cho-song"].threshold = 7


def test_no_z_wrap_anywhere():
    for p in PRESETS.values():
        assert p.wrap[2] is False
        assert MachineConfig((4, 4, 4), p.replace(wrap_x=True, wrap_y=True)).box.wrap == (True, True, False)
