"""A brain resident on one chip (``host.device.resident``) against the golden model
(``emulator.brain``): random brains of one configuration (both presets, feedback loops,
fan-in, both modes) on Verilator and on the Amaranth simulator; outputs, every channel,
the growth the modules did on the chip and the final states identical; the brain steps'
cycles of the timing model equal to what module 0's STATUS counter counts; a brain in a
larger array; a board on a serial line (the Verilated serial top of a resident array), with
and without damaged bytes, every brain command timed by BRAIN_STATUS; the shipped example;
the brains resident mode refuses."""

import numpy as np
import pytest

# --- golden-model names (kept in one block) ---------------------------------------------
import emulator.brain as golden
from machine.brain import Brain
# ------------------------------------------------------------------------------------------

import host.device.resident as resident
from brain_cases import random_brain_dict, random_inputs
from host.device.base import DeviceError
from host.device.spec import DeviceSpec
from host.device.verilator_serial import ByteFaults, VerilatedSerial
from machine.errors import ConfigError
from repo_paths import BRAINS

#: ``random_brain_dict(seed, 3, 3, one_config=True)`` with activity across connections:
#: 2 (three 2x2x2 cho-song, both modes, self-loops, fan-in), 31 (two 2x2x3 codi-1bit, both
#: modes, a self-loop)
VERILATOR_SEEDS = (2, 31)
SIM_SEED = 36
SLOW_SEEDS = (33, 67, 112, 129, 140, 150, 187, 271, 284)


def _brain(seed):
    return Brain.from_dict(random_brain_dict(seed, 3, 3, one_config=True))


def _same_run(brain, inputs, n_steps, device, modules=None):
    """Run resident on ``device`` and on the golden model; every result identical; the
    state left open for more checks."""
    g = golden.BrainState(brain)
    tg = golden.run_brain(brain, inputs, n_steps, channels=True, state=g)
    st = resident.BrainState(brain, device, modules=modules)
    try:
        for pd, pg in zip(st.growth, g.growth):           # grown on the chip itself
            assert pd.phenotype == pg.phenotype
            np.testing.assert_array_equal(pd.ticks, pg.ticks)
            np.testing.assert_array_equal(pd.stable, pg.stable)
        tr = resident.run_brain(brain, inputs, n_steps, channels=True, state=st)
        np.testing.assert_array_equal(tr.outputs, tg.outputs)
        for a, b in zip(tr.channels, tg.channels):
            np.testing.assert_array_equal(a, b)
        for pd, pg in zip(st.phenotypes(), g.phenotypes()):
            assert pd == pg
        assert st.brain_steps == n_steps
        np.testing.assert_array_equal(st.values, np.concatenate(g.values))
    except BaseException:
        st.close()
        raise
    return st, tg


def _check(seed, device, n_steps, modules=None):
    brain = _brain(seed)
    inputs = random_inputs(brain, n_steps + 3, np.random.default_rng(seed))
    st, tg = _same_run(brain, inputs[:n_steps], n_steps, device, modules)
    with st:
        # module 0's cycle counter over 3 more brain steps in one BRAIN_RUN: the run's
        # timing-model cycles and the cycle its acknowledge is taken in
        a, b = st.counter(), st.counter()
        st.run(inputs[n_steps:])
        c = st.counter()
        assert c - b - (b - a) == 3 * st.cycles_per_step + 2
    assert any((ch != 0).any() for ch in tg.channels)


@pytest.mark.parametrize("seed", VERILATOR_SEEDS)
def test_random_brains_resident_on_verilator_run_as_on_the_golden_model(seed):
    _check(seed, "verilator", 8)


def test_a_tiny_brain_resident_on_the_amaranth_simulator_in_a_larger_array():
    """Three machines for a brain of two: the third is fed nothing, its sums ignored."""
    brain = _brain(SIM_SEED)
    assert len(brain.modules) == 2
    _check(SIM_SEED, "sim", 4, modules=3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SLOW_SEEDS)
def test_more_random_brains_resident_on_verilator(seed):
    _check(seed, "verilator", 10)


@pytest.mark.parametrize("faulty", [False, True], ids=["clean", "faults"])
def test_a_brain_resident_on_a_board_over_the_serial_line(faulty):
    """A board's resident array of 4 modules (the Verilated serial top, as ``cbm build
    --resident --modules 4`` builds it) for a brain of 3, through pyserial's socket://: the
    array's size taken from the board; grown there, 12 brain steps whose drives (36 words)
    and values (48) cross several frames each way, in BRAIN_RUNs the link can carry; the same as the golden model; every
    command's cycles checked (the brain's by BRAIN_STATUS: the line kept the array waiting,
    and done - accepted - waits is the model's count).  With faults, damaged and lost bytes
    both ways, inside the brain run too, are repaired by the link."""
    brain = _brain(VERILATOR_SEEDS[0])
    n = 12
    inputs = random_inputs(brain, n, np.random.default_rng(1))
    design = DeviceSpec.parse("verilator").design(resident.resident_config(brain))
    # (the brain run's bytes: about 620..870 to the board, 920..1290 to the host)
    faults = ByteFaults(flip_to_device={100, 700}, drop_to_device={800},
                        flip_to_host={50, 1000}, drop_to_host={1200}) if faulty else None
    with VerilatedSerial(design, divisor=8, modules=4, resident=True, faults=faults) as board:
        st, _ = _same_run(brain, inputs, n, f"serial:{board.url}")
        with st:
            assert st.modules == 4
            # runs of 5 steps: 16-word frames, 4 values a step (line_run_steps), 12 = 5 + 5 + 2
            assert st.max_run == 5 == resident.line_run_steps(16, 4, 3)
            t, p = st.chip.timing, st.chip.protocol
            b = st.chip.run(p.brain_status())
            assert b.last_waits > 0
            assert b.last_done - b.last_accepted - b.last_waits == t.brain_run(2, 4, 3, brain.steps)
            stats = dict(st.chip.transport.stats)
    if faulty:
        assert len(faults.done) == 6                       # every planned fault happened
        assert stats["cmd_naks"] + stats["cmd_timeouts"] >= 1
        assert stats["rsp_bad"] + stats["rsp_timeouts"] >= 1
    else:
        assert stats["cmd_naks"] == stats["rsp_bad"] == stats["cmd_timeouts"] == 0


class _Board:
    """A stand-in for a board on a serial port (``SerialTransport``'s place): it answers
    INFO for the configuration ``info`` and MODULE as an array of ``size`` modules (None:
    one machine, which refuses MODULE)."""

    info, size = None, None

    def __init__(self, port, design, baud=None, **options):
        self.design, self.frame_words, self.closed = design, 16, False

    def transact(self, request):
        from machine.protocol import OP_ERROR, OP_INFO, OP_MODULE, info_words
        op = request.words[0] >> 24
        if op == OP_INFO:
            return info_words(self.info or self.design) + [OP_INFO << 24], 0, self.design.timing.info()
        assert op == OP_MODULE
        return [OP_ERROR << 24 | OP_MODULE if self.size is None else OP_MODULE << 24 | self.size], None, None

    def close(self):
        self.closed = True


@pytest.mark.parametrize("info,size,error,words", [
    (None, None, DeviceError, r"resident array on serial port /dev/board: MODULE refused \(a board "
                              r"of one machine, not a resident array: cbm build --resident --modules K\)"),
    (None, 2, ConfigError, r"--device serial:/dev/board: the board's array has 2 modules, the brain "
                           r"3 \(the paged mode runs it\)"),
    ("other", 4, DeviceError, r"resident array on serial port /dev/board: INFO does not describe this "
                              r"configuration: .*"),
])
def test_a_board_that_cannot_hold_the_brain_is_refused_in_one_line(monkeypatch, info, size, error,
                                                                     words):
    import host.device.serial as serial
    from machine import Design, MachineConfig
    brain = _brain(VERILATOR_SEEDS[0])
    boards = []

    class Board(_Board):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.info = Design(MachineConfig("2x2x3"), 1) if info else None
            self.size = size
            boards.append(self)

    monkeypatch.setattr(serial, "SerialTransport", Board)
    with pytest.raises(error, match=f"^{words}$"):
        resident.BrainState(brain, "serial:/dev/board")
    assert len(boards) == 1 and boards[0].closed


def test_the_resident_example_on_verilator():
    brain = Brain.load(BRAINS / "trio.json")
    inputs = brain.load_inputs(BRAINS / "trio.inputs.json", 12)
    st, tg = _same_run(brain, inputs, 12, "verilator")
    with st:
        assert (tg.outputs != 0).any()
        assert st.cycles_per_step == 103         # docs/brain.md gives this figure
        assert st.chip.timing.brain_table(3) == 14


@pytest.mark.parametrize("change,words", [
    (lambda b: b, "resident mode needs every module of one configuration; this brain has 2 "
                  "(the paged mode runs it)"),
])
def test_a_brain_of_two_configurations_is_refused(change, words):
    brain = change(Brain.load(BRAINS / "loop3.json"))
    with pytest.raises(ConfigError, match=f"^{words}$".replace("(", r"\(").replace(")", r"\)")):
        resident.BrainState(brain, "sim")


def test_too_small_an_array_and_other_devices_are_refused():
    brain = _brain(SIM_SEED)
    with pytest.raises(ConfigError, match=r"^resident mode needs a module a machine; the brain has "
                                          r"2 modules, the array 1 \(the paged mode runs it\)$"):
        resident.BrainState(brain, "sim", modules=1)
    with pytest.raises(ConfigError, match="^--device emulator: a resident brain runs on sim, verilator or serial:PORT$"):
        resident.BrainState(brain, "emulator")
