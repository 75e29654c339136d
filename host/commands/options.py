"""Command-line options shared by ``cbm verilog`` and ``cbm simulate``.

The machine's configuration on the command line: ``--preset``, ``--lanes``,
``--max-growth-ticks``, ``--drive-max`` and the I/O layout.  By default the input cells are
the centres of the four side faces and the two output channels the centres of the top and
bottom faces (``hdl.machine.face_centre_io``); ``--input X,Y,Z`` (repeatable) and
``--channel X,Y,Z[;X,Y,Z...]`` (repeatable, one channel each) replace them.  Every bad
value is a ``ConfigError`` (``cbm`` prints it as one line and exits 2).
"""

import re
from enum import Enum

from machine.checks import check_int
from machine.errors import ConfigError
from machine.params import params_of

from machine import machine_config
from machine.config import DEFAULT_PRESET, DEFAULT_SIZE, DRIVE_MAX, MAX_GROWTH_TICKS

__all__ = ["add_machine_options", "config_from_args", "parse_cell", "parse_lanes",
           "add_lanes_option", "device_from_args",
           "param_options", "add_param_options", "params_from_options"]


def add_machine_options(p, size_default=DEFAULT_SIZE, preset_default=DEFAULT_PRESET,
                        lanes_help="cells updated per clock; must divide X (default 1)"):
    if size_default is not None:
        p.add_argument("--size", default=size_default, help=f"box size XxYxZ (default {size_default})")
    p.add_argument("--preset", default=preset_default,
                   help=f"rule preset: cho-song or codi-1bit (default {preset_default or 'the chromosome file'})")
    add_lanes_option(p, "1", lanes_help)
    p.add_argument("--max-growth-ticks", default=str(MAX_GROWTH_TICKS),
                   help=f"growth tick limit (default {MAX_GROWTH_TICKS})")
    p.add_argument("--drive-max", default=str(DRIVE_MAX),
                   help=f"largest input drive (default {DRIVE_MAX})")
    p.add_argument("--input", action="append", default=None, metavar="X,Y,Z",
                   help="an input cell (repeat for several; default: the four side-face centres)")
    p.add_argument("--channel", action="append", default=None, metavar="X,Y,Z[;X,Y,Z...]",
                   help="an output channel's cells (repeat for several; default: the centres of "
                        "the top and bottom faces)")


def _int_option(value, name):
    try:
        return int(str(value).strip())
    except ValueError:
        raise ConfigError(f"{name} must be an integer, not {value!r}") from None


def parse_lanes(value):
    """``--lanes``: a positive integer (None when the option was not given)."""
    if value is None:
        return None
    return check_int(_int_option(value, "--lanes"), "--lanes", lo=1)


def add_lanes_option(p, default=None, help="cell-rule lanes of the sim/verilator machine "
                     "(default 4, 2 or 1, whichever divides X)"):
    """The one ``--lanes`` option (read with ``parse_lanes``)."""
    p.add_argument("--lanes", default=default, help=help)


def device_from_args(args):
    """The ``DeviceSpec`` of ``--device`` and ``--lanes``."""
    from host.device import DeviceSpec
    return DeviceSpec.parse(args.device, parse_lanes(args.lanes))


def parse_cell(text, name="--input"):
    m = re.fullmatch(r"\s*(-?\d+)\s*,\s*(-?\d+)\s*,\s*(-?\d+)\s*", text)
    if not m:
        raise ConfigError(f"{name} must look like X,Y,Z, not {text!r}")
    return tuple(int(v) for v in m.groups())


def config_from_args(args, size):
    """The ``MachineConfig`` the options describe, for a box of ``size``."""
    inputs = None if args.input is None else [parse_cell(t) for t in args.input]
    channels = names = None
    if args.channel is not None:
        channels = [[parse_cell(c, "--channel") for c in t.split(";") if c.strip()]
                    for t in args.channel]
    return machine_config(size, args.preset,
                          max_growth_ticks=_int_option(args.max_growth_ticks, "max_growth_ticks"),
                          drive_max=_int_option(args.drive_max, "drive_max"),
                          input_cells=inputs, channels=channels, channel_names=names)


def parse_number(text, name, kind):
    """``kind(text)`` (``int`` or ``float``), or a ``ConfigError`` naming the option."""
    try:
        return kind(str(text).strip())
    except ValueError:
        raise ConfigError(f"{name} must be {'an integer' if kind is int else 'a number'}, "
                          f"not {text!r}") from None


def robot_io_config(cfg):
    """``cfg``'s box, preset and tick limit with the robot's own I/O layout (the controller
    interface's input squares and output squares) and its default neuron activity (what a
    channel counts of its neurons, ``InterfaceParams.neuron_activity``): what the robot runs."""
    from host.robot.interface import BrainInterface, InterfaceParams
    return BrainInterface(InterfaceParams(size=cfg.size, preset=cfg.preset.name,
                                          max_growth_ticks=cfg.max_growth_ticks)).config


# --- options derived from declared parameters (machine.params) -----------------------------

def param_options(cls, path=()):
    """``[(dest, path, spec, owner)]``: the options of the parameter class ``cls``: its own
    parameters declared with ``option=True``, then those of its nested parameter classes
    (``path``: the field names from ``cls`` down to the parameter)."""
    own, inner = [], []
    for f, spec in params_of(cls):
        sub = getattr(spec.check, "nested", None)
        if sub is not None:
            inner += param_options(sub, path + (f.name,))
        elif spec.option:
            own.append((f.name, path + (f.name,), spec, cls))
    return own + inner


def default_text(value):
    """A default as ``--help`` says it."""
    if isinstance(value, Enum):
        return str(value.value)
    return str(value)


def add_param_options(group, cls):
    """``--NAME`` for every option of ``cls`` (``param_options``), with its type, choices and
    help ("HELP (default D)"); returns the options."""
    opts = param_options(cls)
    dests = [d for d, *_ in opts]
    assert len(set(dests)) == len(dests), f"two parameters of {cls.__name__} share an option name"
    for dest, path, spec, owner in opts:
        shown = spec.default_text or default_text(owner.default_of(path[-1]))
        group.add_argument("--" + dest.replace("_", "-"), dest=dest, type=spec.type,
                           choices=spec.choices, help=f"{spec.help} (default {shown})")
    return opts


def params_from_options(cls, given, path=()):
    """An instance of ``cls`` with the options ``given`` (``{path: value}``) set and every
    other parameter at its default."""
    kwargs = {}
    for f, spec in params_of(cls):
        here = path + (f.name,)
        sub = getattr(spec.check, "nested", None)
        if sub is not None and any(p[:len(here)] == here for p in given):
            kwargs[f.name] = params_from_options(sub, given, here)
        elif here in given:
            kwargs[f.name] = given[here]
    return cls(**kwargs)
