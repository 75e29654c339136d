"""Timing model of the gateware (``hdl.machine.Machine``): clock cycles of every command.

What is counted: for one command, the number of clock cycles from the cycle in which its
command word is transferred on the ``cmd`` stream (``valid`` and ``ready`` both high) to the
first cycle in which ``done`` is high, which is the first cycle its acknowledge word is
valid on ``rsp``.  The host is assumed to stream at full rate: it offers the command's data
words back to back from the cycle after the command word, and keeps ``rsp.ready`` high.
A command word offered right after the previous acknowledge is accepted at once.

With ``N`` cells, ``L`` lanes, ``W = N / L`` memory words and ``R = X * Y / L`` (the sweep
window's centre delay in words), one sweep pass takes ``W + R + S`` cycles from its start
strobe to its last write-back: the ``W`` reads (one word per cycle, the first in the cycle
after the strobe), then ``R`` cycles until the last word is the window's centre, plus
``S = design.pipeline_stages`` register stages (``read_stages``: the memory's read data
and its output register; the window input; ``rule_stages``: the cell rule's pipeline
registers; the write-back register, the write happening in its cycle).
The controller starts the next pass in the cycle after, so passes repeat every
``pass_period = W + R + S + 1`` cycles (the default design's ``S = 6``: ``W + R + 7``).

The gateware builds its pipeline from the design's ``read_stages`` and ``rule_stages``
(``hdl.sweep``, ``hdl.cell``): a design with other depths is another machine, and this
model follows it.
Then (``n_in`` input cells, ``C`` channels):

==================  ===========================================================
command             cycles
==================  ===========================================================
INFO                ``INFO_WORDS + 2`` (= 10)
STATUS              ``STATUS_WORDS + 2`` (= 9)
LOAD_GENOTYPE       ``N + 1``
WRITE_PHENOTYPE     ``N + 1``
READ_PHENOTYPE      ``N + 4``
GROW                ``ticks * pass_period + 1`` (``ticks`` as ``emulator.grow`` counts)
SIGNAL, K steps     ``n_in + 1 + K * pass_period`` for K > 0, ``n_in + 2`` for K = 0
READ_OUTPUTS        ``C + 2``
unknown opcode      2
BRAIN_TABLE         ``K * n_in + 2`` (a resident array of ``K`` modules)
BRAIN_RUN, n steps  ``1 + n * brain_step`` (below)
BRAIN_STATUS        ``BRAIN_STATUS_WORDS + 1`` (= 7)
==================  ===========================================================

A resident array (``hdl.resident``) runs one brain step of ``E`` external drives and ``s``
signaling steps on its ``K`` modules as: the ``E`` drive words, then every module's SIGNAL
word and ``n_in`` drives (``A = n_in + 1`` cycles a module, one after another, so the bursts
of ``B = s * pass_period`` overlap), then every module's READ_OUTPUTS (``Q = C + 3``: issued
when the module is done, its ``C`` sums taken into the values, its acknowledge taken), then
the ``K * C`` values streamed to the host::

    brain_step = E + Q + max(K*A + (K-1)*Q,  A + B + (K-1)*Q,  K*A + B) + K*C

The host takes part only in the first and last phases, when every module is idle, so each
cycle it keeps the array waiting (a drive not offered, a value not taken) adds exactly one:
``done - accepted - waits`` (BRAIN_STATUS) is this count for any host.

This module is the prediction; ``tests/hdl`` check the gateware against it on every command.
"""

from .checks import check_int
from .errors import ConfigError
from .protocol import BRAIN_STATUS_WORDS, INFO_WORDS, STATUS_WORDS

__all__ = ["Timing"]


class Timing:
    """Cycle counts of the machine built for a design (``machine.Design``, whose ``timing``
    this is: a design builds its one ``Timing`` when it is made)."""

    def __init__(self, design):
        self._design = design
        self._config = design.config
        self._lanes = design.lanes

    config = property(lambda self: self._config)
    lanes = property(lambda self: self._lanes)

    @property
    def read_stages(self):
        """Register stages from a memory read address to the fetch stage (the design's)."""
        return self._design.read_stages

    @property
    def rule_stages(self):
        """Pipeline register ranks of the cell rule (the design's)."""
        return self._design.rule_stages

    @property
    def pipeline_stages(self):
        """``S``: a pass's register stages besides ``W`` and ``R`` (the design's)."""
        return self._design.pipeline_stages

    @property
    def words(self):
        """Memory words: ``W = N / L`` (the design's)."""
        return self._design.words

    @property
    def window_delay(self):
        """``R = X * Y / L``: words between the newest word in the window and its centre."""
        X, Y, _ = self._config.size
        return X * Y // self._lanes

    @property
    def pass_cycles(self):
        """One sweep pass, from its start strobe to the cycle of its last write-back."""
        return self.words + self.window_delay + self.pipeline_stages

    @property
    def pass_period(self):
        """Cycles between the starts of consecutive passes of one GROW or SIGNAL."""
        return self.pass_cycles + 1

    def info(self):
        return INFO_WORDS + 2

    def status(self):
        return STATUS_WORDS + 2

    def load_genotype(self):
        return self._config.n_cells + 1

    def write_phenotype(self):
        return self._config.n_cells + 1

    def read_phenotype(self):
        return self._config.n_cells + 4

    def grow(self, ticks):
        """GROW that takes ``ticks`` growth ticks (``GrowthResult.ticks``)."""
        ticks = _count(ticks, "ticks")
        if ticks < 1:
            raise ConfigError("a GROW takes at least one tick")
        return ticks * self.pass_period + 1

    def signal(self, steps):
        """SIGNAL of ``steps`` steps (the drives are part of the command)."""
        steps = _count(steps, "steps")
        n_in = self._config.n_inputs
        if steps == 0:
            return n_in + 2
        return n_in + 1 + steps * self.pass_period

    def read_outputs(self):
        return self._config.n_channels + 2

    def unknown(self):
        return 2

    def brain_table(self, modules):
        """BRAIN_TABLE on a resident array of ``modules`` modules."""
        return _count(modules, "modules") * self._config.n_inputs + 2

    def brain_step(self, modules, external, steps):
        """One brain step of a resident array (``modules`` modules, ``external`` drives a
        step, ``steps`` signaling steps a module): see the module docstring."""
        K = check_int(modules, "modules", lo=1)
        E, s = _count(external, "external"), check_int(steps, "steps", lo=1)
        C = self._config.n_channels
        A, B, Q = self._config.n_inputs + 1, s * self.pass_period, C + 3
        return E + Q + max(K * A + (K - 1) * Q, A + B + (K - 1) * Q, K * A + B) + K * C

    def brain_run(self, brain_steps, modules, external, steps):
        """BRAIN_RUN of ``brain_steps`` brain steps (``brain_step`` each)."""
        n = _count(brain_steps, "brain_steps")
        return 1 + (n * self.brain_step(modules, external, steps) if n else 0)

    def brain_status(self):
        """BRAIN_STATUS on a resident array."""
        return BRAIN_STATUS_WORDS + 1

    def command(self, name, **kw):
        """Cycles of a command by its protocol name (``"grow"``, ``"signal"``, ...)."""
        try:
            fn = getattr(self, name)
        except AttributeError:
            raise ConfigError(f"unknown command {name!r}") from None
        return fn(**kw)

    def cell_updates_per_cycle(self):
        """Cell updates per clock over a long burst: ``N / pass_period``."""
        return self._config.n_cells / self.pass_period


def _count(v, name):
    return check_int(v, name, lo=0)
