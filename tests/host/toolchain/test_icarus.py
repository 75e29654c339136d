"""Golden vectors as protocol word streams, replayed by a Verilog test bench under Icarus."""

import os
import shutil

import pytest

from emulator.vectors import load_vectors
from host.device.protocol import Protocol
from host.toolchain.icarus import case_streams, run_icarus, write_streams, ReplayError
from machine import Design
from repo_paths import VECTORS

#: outside CI Icarus Verilog is optional (the test skips with this reason); in CI (``CI`` set,
#: as ``.ci/run`` runs) it is required, so a missing tool fails the test instead of hiding it
needs_icarus = pytest.mark.skipif(shutil.which("iverilog") is None and not os.environ.get("CI"),
                                  reason="Icarus Verilog is optional outside CI (apt-get install iverilog); "
                                         ".ci/run installs it")


@pytest.fixture(scope="module")
def cases():
    return load_vectors(VECTORS)


def test_streams_follow_the_protocol(cases):
    case = cases[0]
    cmd, rsp = case_streams(case, 1)
    p = Protocol(Design(case.config, 1))
    N = case.config.n_cells
    assert cmd[:N + 1] == p.load_genotype(case.segments).words
    assert cmd[N + 1] == p.grow().words[0]
    # acknowledges carry last (bit 32); the GROW acknowledge holds the ticks
    assert rsp[0] == (1 << 32) | (0x10 << 24)
    assert rsp[1] == (1 << 32) | (0x20 << 24) | case.ticks | (int(case.stable) << 16)
    acks = sum(1 for w in rsp if w >> 32)
    assert acks == 3 + 3 * len(case.bursts)
    assert sum(1 for w in rsp if not w >> 32) == N * (1 + len(case.bursts)) + \
        case.config.n_channels * len(case.bursts)


@needs_icarus
def test_every_golden_vector_passes_under_icarus(cases):
    for case in cases:
        ok, msg = run_icarus(case, lanes=1)
        assert ok, f"{case.name}: {msg}"


@needs_icarus
def test_icarus_replay_detects_a_wrong_expectation(cases, tmp_path):
    case = next(c for c in cases if c.name == "codi-1bit-5x3x4")
    case.bursts[2].channels[0] += 1
    ok, msg = run_icarus(case, lanes=5)
    assert not ok and msg.startswith("FAIL response word")


def test_exported_streams_and_testbench(cases, tmp_path):
    n_cmd, n_rsp = write_streams(cases[0], tmp_path, 2)
    assert len((tmp_path / "cmd.hex").read_text().split()) == n_cmd
    assert len((tmp_path / "expect.hex").read_text().split()) == n_rsp
    assert "module cbm_replay_tb" in (tmp_path / "replay_tb.v").read_text()
    assert "module cbm_machine" in (tmp_path / "cbm_machine.v").read_text()


def test_missing_icarus_is_one_clear_error(monkeypatch, cases):
    import host.toolchain.icarus as r
    monkeypatch.setattr(r.shutil, "which", lambda tool: None)
    with pytest.raises(ReplayError, match="Icarus Verilog \\(iverilog\\) is not installed; install it with: apt-get install iverilog"):
        run_icarus(cases[0])
