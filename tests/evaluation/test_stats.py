"""Wilson intervals against known values and scipy's implementation; the exact McNemar p
against its binomial tails written out."""

from __future__ import annotations

import pytest
from scipy.stats import binomtest

from seededgrasp.evaluation.stats import mcnemar_exact, rate_entry, wilson_interval


@pytest.mark.parametrize(
    "k, n, lo, hi",
    [
        (8, 10, 0.4902, 0.9433),  # the textbook example
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (50, 100, 0.4038, 0.5962),
        (1, 1, 0.2065, 1.0),
    ],
)
def test_wilson_known_values(k, n, lo, hi):
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


@pytest.mark.parametrize("k, n", [(3, 7), (17, 40), (199, 226), (1, 300)])
def test_wilson_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-9)


def test_wilson_is_symmetric_and_contains_the_rate():
    for n in (5, 33):
        for k in range(n + 1):
            lo, hi = wilson_interval(k, n)
            rlo, rhi = wilson_interval(n - k, n)
            assert lo == pytest.approx(1 - rhi) and hi == pytest.approx(1 - rlo)
            assert lo <= k / n <= hi


def test_edge_cases():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert rate_entry(0, 0) == {"trials": 0, "successes": 0, "rate": 0.0, "ci95": [0.0, 1.0]}
    with pytest.raises(ValueError):
        wilson_interval(4, 3)


def _mcnemar_by_hand(b: int, c: int) -> float:
    """The exact two-sided McNemar p written out: twice the smaller binomial tail at 1/2."""
    from math import comb

    n = b + c
    tail = sum(comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return min(1.0, 2 * tail)


@pytest.mark.parametrize("b, c", [(10, 0), (0, 10), (29, 11), (155, 74), (7, 7), (3, 4), (1, 0)])
def test_mcnemar_matches_the_binomial_tails(b, c):
    assert mcnemar_exact(b, c) == pytest.approx(_mcnemar_by_hand(b, c), rel=1e-9)
    assert mcnemar_exact(b, c) == mcnemar_exact(c, b)  # two-sided


def test_mcnemar_known_values_and_edges():
    assert mcnemar_exact(10, 0) == pytest.approx(2 / 2**10)
    assert mcnemar_exact(0, 0) == 1.0  # nothing differs: no evidence either way
    assert mcnemar_exact(5, 5) == 1.0
    with pytest.raises(ValueError):
        mcnemar_exact(-1, 2)
