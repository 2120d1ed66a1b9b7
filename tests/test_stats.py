"""Summaries over seeds: the t quantile, summarize, percentile_of."""

import math

import numpy as np
import pytest

from fql.model.stats import percentile_of, summarize, t975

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
