"""The ``cbm`` command line.

Each subcommand lives in its own module that defines ``configure(parser)`` and
``main(args) -> int``; this file only dispatches.  A user error (``CbmError``, a missing
file, an unwritable folder, a malformed option) prints one line on stderr and exits with
status 2.  An option's value may start with ``-`` (``--size -8x8x8`` is read as
``--size=-8x8x8``, and refused by the option's own check, not by the parser).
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
    "build": ("host.commands.build", "build the serial machine's bitstream for a board"),
    "prove": ("host.commands.prove", "prove the cell rule and the window's taps formally"),
    "brain": ("host.commands.brain", "check or run a brain of many connected modules"),
}


class _Parser(argparse.ArgumentParser):
    """An argument parser that errs in one line and knows its options: ``value_options``
    (those taking one value), ``option_strings`` (every option), ``subparsers`` (the parsers
    of its subcommands, as ``build_parser`` adds them)."""

    def __init__(self, *args, **kwargs):
        self.value_options, self.option_strings, self.subparsers = set(), set(), []
        super().__init__(*args, **kwargs)

    def _note(self, action):
        self.option_strings.update(action.option_strings)
        if action.option_strings and action.nargs is None:       # one value (not a flag)
            self.value_options.update(o for o in action.option_strings if o.startswith("--"))
        return action

    def add_argument(self, *args, **kwargs):
        return self._note(super().add_argument(*args, **kwargs))

    def add_argument_group(self, *args, **kwargs):
        group = super().add_argument_group(*args, **kwargs)
        add = group.add_argument
        group.add_argument = lambda *a, **k: self._note(add(*a, **k))
        return group

    def error(self, message):
        """One line (no usage block), exit status 2."""
        message = " ".join(str(message).split())
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def version():
    """The installed toolkit's version."""
    from importlib import metadata
    try:
        return metadata.version("cam-brain-toolkit")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def _value_options(parser):
    """``(options taking one value, every option string)`` of a parser and its subparsers."""
    takes, every = set(), set()
    todo = [parser]
    while todo:
        p = todo.pop()
        takes |= p.value_options
        every |= p.option_strings
        todo.extend(p.subparsers)
    return takes, every


def join_dash_values(parser, argv):
    """``--opt -value`` as ``--opt=-value`` where ``-value`` is no option, so that the
    option's own check judges the value (argparse would take it for an unknown option)."""
    takes, every = _value_options(parser)
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a == "--":
            out += argv[i:]
            break
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if a in takes and nxt is not None and nxt.startswith("-") and len(nxt) > 1 \
                and nxt.split("=", 1)[0] not in every:
            out.append(f"{a}={nxt}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def build_parser():
    parser = _Parser(prog="cbm", description="CAM-Brain style evolvable hardware toolkit")
    parser.add_argument("--version", action="version", version=f"cbm (cam-brain-toolkit) {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (modname, help_) in COMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as e:
            if e.name == modname:
                continue                      # command not built (yet)
            raise
        p = sub.add_parser(name, help=help_, description=(mod.__doc__ or help_).strip().splitlines()[0])
        parser.subparsers.append(p)
        mod.configure(p)
        p.set_defaults(_main=mod.main)
    return parser


def main(argv=None):
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser.parse_args(join_dash_values(parser, argv))
    except SystemExit as e:                  # --help, --version, or a one-line parse error
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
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
