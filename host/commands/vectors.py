"""Write the golden simulation vectors, or replay them on a simulator.

    cbm vectors --out DIR                          # write the set (= the committed emulator/sim_vectors/)
    cbm vectors --replay verilator [--lanes L]     # replay the installed set (or --out DIR) on a simulator
    cbm vectors --export DIR [--lanes L]           # word streams + test bench for any Verilog simulator
"""

import os

from host.commands.options import add_lanes_option, parse_lanes
from machine.errors import CbmError
from machine.files import check_output_folder
from emulator.vectors import write_vectors, load_vectors, packaged_vectors


def configure(p):
    p.add_argument("--out", metavar="DIR", help="folder to write the vector set into (or to replay/export)")
    p.add_argument("--replay", metavar="SIMULATOR",
                   help="replay the set in --out (default: the toolkit's own, installed with it as "
                        "emulator/sim_vectors, wherever cbm runs) on: emulator, sim, verilator, icarus")
    p.add_argument("--check", action="store_true", help="the same as --replay emulator")
    p.add_argument("--export", metavar="DIR",
                   help="write, per case, the host-protocol word streams (cmd.hex, expect.hex), the "
                        "machine's Verilog and the self-checking test bench replay_tb.v into DIR/<case>")
    add_lanes_option(p, "1", help="lanes of the hardware replayed (default 1)")


def _cases(args):
    return load_vectors(args.out if args.out else packaged_vectors())


def _lanes(case, lanes):
    """The requested lanes, or 1 for a case whose X they do not divide."""
    return lanes if case.config.size[0] % lanes == 0 else 1


#: where ``--replay`` runs the vectors: the devices, and Icarus Verilog
SIMULATORS = ("emulator", "sim", "verilator", "icarus")


def _replay(case, simulator, lanes):
    """Mismatches of one case on one simulator (empty list = pass)."""
    if simulator == "icarus":
        from host.toolchain.icarus import run_icarus
        ok, msg = run_icarus(case, lanes)
        return [] if ok else [msg]
    from host.device.vector_check import replay_case
    return replay_case(case, simulator, lanes)


def main(args):
    args.lanes = parse_lanes(args.lanes)
    replay = "emulator" if args.check else args.replay
    if replay:
        if replay not in SIMULATORS:
            raise CbmError(f"unknown simulator {replay!r}; simulators: {', '.join(SIMULATORS)}")
        failed = 0
        for case in _cases(args):
            lanes = _lanes(case, args.lanes) if replay != "emulator" else 1
            problems = _replay(case, replay, lanes)
            note = f" ({lanes} lane{'s' if lanes > 1 else ''})" if replay != "emulator" else ""
            print(f"{case.name}{note}: {'ok' if not problems else 'FAIL: ' + problems[0]}")
            failed += bool(problems)
        return 1 if failed else 0
    if args.export:
        check_output_folder(args.export, "--export")
        cases = _cases(args)                   # every case read and checked before writing
        from host.toolchain.icarus import write_streams
        for case in cases:
            n_cmd, n_rsp = write_streams(case, os.path.join(args.export, case.name), _lanes(case, args.lanes))
            print(f"{case.name}: {n_cmd} command words, {n_rsp} response words "
                  f"(iverilog -g2005 -s cbm_replay_tb -Pcbm_replay_tb.N_CMD={n_cmd} "
                  f"-Pcbm_replay_tb.N_RSP={n_rsp} replay_tb.v cbm_machine.v)")
        return 0
    if not args.out:
        raise CbmError("give --out DIR to write the vectors, or --replay SIMULATOR / --export DIR")
    check_output_folder(args.out, "--out")
    names = write_vectors(args.out)
    print(f"wrote {len(names)} cases to {args.out}: {', '.join(names)}")
    return 0
