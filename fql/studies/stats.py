"""Summaries over seeds: mean, sd, 95% confidence interval, range, and a value's percentile.

The confidence interval is the Student t interval for the mean over seeds (docs/model.md §5.5).
A success rate cannot leave [0, 100] %, so for rates (:func:`summarize_rates`, used for every
percentage in the tables and the report) the t interval is clipped to [0, 100]: the clipping
only removes values no rate can take (e.g. 100.1 when nearly every seed scores 100 %) and
leaves every interval that lies inside the bounds unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from fql.model import checks

PERCENT = (0.0, 100.0)  # the bounds of a success rate (%)
RATE_SLACK = 1e-9  # %, rounding of 100 * probability tolerated beyond the bounds

Z975 = 1.959963984540054  # standard normal 0.975 quantile


def t975(df: int) -> float:
    """Student-t 0.975 quantile, Cornish-Fisher expansion.

    Absolute error < 4e-3 for df >= 3 and < 2e-5 for df >= 9 (df 1 and 2 are exact).
    """
    if df < 1:
        raise ValueError(f"df={df!r} is invalid: allowed an integer >= 1")
    if df == 1:
        return 12.706204736174707
    if df == 2:
        return 4.302652729749464
    z = Z975
    g1 = (z**3 + z) / 4
    g2 = (5 * z**5 + 16 * z**3 + 3 * z) / 96
    g3 = (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384
    g4 = (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / 92160
    return z + g1 / df + g2 / df**2 + g3 / df**3 + g4 / df**4


def summarize(values: np.ndarray, bounds: tuple[float, float] = (-math.inf, math.inf)
              ) -> dict[str, float]:
    """``n, mean, sd, ci_low, ci_high, min, max`` of a sample: the 95% t interval for the mean,
    clipped to ``bounds`` (the values the quantity can take; none by default). With one value
    the sd and the interval are NaN."""
    x = checks.array(values, "values").ravel()
    if x.size == 0:
        raise ValueError("values=[] is invalid: allowed one or more numbers")
    lo, hi = bounds
    n, mean = x.size, float(x.mean())
    sd = float(x.std(ddof=1)) if n > 1 else float("nan")
    half = t975(n - 1) * sd / math.sqrt(n) if n > 1 else float("nan")
    ci_low, ci_high = mean - half, mean + half
    if n > 1:
        ci_low, ci_high = min(max(ci_low, lo), hi), max(min(ci_high, hi), lo)
    return {"n": n, "mean": mean, "sd": sd, "ci_low": ci_low, "ci_high": ci_high,
            "min": float(x.min()), "max": float(x.max())}


def summarize_rates(values: np.ndarray) -> dict[str, float]:
    """:func:`summarize` of success rates (%): the t interval clipped to [0, 100]. Rates computed
    as ``100 * probability`` may overshoot a bound by rounding; up to ``RATE_SLACK`` is accepted."""
    x = checks.array(values, "values", low=PERCENT[0], high=PERCENT[1], unit="%", slack=RATE_SLACK)
    return summarize(x, PERCENT)


def percentile_of(value: float, sample: np.ndarray) -> float:
    """Percentage of the sample below ``value``, ties counting half (0-100)."""
    x = np.asarray(sample, dtype=float).ravel()
    if x.size == 0:
        raise ValueError("sample is empty: allowed one or more numbers")
    return float(100.0 * (np.sum(x < value) + 0.5 * np.sum(x == value)) / x.size)
