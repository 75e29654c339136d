"""What the tools report, read: Yosys's cell counts, nextpnr's utilisation, Fmax and critical
path, and the figures of one run (``SynthReport``).
"""

import json
import re
from dataclasses import asdict, dataclass

from .parts import find_part

__all__ = ["SynthReport", "parse_yosys_stat", "parse_nextpnr_report", "parse_nextpnr_log",
           "critical_path_summary", "CBM_UPDATES_PER_FPGA", "CAM8_UPDATES"]

#: the CAM-Brain Machine's quoted speed per FPGA: 130e9 cell updates/s over 72 XC6264 chips
CBM_UPDATES_PER_FPGA = 130e9 / 72
#: the MIT CAM-8's quoted speed (16-bit cell updates per second)
CAM8_UPDATES = 2e8



def parse_yosys_stat(text, target="ice40"):
    """Cell counts from Yosys's ``stat -json`` output.

    Returns ``{"luts", "ffs", "brams", "carries", "lutram", "cells": {type: n}, "yosys"}``
    for the whole (flattened) design.
    """
    t, _ = find_part(target)
    d = json.loads(text)
    cells = dict(d["design"]["num_cells_by_type"])
    return {
        "luts": sum(cells.get(c, 0) for c in t.lut),
        "ffs": sum(n for c, n in cells.items() if c.startswith(t.ff_prefix)),
        "brams": cells.get(t.bram, 0),
        "carries": cells.get(t.carry, 0),
        "lutram": cells.get(t.lutram, 0) if t.lutram else 0,
        "cells": cells,
        "yosys": d.get("creator", ""),
    }


def _pick_clock(fmax):
    """The clock entry of nextpnr's ``fmax`` map: the design's ``clk`` net (else the slowest)."""
    if not fmax:
        return None
    named = {k: v for k, v in fmax.items() if re.search(r"(^|\W)clk($|\W)", k)}
    pool = named or fmax
    return min(pool.items(), key=lambda kv: kv[1]["achieved"])


def parse_nextpnr_report(text):
    """Fmax and utilisation from nextpnr's ``--report`` JSON.

    Returns ``{"fmax_mhz", "clock", "utilisation": {resource: (used, available)},
    "critical_path": (from cell, to cell) or None}``.
    """
    d = json.loads(text)
    clock = _pick_clock(d.get("fmax", {}))
    util = {k: (int(v["used"]), int(v["available"])) for k, v in d.get("utilization", {}).items()}
    path = None
    for cp in d.get("critical_paths", []):
        if clock and cp.get("from", "").endswith(clock[0]) and cp.get("to", "").endswith(clock[0]) \
                and cp.get("path"):
            path = (cp["path"][0]["from"]["cell"], cp["path"][-1]["to"]["cell"])
            break
    return {"fmax_mhz": clock[1]["achieved"] if clock else None,
            "clock": clock[0] if clock else None, "utilisation": util, "critical_path": path}


_UTIL_RE = re.compile(r"^Info:\s+(\w+):\s+(\d+)/\s*(\d+)\s+\d+%", re.M)
_FMAX_RE = re.compile(r"Max frequency for clock '([^']+)': ([\d.]+) MHz")


def parse_nextpnr_log(text):
    """Utilisation (the last "Device utilisation" table), Fmax (the last report of each
    clock, i.e. after routing) and the first ERROR line from a nextpnr log."""
    util = {}
    blocks = text.split("Device utilisation:")
    if len(blocks) > 1:
        for m in _UTIL_RE.finditer(blocks[-1].split("\n\n", 1)[0]):
            util[m.group(1)] = (int(m.group(2)), int(m.group(3)))
    fmax = {}
    for m in _FMAX_RE.finditer(text):
        fmax[m.group(1)] = {"achieved": float(m.group(2))}
    clock = _pick_clock(fmax)
    err = next((ln.strip() for ln in text.splitlines() if ln.startswith("ERROR:")), None)
    return {"fmax_mhz": clock[1]["achieved"] if clock else None,
            "clock": clock[0] if clock else None, "utilisation": util, "error": err}


_CP_RE = re.compile(r"Critical path report for clock '([^']*)' \(posedge -> posedge\):")


def critical_path_summary(log):
    """The last register-to-register critical path in a nextpnr log: ``{"clock", "from",
    "to", "levels", "logic_ns", "routing_ns"}`` (``levels``: the logic cells on the path),
    or None when the log has none."""
    parts = _CP_RE.split(log)
    if len(parts) < 3:
        return None
    clock, body = parts[-2], parts[-1]
    end = re.search(r"Info: ([\d.]+) ns logic, ([\d.]+) ns routing", body)
    if not end:
        return None
    body = body[:end.start()]
    cells = re.findall(r"Info:\s+(clk-to-q|logic|setup)\s+[\d.]+\s+[\d.]+\s+Source\s+(\S+)", body)
    if not cells:
        return None
    strip = lambda c: c.rsplit(".", 1)[0]
    return {"clock": clock, "from": strip(cells[0][1]), "to": strip(cells[-1][1]),
            "levels": sum(1 for kind, _ in cells if kind == "logic"),
            "logic_ns": float(end.group(1)), "routing_ns": float(end.group(2))}


@dataclass
class SynthReport:
    """What one synthesis and place-and-route of one configuration gave."""
    target: str
    part: str                    # title, e.g. "iCE40 HX8K"
    package: str
    size: str                    # "8x8x8"
    preset: str
    lanes: int
    cells: int                   # N
    luts: int                    # LUT4 cells after synthesis
    ffs: int
    brams: int
    carries: int
    lutram: int                  # ECP5 TRELLIS_DPR16X4 (16x4 LUT-RAM) cells
    logic_used: int              # nextpnr: ICESTORM_LC / TRELLIS_COMB
    logic_available: int
    bram_available: int
    utilisation: dict            # nextpnr resource -> [used, available]
    fmax_mhz: float
    freq_mhz: float              # the clock constraint
    seed: int
    clock: str
    critical_path: list | None   # [from cell, to cell]
    pass_period: int             # cycles per pass, W + R + PIPELINE_STAGES + 1
    yosys_flow: str              # the Yosys synthesis command used
    yosys_s: float
    nextpnr_s: float
    modules: int = 1             # machines on the chip (hdl.modules.ModuleArray above 1)

    @property
    def logic_percent(self):
        return 100.0 * self.logic_used / self.logic_available

    @property
    def bram_percent(self):
        return 100.0 * self.brams / self.bram_available if self.bram_available else 0.0

    @property
    def peak_updates(self):
        """Cell updates per second if every lane of every module updated a cell every
        cycle: modules x lanes x Fmax."""
        return self.modules * self.lanes * self.fmax_mhz * 1e6

    @property
    def effective_updates(self):
        """Cell updates per second over long bursts running on every module at once:
        modules x N / pass_period x Fmax."""
        return self.modules * self.cells / self.pass_period * self.fmax_mhz * 1e6

    def as_dict(self):
        d = asdict(self)
        d.update(logic_percent=self.logic_percent, bram_percent=self.bram_percent,
                 peak_updates_per_s=self.peak_updates,
                 effective_updates_per_s=self.effective_updates)
        return d


