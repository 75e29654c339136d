"""A brain paged through the gateware (``host.device.brain``) against the golden model
(``emulator.brain``): random small brains (both presets, shared configurations, feedback
loops, fan-in) and the example brain on Verilator, a tiny one on the Amaranth simulator,
the paging logic on the golden-model device; outputs, every channel, the growth the
machines did and the final states identical, and the cycles per brain step of the timing
model equal to what the machines' STATUS counters count."""

import numpy as np
import pytest

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator.brain as golden
from machine.brain import Brain, config_groups
# ------------------------------------------------------------------------------------------

import host.device.brain as paged
from brain_cases import random_brain_dict, random_inputs
from repo_paths import BRAINS

#: seeds of ``random_brain_dict(seed, 3, 4)`` whose modules all show activity that crosses
#: connections: 75 (two cho-song 2x2x4 on one machine and a codi-1bit 4x4x3), 148 (three
#: codi-1bit 3x3x4 on one machine: the chromosomes paged too), 117 (two codi-1bit 2x2x2)
VERILATOR_SEEDS = (75, 148)
SIM_SEED = 117
SLOW_SEEDS = (4, 12, 21, 44, 69, 71, 74, 94, 104, 140, 159, 195, 202)


def _brain(seed):
    return Brain.from_dict(random_brain_dict(seed, max_modules=3, max_size=4))


def _same_run(brain, inputs, n_steps, device):
    """Run on ``device`` and on the golden model; every result identical; the state left
    open for more checks."""
    g = golden.BrainState(brain)
    tg = golden.run_brain(brain, inputs, n_steps, channels=True, state=g)
    st = paged.BrainState(brain, device)
    try:
        for pd, pg in zip(st.growth, g.growth):           # grown on the machine itself
            assert pd.phenotype == pg.phenotype
            np.testing.assert_array_equal(pd.ticks, pg.ticks)
            np.testing.assert_array_equal(pd.stable, pg.stable)
        tp = paged.run_brain(brain, inputs, n_steps, channels=True, state=st)
        np.testing.assert_array_equal(tp.outputs, tg.outputs)
        assert tp.outputs.shape == (n_steps, len(brain.outputs))
        for a, b in zip(tp.channels, tg.channels):
            np.testing.assert_array_equal(a, b)
        for pd, pg in zip(st.phenotypes(), g.phenotypes()):
            assert pd == pg
        assert st.brain_steps == n_steps
    except BaseException:
        st.close()
        raise
    return st, tg


def _counted(st, external):
    """One more brain step; the cycles each machine's STATUS counter counted for it."""
    before = st.counters()
    st.step(external)
    after = st.counters()
    return [a - b - paged.command_period(mac.device.timing, "status")
            for a, b, mac in zip(after, before, st.machines)]


def _check_random(seed, device, n_steps):
    brain = _brain(seed)
    rng = np.random.default_rng(seed)
    inputs = random_inputs(brain, n_steps + 1, rng)
    st, tg = _same_run(brain, inputs[:n_steps], n_steps, device)
    with st:
        if device in ("sim", "verilator"):
            # a fresh machine's counter starts at 0: growth, then the brain steps
            assert st.counters() == [mac.growth_cycles + n_steps * mac.cycles for mac in st.machines]
            assert _counted(st, inputs[n_steps]) == list(st.cycles)
    assert any((ch != 0).any() for ch in tg.channels)


@pytest.mark.parametrize("seed", VERILATOR_SEEDS)
def test_random_brains_paged_on_verilator_run_as_on_the_golden_model(seed):
    _check_random(seed, "verilator", 8)


def test_a_tiny_brain_paged_on_the_amaranth_simulator():
    _check_random(SIM_SEED, "sim", 3)


@pytest.mark.parametrize("seed", range(8))
def test_the_paging_on_the_golden_model_device(seed):
    """The paging logic without a gateware build: the golden model behind the protocol
    (``host.device.emulator``), the default random brains (up to 5 modules of up to 5^3)."""
    brain = Brain.from_dict(random_brain_dict(seed))
    st, _ = _same_run(brain, random_inputs(brain, 10, np.random.default_rng(seed)), 10, "emulator")
    st.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", SLOW_SEEDS)
def test_more_random_brains_paged_on_verilator(seed):
    _check_random(seed, "verilator", 10)


def test_the_example_brain_paged_on_verilator():
    brain = Brain.load(BRAINS / "loop3.json")
    inputs = brain.load_inputs(BRAINS / "loop3.inputs.json", 7)
    st, tg = _same_run(brain, inputs[:6], 6, "verilator")
    with st:
        assert (tg.outputs != 0).any()
        # two machines: left and right (4x4x4 cho-song) share one, the hub (6x6x6 codi-1bit)
        # has its own; docs/brain.md gives these figures
        assert [len(mac.members) for mac in st.machines] == [2, 1]
        assert st.cycles == (718, 1511) and st.cycles_per_step == 2229
        assert st.growth_cycles == 7288
        assert st.counters() == [mac.growth_cycles + 6 * mac.cycles for mac in st.machines]
        assert _counted(st, inputs[6]) == [718, 1511]


def test_the_cycle_formula():
    """``machine_cycles`` is the sum of the commands' periods and the documented formula."""
    brain = Brain.load(BRAINS / "loop3.json")
    for config, members in config_groups(brain):
        from machine import Design
        d = Design.of(config)
        t = d.timing
        N, n_in, C, K, P = config.n_cells, config.n_inputs, config.n_channels, brain.steps, t.pass_period
        load = (N + 2) if paged.pages_genotype(config, len(members)) else 0
        assert paged.machine_cycles(d, len(members), K) == len(members) * (2 * N + n_in + C + 12 + K * P + load)
    d = Design.of(brain.modules[2].config)
    assert paged.machine_cycles(d, 2, 8) == 2 * (1511 + 216 + 2)     # two hubs: chromosomes paged


def test_serial_names_one_board_per_configuration():
    from machine.errors import ConfigError
    brain = Brain.load(BRAINS / "loop3.json")
    with pytest.raises(ConfigError, match="one board per configuration, 2 here, so name 2 ports, not 3"):
        paged.BrainState(brain, "serial:a,b,c")


@pytest.mark.slow
def test_a_tiny_brain_paged_over_the_serial_line():
    """``serial:PORT``: one board per configuration, here the Verilated serial top behind
    a loopback port (``host.device.verilator_serial``); every command still checked
    against the timing model through the STATUS the link reads after it."""
    from host.device.verilator_serial import VerilatedSerial
    from machine import Design
    brain = _brain(SIM_SEED)
    (config, _), = config_groups(brain)
    with VerilatedSerial(Design.of(config), divisor=8) as bridge:
        st, _ = _same_run(brain, random_inputs(brain, 3, np.random.default_rng(SIM_SEED)), 3,
                          "serial:" + bridge.url)
        st.close()
        assert bridge.bad_frames == 0
