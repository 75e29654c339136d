"""machine.timing: the machine's cycle counts as functions of the configuration.

The gateware is checked against this model on every command in tests/hdl; here the model's
own formulas and its refusals are pinned down.
"""

import pytest

from machine import MachineConfig
from machine.errors import ConfigError
from machine.design import READ_STAGES, RULE_STAGES
from machine.protocol import INFO_WORDS, STATUS_WORDS
from machine import Design


def cfg(size="8x8x8", n_in=4, n_ch=2, **kw):
    X, Y, Z = (int(v) for v in size.split("x"))
    cells = [(x, y, z) for z in range(Z) for y in range(Y) for x in range(X)]
    return MachineConfig(size, input_cells=cells[:n_in], channels=[[c] for c in cells[:n_ch]], **kw)


def test_pass_cycles_8x8x8_four_lanes():
    d = Design(cfg(), 4)
    t = d.timing
    assert (t.words, t.window_delay) == (128, 16)
    assert (READ_STAGES, RULE_STAGES) == (2, 2)
    assert d.pipeline_stages == d.read_stages + 1 + d.rule_stages + 1 == 6
    assert (t.read_stages, t.rule_stages, t.pipeline_stages) == (2, 2, 6)
    assert t.pass_cycles == 128 + 16 + 6
    assert t.pass_period == 151


def test_one_more_rule_stage_is_one_more_cycle_per_pass():
    before = Design(cfg(), 4).timing.pass_period
    t = Design(cfg(), 4, rule_stages=RULE_STAGES + 1).timing
    assert t.rule_stages == RULE_STAGES + 1 and t.pass_period == before + 1


def test_the_timing_is_built_once_per_design():
    d = Design(cfg(), 4)
    assert d.timing is d.timing
    assert Design(cfg(), 4) == d and Design(cfg(), 4, read_stages=3) != d


@pytest.mark.parametrize("kw,message", [
    (dict(read_stages=0), "read_stages must be an integer in 1..4, not 0"),
    (dict(rule_stages=4), "rule_stages must be an integer in 0..3, not 4"),
    (dict(rule_stages=True), "rule_stages must be an integer in 0..3, not True"),
])
def test_pipeline_depths_are_checked(kw, message):
    with pytest.raises(ConfigError, match=f"^{message}$"):
        Design(cfg(), 4, **kw)


@pytest.mark.parametrize("size,lanes,W,R", [
    ("8x8x8", 1, 512, 64), ("6x4x5", 2, 60, 12), ("4x4x4", 4, 16, 4), ("1x1x1", 1, 1, 1),
    ("24x24x24", 8, 1728, 72),
])
def test_words_and_window_delay(size, lanes, W, R):
    t = Design(cfg(size, 1, 1), lanes).timing
    assert (t.words, t.window_delay, t.pass_period) == (W, R, W + R + 7)


def test_command_cycles():
    t = Design(cfg("6x4x5", n_in=7, n_ch=3), 2).timing
    p = t.pass_period                                       # 60 + 12 + 7
    assert p == 79
    assert t.info() == INFO_WORDS + 2 == 10
    assert t.status() == STATUS_WORDS + 2 == 9
    assert t.load_genotype() == t.write_phenotype() == 121
    assert t.read_phenotype() == 124
    assert t.grow(1) == p + 1
    assert t.grow(13) == 13 * p + 1
    assert t.signal(0) == 7 + 2
    assert t.signal(1) == 7 + 1 + p
    assert t.signal(30) == 7 + 1 + 30 * p
    assert t.read_outputs() == 3 + 2
    assert t.unknown() == 2
    assert t.command("signal", steps=4) == t.signal(4)
    assert t.cell_updates_per_cycle() == pytest.approx(120 / 79)


def test_more_lanes_fewer_cycles():
    c = cfg("8x8x8")
    periods = [Design(c, L).timing.pass_period for L in (1, 2, 4, 8)]
    assert periods == [512 + 64 + 7, 256 + 32 + 7, 128 + 16 + 7, 64 + 8 + 7]


@pytest.mark.parametrize("lanes,msg", [
    (3, r"lanes \(3\) must divide the box's X size \(8\)"),
    (0, "lanes must be a positive integer, not 0"),
    (True, "lanes must be a positive integer, not True"),
    (2.0, "lanes must be a positive integer, not 2.0"),
])
def test_bad_lanes(lanes, msg):
    with pytest.raises(ConfigError, match=msg):
        Design(cfg(), lanes)


def test_bad_arguments():
    t = Design(cfg(), 1).timing
    with pytest.raises(ConfigError, match="a GROW takes at least one tick"):
        t.grow(0)
    with pytest.raises(ConfigError, match="steps must be a non-negative integer, not -1"):
        t.signal(-1)
    with pytest.raises(ConfigError, match="unknown command 'jump'"):
        t.command("jump")
    with pytest.raises(ConfigError, match="config must be a MachineConfig, not str"):
        Design("8x8x8", 1)


def test_resident_command_cycles_worked_by_hand():
    """BRAIN_TABLE, BRAIN_RUN and BRAIN_STATUS (machine.timing's docstring), worked out by
    hand on a 6x4x5 design of 2 lanes (pass period 79) in each of the three regimes of a
    brain step: A = n_in + 1 cycles to start a module, B = s * 79 its burst, Q = C + 3 its
    outputs, then K * C values to the host."""
    t = Design(cfg("6x4x5", n_in=7, n_ch=3), 2).timing      # A 8, Q 6
    assert t.brain_table(1) == 7 + 2 and t.brain_table(3) == 21 + 2
    # one module: start, burst, outputs, its 3 values: 2 drives + 6 + (8 + 79) + 3
    assert t.brain_step(1, 2, 1) == 2 + 6 + 87 + 3
    # three modules, bursts overlapping: the last starts at 24, ends 79 later, then its
    # outputs and the 9 values
    assert t.brain_step(3, 0, 1) == 6 + 24 + 79 + 9
    # twenty modules: their outputs (19 x 6 after the first's) outlast the last burst
    assert t.brain_step(20, 1, 1) == 1 + 6 + 160 + 114 + 60
    # outputs longer than a start (Q 8 > A 3): the first burst, then every module's outputs
    t2 = Design(cfg("6x4x5", n_in=2, n_ch=5), 2).timing
    assert t2.brain_step(2, 0, 1) == 8 + 3 + 79 + 8 + 10
    assert t.brain_run(0, 3, 0, 1) == 1
    assert t.brain_run(4, 3, 0, 1) == 1 + 4 * 118
    assert t.brain_run(2, 1, 2, 3) == 1 + 2 * (2 + 6 + 8 + 3 * 79 + 3)
    assert t.brain_status() == 6 + 1
