"""A stand-in for an amaranth-boards platform, for testing ``host.toolchain.board`` without
the FPGA tools: its build plan writes known files (logs, nextpnr's report, a bitstream)
where it is run, or fails after writing the logs.

    python fake_board.py OUT_DIR [fail]     # build_board("icebreaker", ...) into OUT_DIR
"""

import json
import os
import sys

#: what the plan writes, name -> bytes (the iCEBreaker's files: a .bin bitstream)
PRODUCTS = {
    "build_cbm_board.sh": b"#!/bin/sh\n# the build script\n",
    "cbm_board.il": b"module cbm_board;\n" * 200,
    "cbm_board.rpt": b"Info: the timing report\n" * 300,
    "cbm_board.tim": b"Info: icetime's log\n" * 300,
    "report.json": json.dumps({
        "fmax": {"clk": {"achieved": 31.5, "constraint": 24.0}},
        "utilization": {"ICESTORM_LC": {"used": 700, "available": 5280},
                        "ICESTORM_PLL": {"used": 1, "available": 1}},
        "critical_paths": []}).encode(),
    "cbm_board.bin": bytes(range(256)) * 400,
}
#: what a failed plan has written when it fails
FAILED = {k: PRODUCTS[k] for k in ("build_cbm_board.sh", "cbm_board.il", "cbm_board.rpt")}


class FakePlan:
    def __init__(self, fail):
        self.fail = fail

    def execute_local(self, root, env=None):
        for name, data in (FAILED if self.fail else PRODUCTS).items():
            with open(os.path.join(root, name), "wb") as f:
                f.write(data)
        if self.fail:
            raise RuntimeError("nextpnr-ice40 failed")


class FakePlatform:
    default_clk_frequency = 12e6

    def __init__(self, fail=False):
        self.fail = fail

    def build(self, top, name, do_build, nextpnr_opts):
        assert not do_build and name == "cbm_board"
        # never elaborated here: silence Amaranth's "created but never used" for the top and
        # the elaboratables it holds
        for e in (top, *vars(top).values()):
            if hasattr(e, "elaborate"):
                e._MustUse__silence = True
        return FakePlan(self.fail)


def install(fail=False):
    """Make ``host.toolchain.board`` build with the stand-in (no tools needed)."""
    from host.toolchain import board
    board._platform = lambda b: FakePlatform(fail)
    board.find_tool = lambda name: name


def build(out_dir, fail=False):
    from host.toolchain.board import build_board
    from machine import Design, machine_config
    install(fail)
    return build_board("icebreaker", Design(machine_config("4x2x2", "cho-song"), 1), out_dir)


if __name__ == "__main__":
    build(sys.argv[1], fail=len(sys.argv) > 2)
    print("built")
