"""Generate synthesizable Verilog of the machine for one configuration.

    cbm verilog --size 8x8x8 --lanes 4 [--preset codi-1bit] -o machine.v

The top module (``--name``, default ``cbm_machine``) has the clock, the reset and the host
streams (``docs/machine.md``).  ``-o -`` writes to standard output.
"""

import sys

from machine.errors import ConfigError
from machine.files import check_output_file, write_atomic
from host.commands.options import add_machine_options, config_from_args, parse_lanes
from machine import Design


def configure(p):
    add_machine_options(p)
    p.add_argument("-o", "--output", required=True, help="Verilog file to write ('-': stdout)")
    p.add_argument("--name", default="cbm_machine", help="top module name (default cbm_machine)")


def main(args):
    cfg = config_from_args(args, args.size)
    lanes = parse_lanes(args.lanes)
    design = Design(cfg, lanes)                # every option checked before the slow part
    if args.output != "-":
        check_output_file(args.output, "output", error=ConfigError)
    from hdl.verilog import convert  # Amaranth is imported only when needed

    text = convert(design, name=args.name)
    if args.output == "-":
        sys.stdout.write(text)
        return 0
    write_atomic(args.output, text)
    X, Y, Z = cfg.size
    print(f"wrote {args.output}: module {args.name}, {X}x{Y}x{Z} {cfg.preset.name}, {lanes} "
          f"lane{'s' if lanes > 1 else ''}, {cfg.n_inputs} inputs, {cfg.n_channels} channels, "
          f"{text.count(chr(10))} lines")
    return 0
