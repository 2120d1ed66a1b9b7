"""Summaries over seeds: the t quantile, summarize, percentile_of."""

import math

import numpy as np
import pytest

from fql.studies.stats import percentile_of, summarize, summarize_rates, t975

# Student-t 0.975 quantiles (standard tables, e.g. scipy.stats.t.ppf(0.975, df))
T975 = {1: 12.706204736, 2: 4.302652730, 3: 3.182446305, 4: 2.776445105, 5: 2.570581836,
        9: 2.262157163, 10: 2.228138852, 19: 2.093024054, 29: 2.045229642, 30: 2.042272456,
        100: 1.983971519, 1000: 1.962339081}


@pytest.mark.parametrize("df", sorted(T975))
def test_t975_against_tables(df):
    # documented accuracy: exact for df 1-2, < 4e-3 for df >= 3, < 2e-5 for df >= 9
    tol = 1e-9 if df <= 2 else (2e-5 if df >= 9 else 4e-3)
    assert abs(t975(df) - T975[df]) < tol


def test_t975_tends_to_the_normal_quantile_and_validates():
    assert t975(10**7) == pytest.approx(1.959963985, abs=1e-6)
    assert all(t975(d) > t975(d + 1) for d in range(1, 60))
    with pytest.raises(ValueError, match="df"):
        t975(0)


def test_summarize_by_hand():
    # x = 1, 2, 3, 4: mean 2.5, sd = sqrt(((1.5^2 + 0.5^2) * 2) / 3) = sqrt(5/3);
    # half-width = t975(3) * sd / 2
    s = summarize(np.array([1.0, 2.0, 3.0, 4.0]))
    sd = math.sqrt(5 / 3)
    assert s["n"] == 4 and s["mean"] == 2.5 and s["sd"] == pytest.approx(sd)
    assert s["ci_low"] == pytest.approx(2.5 - t975(3) * sd / 2)
    assert s["ci_high"] == pytest.approx(2.5 + t975(3) * sd / 2)
    assert (s["min"], s["max"]) == (1.0, 4.0)
    assert s["ci_high"] - s["ci_low"] == pytest.approx(2 * 3.182446305 * sd / 2, rel=2e-3)


def test_summarize_edge_cases():
    one = summarize([5.0])
    assert one["n"] == 1 and one["mean"] == 5.0 and math.isnan(one["sd"]) and math.isnan(one["ci_low"])
    same = summarize([2.0, 2.0, 2.0])
    assert same["sd"] == 0.0 and same["ci_low"] == same["ci_high"] == 2.0
    with pytest.raises(ValueError, match="values"):
        summarize([])


def test_percentile_of():
    sample = np.array([1.0, 2.0, 3.0, 4.0])
    assert percentile_of(0.5, sample) == 0.0
    assert percentile_of(5.0, sample) == 100.0
    assert percentile_of(2.5, sample) == 50.0
    assert percentile_of(2.0, sample) == 37.5  # 1 below, 1 tie counting half: 1.5 / 4
    assert percentile_of(3.0, [3.0, 3.0]) == 50.0
    with pytest.raises(ValueError, match="sample"):
        percentile_of(1.0, [])


def test_rate_intervals_stay_within_0_and_100():
    # two seeds at 79 % and 100 %: the t interval is [-43.9, 222.9]; a rate's is [0, 100]
    raw = summarize([79.0, 100.0])
    assert raw["ci_low"] < 0 and raw["ci_high"] > 100
    s = summarize_rates([79.0, 100.0])
    assert (s["ci_low"], s["ci_high"]) == (0.0, 100.0) and s["mean"] == raw["mean"]
    # nearly every seed at 100 %: the upper end stops at 100
    near = summarize_rates([100.0] * 29 + [98.0])
    assert near["ci_high"] == 100.0 and near["ci_low"] < near["mean"]
    # inside the bounds nothing changes
    inside = [40.0, 55.0, 61.0, 47.0]
    assert summarize_rates(inside) == summarize(inside)
    with pytest.raises(ValueError, match=r"^values=\[101.0\] is invalid: "
                                         r"allowed finite values in \[0, 100\] %"):
        summarize_rates([50.0, 101.0])
    # a rate of 100 * probability may overshoot by rounding: accepted, the interval still in bounds
    s = summarize_rates([100.00000000001408, 99.0])
    assert s["mean"] == (100.00000000001408 + 99.0) / 2 and s["ci_high"] == 100.0


@pytest.mark.parametrize("values", [[0.0, 100.0], [100.0, 100.0, 99.0], [0.0, 0.0, 3.0], [50.0, 51.0]])
def test_every_rate_interval_respects_the_bounds_and_contains_the_mean(values):
    s = summarize_rates(values)
    assert 0.0 <= s["ci_low"] <= s["mean"] <= s["ci_high"] <= 100.0


def test_comparison_and_variant_rows_use_the_rate_interval():
    from fql.studies.comparison import rate_row

    row = rate_row("p", 0.1, "x", np.array([100.0, 79.0]))
    assert (row["ci_low (%)"], row["ci_high (%)"]) == (0.0, 100.0)
