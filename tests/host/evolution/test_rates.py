"""host/evolution/rates.py: the Wilson interval against its definition solved numerically,
published values, the ends, and a lap count's forms."""

import math

import pytest

from host.evolution.rates import Z95, LapCount, percent_range, wilson


def _score_test_bounds(k, n, z=Z95):
    """The Wilson interval by its definition, without its closed form: the p in [0, 1] whose
    score test |k/n - p| <= z sqrt(p (1 - p) / n) does not reject, found by bisection on each
    side of k/n."""
    phat = k / n

    def accepted(p):
        return abs(phat - p) <= z * math.sqrt(p * (1 - p) / n) + 1e-15

    def edge(inside, outside):
        for _ in range(200):
            mid = (inside + outside) / 2
            inside, outside = (mid, outside) if accepted(mid) else (inside, mid)
        return inside

    low = 0.0 if k == 0 else edge(phat, 0.0)
    high = 1.0 if k == n else edge(phat, 1.0)
    return low, high


@pytest.mark.parametrize("k, n", [(0, 1), (1, 1), (0, 10), (7, 10), (10, 10), (17, 20), (46, 100),
                                  (70, 100), (1, 100), (99, 100), (8, 10), (24, 40), (500, 1000)])
def test_wilson_is_the_score_tests_acceptance_region(k, n):
    low, high = wilson(k, n)
    want = _score_test_bounds(k, n)
    assert low == pytest.approx(want[0], abs=1e-9) and high == pytest.approx(want[1], abs=1e-9)
    assert 0.0 <= low <= k / n <= high <= 1.0


def test_published_values():
    """Newcombe (1998), Table I: 81 of 263 gives 0.2553-0.3662; 15 of 148 gives 0.0624-0.1605;
    0 of 20 gives 0-0.1611; 1 of 29 gives 0.0061-0.1718."""
    for (k, n), (lo, hi) in {(81, 263): (0.2553, 0.3662), (15, 148): (0.0624, 0.1605),
                             (0, 20): (0.0, 0.1611), (1, 29): (0.0061, 0.1718)}.items():
        low, high = wilson(k, n)
        assert round(low, 4) == lo and round(high, 4) == hi


def test_the_ends_are_exact():
    assert wilson(0, 50)[0] == 0.0 and wilson(50, 50)[1] == 1.0
    assert wilson(0, 50)[1] < 0.08 and wilson(50, 50)[0] > 0.92


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0), (1.0, 2), (1, 2.0)])
def test_bad_counts(k, n):
    with pytest.raises(ValueError, match="a rate needs 0 <= k <= n and n >= 1"):
        wilson(k, n)


def test_a_lap_count():
    c = LapCount.from_rate(0.85, 20)
    assert c == LapCount(17, 20) and c.rate == 0.85
    assert c.interval == wilson(17, 20)
    assert str(c) == "17 of 20 (85 %, 95 % CI 64–95 %)"
    assert c.to_dict() == {"laps": 17, "trials": 20, "rate": 0.85, "ci95": [0.6396, 0.9476]}
    assert percent_range((0.0, 0.0711)) == "0–7 %"
    with pytest.raises(ValueError, match="not a whole number of 20 trials"):
        LapCount.from_rate(0.33, 20)
