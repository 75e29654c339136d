"""Build the serial machine's bitstream for a board (amaranth-boards, yowasp tools).

    cbm build --board ulx3s-85f|ulx3s-45f|ulx3s-25f|ulx3s-12f|icebreaker|ice40-hx8k-b-evn
              [--size 8x8x8] [--preset cho-song] [--lanes L] [--freq MHZ] [--baud 115200]
              [--io face|robot] [--modules K [--resident]] --out DIR

The machine (``--size``, ``--preset``, ``--lanes`` and the I/O layout options of ``cbm
synth``) behind its CRC-framed serial link and a UART on the board's UART pins, clocked by a
PLL from the board's oscillator at ``--freq`` MHz (default: the board's), a reset
synchroniser, ``busy`` on the first LED (``host.toolchain.board``).  DIR receives the
bitstream (``cbm_board.bit`` or ``cbm_board.bin``), the logs, nextpnr's ``report.json`` and
``build.json``.  Run it with ``--device serial:PORT@BAUD``.  ``--modules K``: a module array
of K machines behind the link; ``--resident``: with the resident brain's table and
sequencer, for ``cbm brain run --resident --device serial:PORT`` (docs/brain.md).  Not tried
on hardware here.
"""

import os

from machine import Design
from machine.errors import ConfigError
from machine.protocol import check_modules, check_resident
from host.commands.options import (add_machine_options, config_from_args, parse_lanes, parse_number,
                                   robot_io_config)


def configure(p):
    from host.toolchain.board import BOARDS
    p.add_argument("--board", required=True, help=f"the board: {', '.join(BOARDS)}")
    add_machine_options(p)
    p.add_argument("--io", default="face", choices=("face", "robot"),
                   help="I/O layout: face (default, or --input/--channel) or robot (the "
                        "controller interface's squares)")
    p.add_argument("--freq", default=None, help="clock in MHz (default: the board's default)")
    p.add_argument("--baud", default="115200", help="UART baud rate (default 115200)")
    p.add_argument("--seed", default="1", help="nextpnr placement seed (default 1)")
    p.add_argument("--modules", default="1", metavar="K",
                   help="machines behind the link, a module array (default 1)")
    p.add_argument("--resident", action="store_true",
                   help="the array holds a resident brain (cbm brain run --resident "
                        "--device serial:PORT); K machines, one a module")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the bitstream and reports")



def main(args):
    from host.toolchain.board import build_board, find_board

    board = find_board(args.board)
    cfg = config_from_args(args, args.size)
    if args.io == "robot":
        cfg = robot_io_config(cfg)
    design = Design(cfg, parse_lanes(args.lanes))
    freq = None if args.freq is None else parse_number(args.freq, "freq", float)
    baud = parse_number(args.baud, "baud", int)
    seed = parse_number(args.seed, "seed", int)
    modules = check_modules(parse_number(args.modules, "--modules", int), "--modules")
    if args.resident:
        check_resident(cfg, modules)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ConfigError(f"--out {args.out} is not a folder")
    r = build_board(board.name, design, args.out, freq, baud, seed, modules, args.resident)
    X, Y, Z = cfg.size
    array = (f"{'a resident' if r.resident else 'an'} array of {r.modules} machines, "
             if r.modules > 1 or r.resident else "")
    print(f"{board.title}: {array}{X}x{Y}x{Z} {cfg.preset.name}, {design.lanes} lane"
          f"{'s' if design.lanes > 1 else ''}, clock {r.freq_mhz:g} MHz (Fmax {r.fmax_mhz:.1f} MHz"
          f"{'' if r.timing_met else ', TIMING NOT MET'}), UART {r.baud} baud "
          f"({r.divisor} cycles per bit), {r.seconds:.0f} s")
    print(f"bitstream: {r.bitstream}")
    print(f"load it with: {board.loader}; then use --device serial:PORT@{r.baud} "
          f"(not tried on hardware here)")
    return 0
