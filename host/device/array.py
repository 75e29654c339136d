"""The modules of a module array chip (``hdl.modules.ModuleArray``), driven in one stream.

``ArrayChip(stream, modules, protocol)`` holds one chip of ``modules`` machines reached
through a transport's ``stream(words, n_packets) -> packets`` (every word offered back to
back, the answers collected in order).  ``transact_many(jobs)`` runs one request on each of
several modules at once: ``MODULE k`` and the request for every job, then ``MODULE k`` and
``STATUS`` for every job, all in one stream, so that the modules' commands overlap on the
chip; each job's cycle count is its module's STATUS ``done - accepted - waits`` (the
timing model's count whatever the other modules and the host do).  ``ArraySlot(chip, k)``
is module ``k`` as a ``ProtocolDevice`` transport: ``ProtocolDevice`` hands the requests of
all the slots of one chip to ``transact_many`` together.
"""

from .base import DeviceError

__all__ = ["ArrayChip", "ArraySlot"]


class ArrayChip:
    """One module array chip; see the module docstring."""

    def __init__(self, stream, modules, protocol, name="array"):
        self._stream = stream
        self.modules = modules
        self._protocol = protocol
        self.name = name

    def transact_many(self, jobs):
        """``jobs``: ``[(module, request)]``, each module at most once; returns, per job,
        ``(packet, cycles)``."""
        p = self._protocol
        if len({k for k, _ in jobs}) != len(jobs):
            raise DeviceError(f"{self.name}: one request per module at a time")
        words = []
        for k, req in jobs:
            words += p.module(k).words + req.words
        for k, _ in jobs:
            words += p.module(k).words + p.status().words
        packets = self._stream(words, 4 * len(jobs))
        n = len(jobs)
        selects = packets[0:2 * n:2] + packets[2 * n::2]
        for (k, _), pk in zip(jobs + jobs, selects):
            try:
                count = p.module(k).decode(pk)
            except Exception as e:
                raise DeviceError(f"{self.name}: MODULE {k}: {e} (not a module array?)") from None
            if count != self.modules:
                raise DeviceError(f"{self.name}: the chip has {count} modules, not {self.modules}")
        out = []
        for j, (k, req) in enumerate(jobs):
            st = p.status().decode(packets[2 * n + 2 * j + 1])
            out.append((packets[2 * j + 1], st.last_done - st.last_accepted - st.last_waits))
        return out


class ArraySlot:
    """Module ``module`` of an ``ArrayChip``, as a transport of ``ProtocolDevice`` (which
    sends its requests through ``chip.transact_many`` with those of the chip's other slots);
    ``close`` tells ``close(slot)`` that the slot is no longer used."""

    def __init__(self, chip, module, close=None):
        self.chip = chip
        self.module = module
        self._close = close

    def close(self):
        if self._close is not None:
            self._close(self)
            self._close = None
