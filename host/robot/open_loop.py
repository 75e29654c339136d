"""Controllers that ignore their sensors, and one that uses them: the yardsticks of a world.

A world is fit for the paper's experiment only if driving blind does not lap it: an
evolved controller could otherwise score 1.0 with an internal rhythm.  ``rhythms()`` is a
documented family of open-loop rhythms (a base wheel command, replaced by another for ``m``
samples in every ``n``); ``RhythmBackend`` and ``WallFollowerBackend`` stand in for the
CoDi machine in ``host.robot.episode.evaluate`` (they return channel sums whose signs are
the wheel commands), so the same robot loop, noise and trials score them.
"""

import itertools

import numpy as np

from machine.phenotype import Phenotype

from .interface import BrainInterface

__all__ = ["COMMANDS", "rhythms", "RhythmBackend", "WallFollowerBackend"]

#: the paper's wheel commands, as (left, right) signs
COMMANDS = tuple(itertools.product((1, 0, -1), repeat=2))
_PERIODS = (2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64)


def rhythms():
    """The open-loop family: ``(base, other, n, m)`` with ``base != other`` from ``COMMANDS``
    and ``other`` replacing ``base`` on samples ``k % n < m``, for the periods ``n`` in
    2..64 and ``m`` in {1, n // 2}, the base moving forwards or turning on the spot (a base
    that stops or reverses cannot lap) -- 1120 rhythms, among them "left +5 always, right 0
    on one sample in eight" and every constant command."""
    out = []
    for base in COMMANDS:
        if base[0] + base[1] <= 0 and base not in ((1, -1), (-1, 1)):
            continue
        for other in COMMANDS:
            if other == base:
                continue
            for n in _PERIODS:
                for m in sorted({1, n // 2}):
                    out.append((base, other, n, m))
    return out


def _blank(n, cells):
    """What a stand-in reports as its grown modules: blank, no neurons."""
    return Phenotype(*(np.zeros((n, cells), t) for t in (np.uint8, np.uint8, np.int8, np.int8)))


class _Rhythms:
    def __init__(self, table, k=0):
        self.table = table                      # (B, period L, 2) channel sums
        self.k = k
        B = table.shape[0]
        self.ticks, self.stable = np.zeros(B, int), np.ones(B, bool)
        self.neurons = np.zeros(B, int)

    def burst(self, drives, steps):
        out = self.table[:, self.k % self.table.shape[1]]
        self.k += 1
        return out

    def select(self, keep):
        return _Rhythms(self.table[keep], self.k)


class RhythmBackend:
    """One rhythm of ``rhythms()`` per robot (by batch position), whatever it senses."""

    def __init__(self, family):
        L = int(np.lcm.reduce([n for *_, n, _m in family])) if family else 1
        table = np.zeros((len(family), L, 2), np.int64)
        k = np.arange(L)
        for i, (base, other, n, m) in enumerate(family):
            table[i] = np.where((k % n < m)[:, None], other, base)
        self.table = table

    def grow(self, config, segments):
        mods = _Rhythms(self.table[:segments.shape[0]])
        mods.phenotype = _blank(segments.shape[0], config.n_cells)
        return mods


class _WallFollower:
    """Keeps a wall on its right from what its input regions see (how many cells of each
    sensor's region are driven), as the paper's robot does."""

    def __init__(self, iface, n, k=0):
        self.iface, self.n, self.k = iface, n, k
        self.ticks, self.stable = np.zeros(n, int), np.ones(n, bool)
        self.neurons = np.zeros(n, int)
        self.phenotype = _blank(n, iface.config.n_cells)

    def burst(self, drives, steps):
        _, mid, large = (s * s for s in self.iface.params.region_sizes)     # cells per square
        counts = np.stack([(drives[:, self.iface.input_sensor == j] > 0).sum(1) for j in range(4)], 1)
        level = np.where(counts == large, 2, np.where(counts == mid, 1, 0))     # 2: far, 0: near
        out = np.zeros((drives.shape[0], 2), np.int64)
        for i, (_, front_l, front_r, right) in enumerate(level.tolist()):
            if min(front_l, front_r) < 2:
                out[i] = (-1, 1)                                # something ahead: spin left
            elif right == 2:
                out[i] = (1, 0) if self.k % 3 == 0 else (1, 1)  # wall lost: veer right
            else:
                out[i] = (0, 1) if self.k % 2 == 0 else (1, 1)  # wall close: veer left
        self.k += 1
        return out

    def select(self, keep):
        return _WallFollower(self.iface, int(np.arange(self.n)[keep].size), self.k)


class WallFollowerBackend:
    """A hand-written sensing controller in place of the CoDi machine."""

    def __init__(self, interface_params=None):
        self.interface_params = interface_params

    def grow(self, config, segments):
        iface = BrainInterface(self.interface_params) if self.interface_params else BrainInterface()
        return _WallFollower(iface, segments.shape[0])
