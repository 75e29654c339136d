"""A lap rate as what it is: a count of laps over a count of trials, with its 95 % interval.

Every lap rate the toolkit reports (the end of ``cbm evolve``, ``stats.jsonl``,
``best.json``, ``bench/studies/reproduce.py``) is a sample: on 10 trials a controller that
laps 46 % of the time shows 70 % often enough to matter.  So each is reported with the
number of trials it rests on and its Wilson score interval (Wilson 1927; the interval that
keeps close to its nominal 95 % coverage for small ``n`` and rates near 0 or 1, where the
normal approximation's interval collapses to a point).  The same interval serves the
fraction of runs that meet a target over several seeds.
"""

import math
from typing import NamedTuple

__all__ = ["Z95", "wilson", "LapCount", "percent_range"]

#: the standard normal's two-sided 95 % quantile
Z95 = 1.959963984540054


def wilson(k, n, z=Z95):
    """``(low, high)``: the Wilson score interval of ``k`` successes in ``n`` trials
    (``0 <= k <= n``, ``n >= 1``)."""
    if not (isinstance(n, int) and isinstance(k, int)) or n < 1 or not 0 <= k <= n:
        raise ValueError(f"a rate needs 0 <= k <= n and n >= 1 (integers), not {k} of {n}")
    p, z2 = k / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # the exact ends at k = 0 and k = n (the formula gives them up to rounding)
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def percent_range(interval):
    """``"64–95 %"``: an interval as whole percents."""
    low, high = interval
    return f"{100 * low:.0f}–{100 * high:.0f} %"


class LapCount(NamedTuple):
    """``laps`` of ``trials`` trials."""

    laps: int
    trials: int

    @classmethod
    def from_rate(cls, rate, trials):
        """The count behind a lap ``rate`` (a fraction of ``trials`` trials, as the robot loop
        reports it)."""
        if not isinstance(trials, int) or trials < 1:
            raise ValueError(f"a lap rate rests on a whole number of trials (at least 1), not {trials!r}")
        laps = round(rate * trials)
        if abs(laps - rate * trials) > 1e-6:
            raise ValueError(f"a lap rate of {rate} is not a whole number of {trials} trials")
        return cls(int(laps), int(trials))

    @property
    def rate(self):
        return self.laps / self.trials

    @property
    def interval(self):
        return wilson(self.laps, self.trials)

    def to_dict(self):
        """The JSON form: ``{"laps", "trials", "rate", "ci95": [low, high]}``."""
        low, high = self.interval
        return {"laps": self.laps, "trials": self.trials, "rate": self.rate,
                "ci95": [round(low, 4), round(high, 4)]}

    def __str__(self):
        return f"{self.laps} of {self.trials} ({100 * self.rate:.0f} %, 95 % CI {percent_range(self.interval)})"
