"""Replay of every golden vector case (emulator/sim_vectors/, emulator.vectors) through the gateware.

Each case runs on the machine built for its configuration, with one lane and with the
largest lane count up to 4 that divides X: LOAD_GENOTYPE, GROW (the phenotype memory is
compared with the case after every growth tick, and the ticks and stability at the end),
then the case's bursts (the memory after every signaling step, the channel sums after every
burst); every command's cycle count is checked against ``machine.timing``.
"""

import numpy as np
import pytest

from emulator.vectors import load_vectors
from hdl.machine import Machine
from host.device.sim_driver import peek_phenotype, simulate
from machine import Design
from repo_paths import VECTORS

CASES = load_vectors(VECTORS)


def _lane_counts(X):
    best = max(d for d in (1, 2, 3, 4) if X % d == 0)
    return sorted({1, best})


PARAMS = [(case, lanes) for case in CASES for lanes in _lane_counts(case.config.size[0])]


def test_the_vector_set_is_there():
    assert len(CASES) >= 8
    assert {"cho-song", "codi-1bit"} <= {c.config.preset.name for c in CASES}


@pytest.mark.parametrize("case,lanes", PARAMS, ids=[f"{c.name}-L{l}" for c, l in PARAMS])
def test_vector_case_replays_on_the_gateware(case, lanes):
    cfg = case.config
    mach = Machine(Design(cfg, lanes))
    tm = mach.timing
    problems = []
    seen = {"tick": 0, "step": 0}

    def after_tick(ctx):
        t = seen["tick"]
        if t < case.ticks:
            got = peek_phenotype(ctx, mach)
            if not np.array_equal(got, case.growth_words[t]):
                problems.append(f"after growth tick {t + 1}: {int((got != case.growth_words[t]).sum())} cells differ")
        seen["tick"] += 1

    def after_step(ctx):
        s = seen["step"]
        got = peek_phenotype(ctx, mach)
        if not np.array_equal(got, case.signal_words[s]):
            problems.append(f"after signaling step {s + 1}: {int((got != case.signal_words[s]).sum())} cells differ")
        seen["step"] += 1

    async def tb(ctx, drv):
        r = await drv.load_genotype(ctx, case.segments)
        if r.cycles != tm.load_genotype():
            problems.append(f"LOAD_GENOTYPE took {r.cycles} cycles")
        r = await drv.run(ctx, drv.protocol.grow(), watch=(mach.pass_done, after_tick))
        if (r.result.ticks, r.result.stable) != (case.ticks, case.stable):
            problems.append(f"GROW gave {r.result}, the case {case.ticks} ticks, stable={case.stable}")
        if r.cycles != tm.grow(case.ticks):
            problems.append(f"GROW took {r.cycles} cycles, model {tm.grow(case.ticks)}")
        for b, burst in enumerate(case.bursts):
            r = await drv.run(ctx, drv.protocol.signal(burst.drives, burst.steps),
                              watch=(mach.pass_done, after_step))
            if r.cycles != tm.signal(burst.steps):
                problems.append(f"burst {b}: SIGNAL took {r.cycles} cycles, model {tm.signal(burst.steps)}")
            out = (await drv.read_outputs(ctx)).result
            if out.tolist() != burst.channels:
                problems.append(f"burst {b}: channels {out.tolist()}, the case {burst.channels}")
        r = await drv.read_phenotype(ctx)
        if case.total_steps and not np.array_equal(r.result, case.signal_words[-1]):
            problems.append("READ_PHENOTYPE at the end differs")

    simulate(mach, tb)
    assert seen["tick"] == case.ticks and seen["step"] == case.total_steps
    assert not problems, problems[:5]
