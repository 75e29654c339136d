"""``cbm vectors --replay``: the golden vectors on every simulator, and its refusals."""

import shutil

from host.commands.cli import main as cbm
from repo_paths import VECTORS


def test_replay_on_the_emulator(capsys):
    assert cbm(["vectors", "--replay", "emulator"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 8 and all(l.endswith(": ok") for l in out)


def test_replay_on_the_gateware_simulation_of_one_case(tmp_path, capsys):
    src = VECTORS
    dst = tmp_path / "v"
    shutil.copytree(src, dst)
    (dst / "index.json").write_text('{"format": "cbm-vectors", "version": 1, "cases": ["codi-1bit-5x3x4"]}\n')
    assert cbm(["vectors", "--replay", "sim", "--lanes", "5", "--out", str(dst)]) == 0
    assert capsys.readouterr().out.strip() == "codi-1bit-5x3x4 (5 lanes): ok"


def test_replay_reports_a_mismatch(tmp_path, capsys):
    src = VECTORS
    dst = tmp_path / "v"
    shutil.copytree(src, dst)
    # the damaged case alone (each case is a machine of its own to compile for Verilator;
    # every case passing under Verilator is the slow test_verilator check)
    (dst / "index.json").write_text('{"format": "cbm-vectors", "version": 1, "cases": ["cho-song-6x4x5"]}\n')
    path = dst / "cho-song-6x4x5" / "signal.hex"
    lines = path.read_text().splitlines()
    k = 39 * 120 + 80                      # step 40 (the end of the last burst), cell 80
    lines[k] = f"{int(lines[k], 16) ^ 0x20:03x}"
    path.write_text("\n".join(lines) + "\n")
    assert cbm(["vectors", "--replay", "verilator", "--lanes", "2", "--out", str(dst)]) == 1
    out = capsys.readouterr().out
    assert "cho-song-6x4x5 (2 lanes): FAIL: after signaling step 40, cell 80 differs" in out


def test_unknown_simulator(capsys):
    assert cbm(["vectors", "--replay", "modelsim"]) == 2
    assert "unknown simulator 'modelsim'; simulators: emulator, sim, verilator, icarus" in capsys.readouterr().err
