"""Verilog for a machine configuration (``cbm verilog``).

``convert(design)`` elaborates a fresh ``Machine`` (``modules=K``: a ``ModuleArray`` of K
machines behind the same ports) and returns synthesizable Verilog
(Amaranth's builtin Yosys back end, ``emit_src=False`` so the text does not depend on where
the sources live).  The top module's ports are the clock and reset and the flattened
host interface: ``cmd__payload[31:0]``, ``cmd__valid``, ``cmd__ready`` (out),
``rsp__payload[32:0]`` (out; bit 32 is ``last``), ``rsp__valid`` (out), ``rsp__ready``,
``busy`` (out), ``done`` (out).
"""

import re

from amaranth.back import verilog

from machine.errors import ConfigError

from machine import protocol as proto
from .machine import Machine

__all__ = ["convert", "convert_serial", "DEFAULT_NAME", "SERIAL_NAME", "PORTS", "SERIAL_PORTS"]

DEFAULT_NAME = "cbm_machine"
SERIAL_NAME = "cbm_serial"
#: the top module's ports: name -> (direction, width)
PORTS = {
    "clk": ("input", 1), "rst": ("input", 1),
    "cmd__payload": ("input", 32), "cmd__valid": ("input", 1), "cmd__ready": ("output", 1),
    "rsp__payload": ("output", 33), "rsp__valid": ("output", 1), "rsp__ready": ("input", 1),
    "busy": ("output", 1), "done": ("output", 1),
}
#: the serial top's ports (``hdl.serial_top.SerialTop``)
SERIAL_PORTS = {
    "clk": ("input", 1), "rst": ("input", 1), "rx": ("input", 1), "tx": ("output", 1),
    "busy": ("output", 1), "bad_frames": ("output", 16),
}


def _check_name(name):
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ConfigError(f"module name must be a Verilog identifier, not {name!r}")


def convert(design, name=DEFAULT_NAME, modules=1, resident=False):
    """Verilog text of the machine for a ``machine.Design``; with ``modules`` above 1 (or
    ``resident``), of a ``hdl.modules.ModuleArray`` of that many machines (the same ports;
    ``resident``: with the resident brain, ``hdl.resident``)."""
    _check_name(name)
    if proto.check_modules(modules) == 1 and not resident:
        top = Machine(design)
    else:
        from .modules import ModuleArray
        top = ModuleArray(design, modules, resident=resident)
    return verilog.convert(top, name=name, emit_src=False)


def convert_serial(design, divisor, name=SERIAL_NAME, **options):
    """Verilog text of the machine behind its serial link and UART (``SerialTop``)."""
    from .serial_top import SerialTop
    _check_name(name)
    top = SerialTop(design, divisor, **options)
    return verilog.convert(top, name=name, emit_src=False)
