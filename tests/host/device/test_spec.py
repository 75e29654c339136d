"""host.device.spec: --device and --lanes read once into a DeviceSpec, and what it gives."""

import pickle

import pytest

from host.device import DeviceError, DeviceKind, DeviceSpec
from machine import Design, machine_config
from machine.errors import ConfigError


@pytest.mark.parametrize("text,kind", [("engine", DeviceKind.ENGINE), ("emulator", DeviceKind.EMULATOR),
                                       ("sim", DeviceKind.SIM), ("verilator", DeviceKind.VERILATOR)])
def test_device_names(text, kind):
    spec = DeviceSpec.parse(text)
    assert (spec.kind, spec.lanes, spec.ports, spec.name, str(spec)) == (kind, None, (), text, text)


def test_serial_ports_and_baud():
    spec = DeviceSpec.parse("serial:/dev/ttyUSB1@3000000")
    assert (spec.kind, spec.ports, spec.baud) == (DeviceKind.SERIAL, ("/dev/ttyUSB1",), 3000000)
    spec = DeviceSpec.parse("serial:socket://127.0.0.1:4000,/dev/ttyUSB0")
    assert spec.ports == ("socket://127.0.0.1:4000", "/dev/ttyUSB0") and spec.baud == 115200
    assert spec.name == "serial:socket://127.0.0.1:4000,/dev/ttyUSB0"
    assert DeviceSpec.parse("serial:COM3@9600").name == "serial:COM3@9600"
    assert DeviceSpec.parse(DeviceSpec.parse("serial:COM3@9600").name) == DeviceSpec.parse("serial:COM3@9600")


@pytest.mark.parametrize("text,message", [
    ("serial:/dev/ttyUSB0@fast", "the baud rate after '@' must be a positive integer, not 'fast'"),
    ("serial:/dev/ttyUSB0@0", "the baud rate after '@' must be a positive integer, not '0'"),
    ("serial:", "names no port"),
    ("serial:,@9600", "names no port"),
])
def test_bad_serial_specs(text, message):
    with pytest.raises(DeviceError, match=message):
        DeviceSpec.parse(text)


def test_unknown_devices_and_bad_lanes():
    with pytest.raises(ConfigError, match=r"^unknown device 'gpu'; devices: engine, emulator, sim, "
                                          r"verilator, serial$"):
        DeviceSpec.parse("gpu")
    with pytest.raises(ConfigError, match="a device must be a name such as 'engine', not 3"):
        DeviceSpec.parse(3)
    for bad in (0, -1, True, 2.0):
        with pytest.raises(ConfigError, match=f"lanes must be a positive integer, not {bad!r}"):
            DeviceSpec.parse("sim", bad)


def test_the_design_takes_the_lanes_or_the_default():
    cfg = machine_config("6x4x4")
    assert DeviceSpec.parse("sim").design(cfg) == Design(cfg, 2)          # 4 does not divide 6
    assert DeviceSpec.parse("sim", 3).design(cfg) == Design(cfg, 3)
    with pytest.raises(ConfigError, match=r"lanes \(4\) must divide the box's X size \(6\)"):
        DeviceSpec.parse("verilator", 4).design(cfg)


def test_a_spec_is_a_value():
    a, b = DeviceSpec.parse("verilator", 4), DeviceSpec.parse("verilator", 4)
    assert a == b and hash(a) == hash(b) and a != DeviceSpec.parse("verilator", 2)
    assert DeviceSpec.parse(a) is a and DeviceSpec.parse(a, 2) == DeviceSpec.parse("verilator", 2)
    assert pickle.loads(pickle.dumps(a)) == a           # it travels to pool workers and Dask
    with pytest.raises(AttributeError):
        a.lanes = 1
