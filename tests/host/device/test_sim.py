"""The gateware in Amaranth's simulator as a device: the protocol scenario, cycle-checked."""

from host.device import open_device
from protocol_checks import check_device_against_golden
from machine import Design


def test_sim_device_matches_the_golden_model(small_config, small_population):
    dev = open_device("sim", Design.of(small_config, 2), 3)
    try:
        info = dev.info()                      # every machine describes this configuration
        assert len(info) == 3
        check_device_against_golden(dev, small_config, small_population, bursts=6)
    finally:
        dev.close()
