"""A software model of the machine as a device: batched, with the protocol's semantics.

``EmulatorDevice`` runs the numpy golden model (``emulator``), the readable reference;
``EngineDevice`` runs the compiled engine (``engine``), bit-identical to it and the default
for the robot experiments.  Both are one class over a *model*: a module with
``grow(config, segments)`` and ``SignalState(config, phenotype, segments)``.

Commands behave as on the gateware: the phenotype starts blank, GROW always starts from
the loaded genotype's seed state, SIGNAL continues from the current state, READ_OUTPUTS
gives the last burst's sums (zero before any burst), WRITE_PHENOTYPE replaces the state.
STATUS's cycle counter advances by the timing model's cycles for every command, so it
reads what the hardware's counter would (with the host streaming at full rate).
"""

import numpy as np

from machine.phenotype import Phenotype

from .base import Device, DeviceStatus

__all__ = ["EmulatorDevice", "EngineDevice"]


class EmulatorDevice(Device):
    """The golden model (numpy) as a device."""

    name = "emulator"

    @staticmethod
    def model():
        import emulator
        return emulator

    def __init__(self, design, n_modules):
        super().__init__(design, n_modules)
        model = self.model()
        self._grow, self._signal_state = model.grow, model.SignalState
        config = self.config
        B, N = self.n_modules, config.n_cells
        self._segments = np.zeros((B, N), np.uint16)
        self._grown = np.zeros(B, bool)
        self._ticks = np.zeros(B, np.int64)
        self._stable = np.zeros(B, bool)
        self._outputs = np.zeros((B, config.n_channels), np.int64)
        self._cycles = np.zeros(B, np.int64)
        self._state = self._fresh_state(Phenotype(*(np.zeros((B, N), t) for t in
                                                    (np.uint8, np.uint8, np.int8, np.int8))))

    def _fresh_state(self, phenotype):
        return self._signal_state(self.config, phenotype, self._segments)

    def load_genotype(self, segments):
        self._segments = Device._segments(self, segments).copy()
        self._grown[:] = False
        self._cycles += self.timing.load_genotype()

    def grow(self):
        res = self._grow(self.config, self._segments)
        self._ticks, self._stable = res.ticks.copy(), res.stable.copy()
        self._grown[:] = True
        self._state = self._fresh_state(res.phenotype)
        self._cycles += np.array([self.timing.grow(int(t)) for t in self._ticks], np.int64)
        return self._ticks.copy(), self._stable.copy()

    def signal(self, drives, steps):
        steps = self._steps(steps)
        self._outputs = self._state.burst(drives, steps)        # validates the drives
        self._cycles += self.timing.signal(steps)

    def burst_parts(self):
        """The compiled engine's burst for a caller's own compiled loop (``host.robot.fused``;
        ``engine.SignalState.burst_parts``), or None: the golden model has none."""
        parts = getattr(self._state, "burst_parts", None)
        return parts() if parts is not None else None

    def bursts_done(self, cur, bursts, steps, drives, outputs):
        """Account for ``bursts`` SIGNAL + READ_OUTPUTS pairs run through ``burst_parts``
        (the last with ``drives``, giving ``outputs``), as ``signal`` and ``read_outputs``
        would have."""
        steps = self._steps(steps)
        self._state.bursts_done(cur, bursts, steps, drives)
        self._outputs = np.array(outputs, np.int64)
        self._cycles += int(bursts) * (self.timing.signal(steps) + self.timing.read_outputs())

    def read_outputs(self):
        self._cycles += self.timing.read_outputs()
        return self._outputs.copy()

    def read_phenotype(self):
        self._cycles += self.timing.read_phenotype()
        return self._state.phenotype().words(self.config.preset.acc_bits)

    def write_phenotype(self, words):
        from host.device.protocol import Protocol
        w = np.asarray(words)
        proto = Protocol(self.design)
        for row in np.atleast_2d(w):
            proto.write_phenotype(row)                     # the machine's own checks
        self._state = self._fresh_state(Phenotype.from_words(np.atleast_2d(w), self.config.preset.acc_bits))
        self._cycles += self.timing.write_phenotype()

    def status(self):
        st = DeviceStatus(self._ticks.copy(), self._stable & self._grown, self._grown.copy(),
                          self._cycles.copy())
        self._cycles += self.timing.status()
        return st

    def select(self, keep):
        idx = np.arange(self.n_modules)[keep]
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.n_modules = idx.size
        for k in ("_segments", "_grown", "_ticks", "_stable", "_outputs", "_cycles"):
            setattr(new, k, getattr(self, k)[idx].copy())
        new._state = self._state.select(idx)
        return new


class EngineDevice(EmulatorDevice):
    """The compiled engine (numba) as a device: the golden model's results, faster."""

    name = "engine"

    @staticmethod
    def model():
        import engine
        return engine
