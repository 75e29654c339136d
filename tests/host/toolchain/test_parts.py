"""host.toolchain.parts: the FPGA parts and the fit check (nextpnr logs captured in
``tests/host/toolchain/data/``)."""

import os

import pytest

from machine.errors import CbmError
from host.toolchain import parts, reports, tools

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def data(name):
    with open(os.path.join(DATA, name)) as f:
        return f.read()


def test_fit_check_names_the_logic_cells():
    util = reports.parse_nextpnr_log(data("ice40_4x4x4_L1_hx1k_nextpnr.log"))["utilisation"]
    with pytest.raises(parts.FitError) as e:
        parts.check_fit(util, "4x4x4 cho-song with 1 lane", "ice40", "hx1k")
    assert str(e.value) == ("4x4x4 cho-song with 1 lane needs 1443 logic cells (ICESTORM_LC); "
                            "the iCE40 HX1K tq144 has 1280")
    assert (e.value.resource, e.value.used, e.value.available) == ("ICESTORM_LC", 1443, 1280)
    assert isinstance(e.value, CbmError)


def test_fit_check_names_the_io_pins():
    util = reports.parse_nextpnr_log(data("ice40_4x4x4_L1_up5k_nextpnr.log"))["utilisation"]
    with pytest.raises(parts.FitError, match=r"needs 73 I/O pins \(SB_IO\); the iCE40 UP5K "
                                             r"sg48 has 39$"):
        parts.check_fit(util, "4x4x4 cho-song with 1 lane", "ice40", "up5k")


def test_fit_check_passes_a_design_that_fits():
    util = reports.parse_nextpnr_log(data("ice40_8x8x8_L4_nextpnr.log"))["utilisation"]
    parts.check_fit(util, "8x8x8 cho-song with 4 lanes", "ice40", "hx8k")
    util["ICESTORM_RAM"] = (33, 32)
    with pytest.raises(parts.FitError, match=r"needs 33 block RAMs \(ICESTORM_RAM\)"):
        parts.check_fit(util, "8x8x8 cho-song with 4 lanes", "ice40", "hx8k")


def test_parts_and_defaults():
    t, p = parts.find_part("ice40")
    assert (p.flag, p.package, p.title) == ("--hx8k", "ct256", "iCE40 HX8K")
    t, p = parts.find_part("ecp5")
    assert (p.flag, p.package, p.title) == ("--85k", "CABGA381", "ECP5 LFE5U-85F")
    assert parts.find_part("ECP5", "LFE5UM5G-85F")[1].flag == "--um5g-85k"
    assert parts.find_part("ice40", "UP5K")[1].flag == "--up5k"
    assert parts.find_part("ecp5", "25k")[1].title == "ECP5 LFE5U-25F"


def test_unknown_target_and_part():
    with pytest.raises(tools.SynthError,
                       match=r"^unknown target 'gowin'; known targets: ice40, ecp5$"):
        parts.find_part("gowin")
    with pytest.raises(tools.SynthError, match=r"^unknown ice40 part 'hx9k'; known parts: hx1k, "
                                               r"hx4k, hx8k, lp8k, up5k$"):
        parts.find_part("ice40", "hx9k")
    with pytest.raises(tools.SynthError, match=r"^unknown ecp5 part 'hx8k'; known parts: 12k, 25k"):
        parts.find_part("ecp5", "hx8k")
