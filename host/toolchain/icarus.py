"""Golden vectors as host-protocol word streams, and their replay under Icarus Verilog.

``case_streams(case, lanes)`` turns a ``sim_vectors`` case into the words a host sends
(LOAD_GENOTYPE, GROW, READ_PHENOTYPE, then per burst SIGNAL, READ_OUTPUTS,
READ_PHENOTYPE) and the exact response words the machine must answer, so that any Verilog
simulator can replay the case with the self-checking test bench ``replay_tb.v``.
``run_icarus`` does that with Icarus Verilog (``iverilog`` and ``vvp``).
"""

import os
import shutil
import subprocess
import tempfile
from importlib import resources

from machine.errors import CbmError
from machine.files import write_atomic
from host.device.protocol import Protocol
from machine.protocol import (OP_LOAD_GENOTYPE, OP_GROW, OP_READ_PHENOTYPE, OP_SIGNAL, OP_READ_OUTPUTS, STABLE_BIT)
from machine import Design

__all__ = ["case_streams", "write_streams", "run_icarus", "testbench_source", "ReplayError"]

LAST = 1 << 32


class ReplayError(CbmError):
    """A simulator that is missing or could not run the replay."""


def _ack(op, result=0):
    return LAST | (op << 24) | result


def case_streams(case, lanes=1):
    """``(command words, expected response words)`` for one vector case."""
    p = Protocol(Design(case.config, lanes))
    cmd, rsp = [], []
    cmd += p.load_genotype(case.segments).words
    rsp.append(_ack(OP_LOAD_GENOTYPE))
    cmd += p.grow().words
    rsp.append(_ack(OP_GROW, case.ticks | (int(case.stable) << STABLE_BIT)))
    cmd += p.read_phenotype().words
    rsp += [int(w) for w in case.growth_words[-1]] + [_ack(OP_READ_PHENOTYPE)]
    step = 0
    for b in case.bursts:
        cmd += p.signal(b.drives, b.steps).words
        rsp.append(_ack(OP_SIGNAL, b.steps))
        cmd += p.read_outputs().words
        rsp += [v & 0xFFFFFFFF for v in b.channels] + [_ack(OP_READ_OUTPUTS)]
        step += b.steps
        cmd += p.read_phenotype().words
        rsp += [int(w) for w in case.signal_words[step - 1]] + [_ack(OP_READ_PHENOTYPE)]
    return cmd, rsp


def testbench_source():
    return resources.files("host.toolchain").joinpath("replay_tb.v").read_text()


def write_streams(case, folder, lanes=1):
    """Write ``cmd.hex``, ``expect.hex``, ``cbm_machine.v`` and ``replay_tb.v`` into ``folder``."""
    from hdl.verilog import convert
    os.makedirs(folder, exist_ok=True)
    cmd, rsp = case_streams(case, lanes)
    write_atomic(os.path.join(folder, "cmd.hex"), "".join(f"{w:08x}\n" for w in cmd))
    write_atomic(os.path.join(folder, "expect.hex"), "".join(f"{w:09x}\n" for w in rsp))
    write_atomic(os.path.join(folder, "cbm_machine.v"), convert(Design(case.config, lanes)))
    write_atomic(os.path.join(folder, "replay_tb.v"), testbench_source())
    return len(cmd), len(rsp)


def run_icarus(case, lanes=1, keep=None):
    """Replay one case under Icarus Verilog; returns ``(passed, message)``."""
    for tool in ("iverilog", "vvp"):
        if shutil.which(tool) is None:
            raise ReplayError(f"Icarus Verilog ({tool}) is not installed; install it with: "
                              f"apt-get install iverilog")
    work = keep or tempfile.mkdtemp(prefix="cbm-icarus-")
    try:
        n_cmd, n_rsp = write_streams(case, work, lanes)
        build = ["iverilog", "-g2005", "-o", "replay.vvp", "-s", "cbm_replay_tb",
                 f"-Pcbm_replay_tb.N_CMD={n_cmd}", f"-Pcbm_replay_tb.N_RSP={n_rsp}",
                 "replay_tb.v", "cbm_machine.v"]
        r = subprocess.run(build, cwd=work, capture_output=True, text=True)
        if r.returncode:
            raise ReplayError(f"iverilog could not compile the machine: {(r.stderr or r.stdout).strip()[:300]}")
        r = subprocess.run(["vvp", "-n", "replay.vvp"], cwd=work, capture_output=True, text=True)
        lines = [l for l in r.stdout.splitlines() if l.startswith(("PASS", "FAIL"))]
        if not lines:
            raise ReplayError(f"vvp gave no verdict: {(r.stderr or r.stdout).strip()[:300]}")
        return lines[0].startswith("PASS") and len(lines) == 1, "; ".join(lines)
    finally:
        if keep is None:
            shutil.rmtree(work, ignore_errors=True)
