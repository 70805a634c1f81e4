"""Success rates with 95% Wilson score intervals (good at small counts and near 0 or 1)."""

from __future__ import annotations

import math

Z95 = 1.959963984540054
"""The two-sided 95% normal quantile."""


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (0, 1) when there are no trials."""
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise ValueError(f"need 0 <= successes <= trials, got {successes}/{trials}")
    if trials == 0:
        return 0.0, 1.0
    p = successes / trials
    z2 = z * z
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return lo, hi


def rate_entry(successes: int, trials: int) -> dict:
    """``{"trials", "successes", "rate", "ci95"}`` (rate 0 when there are no trials)."""
    lo, hi = wilson_interval(successes, trials)
    return {
        "trials": trials,
        "successes": successes,
        "rate": successes / trials if trials else 0.0,
        "ci95": [lo, hi],
    }


def pass_at_k(n: int, c: int, k: int) -> float:
    """Unbiased P(at least one of ``k`` draws succeeds) from ``c`` successes in ``n`` samples
    (Chen et al. 2021): 1 - C(n - c, k) / C(n, k)."""
    if not 0 <= c <= n or not 1 <= k <= n:
        raise ValueError(f"need 0 <= c <= n and 1 <= k <= n, got n={n} c={c} k={k}")
    if n - c < k:
        return 1.0
    return 1.0 - math.comb(n - c, k) / math.comb(n, k)


def mcnemar_exact(gained: int, lost: int) -> float:
    """Two-sided exact McNemar p of a paired comparison: of the trials whose outcome
    differs, ``gained`` turned to success and ``lost`` to failure (1.0 when none differ)."""
    if gained < 0 or lost < 0:
        raise ValueError(f"need counts >= 0, got {gained} gained and {lost} lost")
    if gained + lost == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(gained, gained + lost, 0.5).pvalue)
