"""host.toolchain.reports: the tools' output read (captured Yosys and nextpnr output in
``tests/host/toolchain/data/``, see its README)."""

import os

import pytest

from host.toolchain import reports

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def data(name):
    with open(os.path.join(DATA, name)) as f:
        return f.read()


def test_parse_yosys_stat_ice40():
    s = reports.parse_yosys_stat(data("ice40_8x8x8_L4_stat.json"), "ice40")
    c = s["cells"]
    assert s["luts"] == c["SB_LUT4"] == 1861
    assert s["ffs"] == c["SB_DFF"] + c["SB_DFFE"] + c["SB_DFFESR"] + c["SB_DFFSR"] == 1350
    assert s["brams"] == 15 and s["carries"] == c["SB_CARRY"] and s["lutram"] == 0
    assert s["yosys"].startswith("Yosys 0.70")


def test_parse_yosys_stat_ecp5():
    s = reports.parse_yosys_stat(data("ecp5_8x8x8_L8_stat.json"), "ecp5")
    c = s["cells"]
    assert s["luts"] == c["LUT4"] and s["ffs"] == c["TRELLIS_FF"]
    assert s["brams"] == c["DP16KD"] and s["carries"] == c["CCU2C"]
    assert s["lutram"] == c["TRELLIS_DPR16X4"] > 0


def test_parse_nextpnr_report_ice40():
    r = reports.parse_nextpnr_report(data("ice40_8x8x8_L4_report.json"))
    assert r["clock"] == "clk$SB_IO_IN_$glb_clk"
    assert r["fmax_mhz"] == pytest.approx(52.00, abs=0.005)
    assert r["utilisation"]["ICESTORM_LC"] == (2982, 7680)
    assert r["utilisation"]["ICESTORM_RAM"] == (15, 32)
    assert r["utilisation"]["SB_IO"] == (73, 206)
    frm, to = r["critical_path"]            # the clk -> clk path, not an I/O path
    assert frm and to and not frm.startswith("<")


def test_parse_nextpnr_report_ecp5():
    r = reports.parse_nextpnr_report(data("ecp5_8x8x8_L8_report.json"))
    assert r["clock"] == "$glbnet$clk$TRELLIS_IO_IN"
    assert r["fmax_mhz"] > 0
    used, avail = r["utilisation"]["TRELLIS_COMB"]
    assert avail == 83640 and 0 < used < avail
    assert r["utilisation"]["DP16KD"][1] == 208


def test_parse_nextpnr_log_takes_the_post_route_fmax():
    log = data("ice40_8x8x8_L4_nextpnr.log")
    r = reports.parse_nextpnr_log(log)
    # the log reports 53.54 MHz after placement and 52.00 MHz after routing
    assert "53.54 MHz" in log
    assert r["fmax_mhz"] == pytest.approx(52.00)
    assert r["clock"] == "clk$SB_IO_IN_$glb_clk"
    assert r["utilisation"]["ICESTORM_LC"] == (2982, 7680)
    assert r["utilisation"]["SB_WARMBOOT"] == (0, 1)
    assert r["error"] is None
    # the report and the log agree
    assert reports.parse_nextpnr_report(data("ice40_8x8x8_L4_report.json"))["utilisation"] \
        == r["utilisation"]


def test_parse_nextpnr_log_of_a_failed_run():
    r = reports.parse_nextpnr_log(data("ice40_4x4x4_L1_hx1k_nextpnr.log"))
    assert r["fmax_mhz"] is None
    assert r["utilisation"]["ICESTORM_LC"] == (1443, 1280)
    assert r["error"].startswith("ERROR: Failed to expand region")


def test_critical_path_summary():
    log = """Info: Critical path report for clock 'clk' (posedge -> posedge):
Info: curr total
Info:   clk-to-q  0.52  0.52 Source sweep.cell0.rx_1_TRELLIS_FF_Q.Q
Info:    routing  1.10  1.62 Net sweep.cell0.rx_1 (1,1) -> (2,2)
Info:                          Sink a.B
Info:      logic  0.24  1.86 Source sweep.cell0.sum_LUT4_Z.F
Info:    routing  0.50  2.36 Net x (2,2) -> (3,3)
Info:      logic  0.24  2.60 Source sweep.cell0.sum_LUT4_Z_1.F
Info:    routing  0.40  3.00 Net y (3,3) -> (3,4)
Info:      setup  0.00  3.00 Source sweep.cell0.sum_2_TRELLIS_FF_Q.DI
Info: 1.00 ns logic, 2.00 ns routing
"""
    assert reports.critical_path_summary(log) == {
        "clock": "clk", "from": "sweep.cell0.rx_1_TRELLIS_FF_Q", "to": "sweep.cell0.sum_2_TRELLIS_FF_Q",
        "levels": 2, "logic_ns": 1.0, "routing_ns": 2.0}
    assert reports.critical_path_summary("Info: nothing here") is None
