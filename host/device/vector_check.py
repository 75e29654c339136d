"""Replay the golden vectors (``emulator/sim_vectors/``) on the devices.

``emulator``: the golden model itself; ``sim``: the gateware in Amaranth's simulator;
``verilator``: the generated Verilog compiled with Verilator.  The hardware back ends are
driven through the host protocol: load, grow (ticks, stable and the grown phenotype
compared), then every burst (channel sums and the phenotype after it).  (The fourth
simulator of ``cbm vectors --replay``, Icarus Verilog, is an outside tool:
``host.toolchain.icarus``.)
"""

import numpy as np

from emulator.vectors import check_case
from machine.errors import ConfigError
from machine import Design

__all__ = ["SIMULATORS", "replay_case"]

#: the devices the vectors replay on
SIMULATORS = ("emulator", "sim", "verilator")


def _on_device(case, device, lanes):
    from . import open_device
    dev = open_device(device, Design.of(case.config, lanes), 1)
    try:
        dev.load_genotype(case.segments[None])
        ticks, stable = dev.grow()
        if (int(ticks[0]), bool(stable[0])) != (case.ticks, case.stable):
            return [f"growth took {int(ticks[0])} ticks (stable={bool(stable[0])}), expected "
                    f"{case.ticks} (stable={case.stable})"]
        bad = np.flatnonzero(dev.read_phenotype()[0] != case.growth_words[-1])
        if bad.size:
            return [f"after growth, cell {int(bad[0])} differs"]
        step = 0
        for k, b in enumerate(case.bursts):
            dev.signal(np.array([b.drives]), b.steps)
            out = dev.read_outputs()[0].tolist()
            if out != b.channels:
                return [f"burst {k}: channels {out}, expected {b.channels}"]
            step += b.steps
            bad = np.flatnonzero(dev.read_phenotype()[0] != case.signal_words[step - 1])
            if bad.size:
                return [f"after signaling step {step}, cell {int(bad[0])} differs"]
        return []
    finally:
        dev.close()


def replay_case(case, simulator="emulator", lanes=1):
    """Mismatches of one case on one simulator (empty list = pass)."""
    if simulator == "emulator":
        return check_case(case)
    if simulator in ("sim", "verilator"):
        return _on_device(case, simulator, lanes)
    raise ConfigError(f"unknown simulator {simulator!r}; simulators: {', '.join(SIMULATORS)}")
