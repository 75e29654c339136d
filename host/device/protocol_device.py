"""A device made of one hardware machine per module, each reached through a transport.

A transport sends a ``host.device.protocol`` request's words to one machine and returns its
response packet with the cycle the command word was accepted and the cycle ``done`` rose.
``ProtocolDevice`` encodes every command with ``host.device.protocol.Protocol``, runs it on every
module's machine, decodes the answers, and (by default) checks each command's cycle count
against the timing model: the machine must answer on exactly the predicted cycle.
"""

import numpy as np

from machine.protocol import MAGIC

from .base import Device, DeviceError, DeviceStatus
from .protocol import Protocol

__all__ = ["ProtocolDevice", "info_difference"]


#: what each INFO word says (``machine.protocol.info_words``)
_INFO_FIELDS = ("magic", "X", "Y", "Z", "lanes", "preset and neuron activity", "inputs and channels",
                "growth ticks, drive and channel bits")


def info_difference(got, want):
    """How an INFO answer differs from the expected one, in words."""
    if not got or got[0] != MAGIC:
        return (f"no CBM machine of this protocol answered (magic {got[0]:#010x}, expected "
                f"{MAGIC:#010x})" if got else "an empty INFO answer")
    return ", ".join(f"{name} {g:#x} (expected {w:#x})" if k >= 5 else f"{name} {g} (expected {w})"
                     for k, (name, g, w) in enumerate(zip(_INFO_FIELDS, got, want)) if g != w)


class ProtocolDevice(Device):
    """``transports``: one per module, each with ``transact(request) -> (packet, accepted,
    done)`` and ``close()``; or the slots of module array chips
    (``host.device.array.ArraySlot``), whose requests go to their chip together."""

    def __init__(self, design, transports, check_timing=True):
        super().__init__(design, len(transports))
        self.protocol = Protocol(design)
        self._transports = list(transports)
        self.check_timing = check_timing
        self.last_cycles = np.zeros(self.n_modules, np.int64)

    def where(self, b):
        """Module ``b``, as errors name it."""
        return f"{self.name} module {b}"

    def _answers(self, requests):
        """``(packet, cycles or None)`` of ``requests[b]`` on module b: one transaction per
        module, or, for the slots of a module array chip (``host.device.array``), one
        stream per chip with all its modules' requests in it."""
        answers = [None] * len(requests)
        chips = {}
        for b, (t, req) in enumerate(zip(self._transports, requests)):
            chip = getattr(t, "chip", None)
            if chip is not None:
                chips.setdefault(id(chip), (chip, []))[1].append((b, t.module, req))
                continue
            packet, accepted, done = t.transact(req)
            answers[b] = (packet, None if done is None or accepted is None else done - accepted)
        for chip, jobs in chips.values():
            for (b, _, _), ans in zip(jobs, chip.transact_many([(k, r) for _, k, r in jobs])):
                answers[b] = ans
        return answers

    def _run(self, requests, expected_cycles=None):
        """Run ``requests[b]`` on module b; returns the decoded results."""
        out = []
        cycles = np.zeros(len(requests), np.int64)
        for b, (req, (packet, took)) in enumerate(zip(requests, self._answers(requests))):
            try:
                out.append(req.decode(packet))
            except Exception as e:
                raise DeviceError(f"{self.where(b)}: {e}") from None
            if took is None:
                raise DeviceError(f"{self.where(b)}: {req.name} never raised done")
            cycles[b] = took
            if self.check_timing:
                want = expected_cycles(out[-1]) if callable(expected_cycles) else expected_cycles
                if want is not None and cycles[b] != want:
                    raise DeviceError(f"{self.where(b)}: {req.name} took {cycles[b]} cycles, "
                                      f"the timing model says {want}")
        self.last_cycles = cycles
        return out

    def load_genotype(self, segments):
        segs = self._segments(segments)
        self._run([self.protocol.load_genotype(s) for s in segs], self.timing.load_genotype())

    def grow(self):
        res = self._run([self.protocol.grow()] * self.n_modules, lambda r: self.timing.grow(r.ticks))
        return (np.array([r.ticks for r in res], np.int64), np.array([r.stable for r in res], bool))

    def signal(self, drives, steps):
        steps = self._steps(steps)
        d = self._drives(drives)
        self._run([self.protocol.signal(row, steps) for row in d], self.timing.signal(steps))

    def read_outputs(self):
        res = self._run([self.protocol.read_outputs()] * self.n_modules, self.timing.read_outputs())
        return np.array(res, np.int64).reshape(self.n_modules, self.config.n_channels)

    def read_phenotype(self):
        res = self._run([self.protocol.read_phenotype()] * self.n_modules, self.timing.read_phenotype())
        return np.array(res, np.uint16).reshape(self.n_modules, self.config.n_cells)

    def write_phenotype(self, words):
        w = np.atleast_2d(np.asarray(words))
        if w.shape[0] != self.n_modules:
            raise DeviceError(f"write_phenotype needs one phenotype per module ({self.n_modules})")
        self._run([self.protocol.write_phenotype(row) for row in w], self.timing.write_phenotype())

    def status(self):
        res = self._run([self.protocol.status()] * self.n_modules, self.timing.status())
        return DeviceStatus(np.array([r.ticks for r in res]), np.array([r.stable for r in res]),
                            np.array([r.grown for r in res]), np.array([r.cycles for r in res]))

    def info(self):
        """Every module's INFO words; they must describe this configuration."""
        res = self._run([self.protocol.info()] * self.n_modules, self.timing.info())
        want = self.protocol.expected_info()
        for b, words in enumerate(res):
            if list(words) != list(want):
                raise DeviceError(f"{self.where(b)}: INFO does not describe this configuration: "
                                  f"{info_difference(list(words), list(want))}")
        return res

    def select(self, keep):
        idx = self._keep(keep)
        kept = set(idx.tolist())
        for b, t in enumerate(self._transports):
            if b not in kept:
                t.close()
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new._transports = [self._transports[i] for i in idx]
        new.n_modules = idx.size
        new.last_cycles = self.last_cycles[idx]
        return new

    def close(self):
        for t in self._transports:
            t.close()
        self._transports = []
