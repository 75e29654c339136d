"""host.toolchain.board and ``cbm build``: PLL settings, bad input, and a real bitstream
build of a small machine for the iCEBreaker (about 20 s)."""

import json

import pytest

from hdl.board_top import Ecp5Pll, Ice40Pll
from host.commands.cli import main
from host.toolchain.board import BOARDS, find_board
from machine.errors import ConfigError


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("fin,fout", [(25e6, 100e6), (25e6, 50e6), (25e6, 75e6), (25e6, 120e6)])
def test_ecp5_pll_settings(fin, fout):
    p = Ecp5Pll.for_freq(fin, fout)
    assert p.out_hz == pytest.approx(fout, rel=0.01)
    assert 400e6 <= p.out_hz * p.op_div <= 800e6 and fin / p.in_div >= 3.125e6


@pytest.mark.parametrize("fin,fout", [(12e6, 24e6), (12e6, 48e6), (12e6, 30e6)])
def test_ice40_pll_settings(fin, fout):
    p = Ice40Pll.for_freq(fin, fout)
    assert p.out_hz == pytest.approx(fout, rel=0.02)
    pfd = fin / (p.divr + 1)
    assert 10e6 <= pfd <= 133e6 and 533e6 <= pfd * (p.divf + 1) <= 1066e6


def test_icepll_agrees_for_the_icebreaker():
    # icepll -i 12 -o 24: DIVR 0, DIVF 63, DIVQ 5, FILTER_RANGE 1
    p = Ice40Pll.for_freq(12e6, 24e6)
    assert (p.divr, p.divf, p.divq, p.filter_range) == (0, 63, 5, 1)


def test_boards_and_refusals(capsys, tmp_path):
    assert {"ulx3s-85f", "icebreaker"} <= set(BOARDS)
    with pytest.raises(ConfigError, match="unknown board 'de10'; boards: ulx3s-85f"):
        find_board("de10")
    rc, out, err = run(capsys, "build", "--board", "de10", "--out", str(tmp_path / "b"))
    assert rc == 2 and err.startswith("cbm build: error: unknown board 'de10'") and err.count("\n") == 1
    rc, out, err = run(capsys, "build", "--board", "icebreaker", "--size", "4x2x2",
                       "--baud", "9000000", "--out", str(tmp_path / "b"))
    assert rc == 2 and "baud 9000000 is too fast for a 24 MHz clock" in err
    rc, out, err = run(capsys, "build", "--board", "icebreaker", "--size", "6x2x2", "--lanes", "4",
                       "--out", str(tmp_path / "b"))
    assert rc == 2 and "lanes (4) must divide the box's X size (6)" in err


def build(capsys, out_dir, board, size, image_bytes):
    """``cbm build`` of a small machine: checks the bitstream's size; the build report and
    what was printed."""
    rc, out, err = run(capsys, "build", "--board", board, "--size", size, "--out", str(out_dir))
    assert rc == 0, err
    bit = out_dir / "cbm_board.bin"
    assert bit.is_file() and bit.stat().st_size > image_bytes
    return json.loads((out_dir / "build.json").read_text()), out


@pytest.mark.slow          # about 4 minutes of place and route on the UP5K: the HX8K build below
def test_cbm_build_icebreaker_bitstream(capsys, tmp_path):   # is the default run's bitstream
    doc, out = build(capsys, tmp_path / "ib", "icebreaker", "4x4x2", 100_000)   # UP5K: ~104 kB
    assert doc["board"] == "icebreaker" and doc["freq_mhz"] == 24.0 and doc["timing_met"]
    assert doc["utilisation"]["ICESTORM_PLL"][0] == 1
    assert doc["divisor"] == round(24e6 / 115200)
    assert "load it with: openFPGALoader" in out and "not tried on hardware" in out


def test_cbm_build_ice40_hx8k_bitstream_with_a_pll_fed_from_a_plain_pin(capsys, tmp_path):
    # the HX8K Breakout's 12 MHz pin is no PLL pad: SB_PLL40_PAD fails to pack there
    assert not find_board("ice40-hx8k-b-evn").pll_pad and find_board("icebreaker").pll_pad
    out_dir = tmp_path / "hx"
    doc, _ = build(capsys, out_dir, "ice40-hx8k-b-evn", "4x4x2", 130_000)      # HX8K: ~135 kB
    assert doc["board"] == "ice40-hx8k-b-evn" and doc["freq_mhz"] == 48.0 and doc["timing_met"]
    assert doc["utilisation"]["ICESTORM_PLL"][0] == 1
    assert "SB_PLL40_CORE" in (out_dir / "cbm_board.il").read_text()
