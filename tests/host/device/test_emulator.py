"""The golden model and the compiled engine as devices keep the machine's protocol semantics."""

import numpy as np
import pytest

from machine.errors import InputError, ConfigError
from host.device import open_device, get_backend
from host.device.emulator import EmulatorDevice, EngineDevice
from protocol_checks import check_device_against_golden
from machine import Design


MODEL_DEVICES = {"emulator": EmulatorDevice, "engine": EngineDevice}


@pytest.mark.parametrize("name", MODEL_DEVICES)
def test_model_device_matches_the_spec(name, small_config, small_population):
    dev = open_device(name, Design.of(small_config), 3)
    assert type(dev) is MODEL_DEVICES[name] and dev.name == name
    check_device_against_golden(dev, small_config, small_population)


@pytest.mark.parametrize("name", MODEL_DEVICES)
def test_cycle_counter_follows_the_timing_model(name, small_config, small_population):
    dev = open_device(name, Design.of(small_config, 2), 3)
    t = dev.timing
    dev.load_genotype(small_population)
    ticks, _ = dev.grow()
    dev.signal(np.zeros((3, small_config.n_inputs), int), 5)
    s = dev.status()
    assert list(s.cycles) == [t.load_genotype() + t.grow(int(k)) + t.signal(5) for k in ticks]


@pytest.mark.parametrize("name", MODEL_DEVICES)
def test_fresh_device_is_blank_and_silent(name, small_config):
    dev = open_device(name, Design.of(small_config), 2)
    assert not dev.read_phenotype().any()
    dev.signal(np.ones((2, small_config.n_inputs), int), 4)
    assert not dev.read_outputs().any()
    assert not dev.status().grown.any()


@pytest.mark.parametrize("name", MODEL_DEVICES)
def test_bad_calls_are_named(name, small_config, small_population):
    dev = open_device(name, Design.of(small_config), 3)
    with pytest.raises(InputError, match=r"one chromosome per module \(3\)"):
        dev.load_genotype(small_population[:2])
    with pytest.raises(InputError, match="drives must lie in 0..drive_max"):
        dev.signal(np.full((3, small_config.n_inputs), 99), 1)
    with pytest.raises(InputError, match="burst steps must be an integer"):
        dev.signal(np.zeros((3, small_config.n_inputs), int), -1)
    with pytest.raises(ConfigError, match="lanes \\(3\\) must divide the box's X size \\(4\\)"):
        open_device(name, Design.of(small_config, 3), 1)


def test_unknown_device_is_refused(small_config):
    with pytest.raises(ConfigError, match="unknown device 'fpga'; devices: engine, emulator, sim, verilator"):
        open_device("fpga", Design.of(small_config), 1)
    with pytest.raises(ConfigError, match="unknown device 'fpga'"):
        get_backend("fpga")
