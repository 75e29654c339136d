"""The ``cbm`` command line.

Each subcommand lives in its own module that defines ``configure(parser)`` and
``main(args) -> int``; this file only dispatches.  A user error (``CbmError``, a missing
file, an unwritable folder) prints one line on stderr and exits with status 2.
"""

import argparse
import importlib
import sys

from machine.errors import CbmError

#: subcommand -> (module, one-line help)
COMMANDS = {
    "demo": ("host.commands.demo", "grow a random module and print its statistics"),
    "vectors": ("host.commands.vectors", "write the golden simulation vectors"),
    "verilog": ("host.commands.verilog", "generate Verilog for a machine configuration"),
    "simulate": ("host.commands.simulate", "run a chromosome through the gateware simulation"),
    "replay": ("host.commands.replay", "run one robot with a chromosome and plot its run"),
    "evolve": ("host.commands.evolve", "run the paper's evolution experiment"),
    "synth": ("host.commands.synth", "synthesise and place the machine for an FPGA"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def build_parser():
    parser = _Parser(prog="cbm", description="CAM-Brain style evolvable hardware toolkit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (modname, help_) in COMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as e:
            if e.name == modname:
                continue                      # command not built (yet)
            raise
        p = sub.add_parser(name, help=help_, description=(mod.__doc__ or help_).strip().splitlines()[0])
        mod.configure(p)
        p.set_defaults(_main=mod.main)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_main", None):
        parser.print_help()
        return 2
    try:
        return int(args._main(args) or 0)
    except CbmError as e:
        print(f"cbm {args.command}: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:                  # output piped into head & co.: stop quietly
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        where = e.filename or ""
        what = e.strerror or str(e)
        print(f"cbm {args.command}: error: {where + ': ' if where else ''}{what}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cbm {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
