"""The joint criterion of notebook 13 (fql.studies.joint): the seed model recovers a known
dispersion and correlation from synthetic seeds drawn from it, the joint probability on
hand-worked cases, its calibration on held-out seeds of the same model (and its failure on seeds
of another), the bootstrap's noise set and rank intervals, and the Table-1-only distance."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fql.studies import joint

NUMBERS = ("t1", "t2", "t3", "t4", "f3", "rv")
COUNTS = {"t1": 1000, "t2": 1000, "t3": 1000, "t4": 1000, "f3": 700, "rv": 1000}
PHI = np.array([0.04, 0.05, 0.03, 0.02, 0.06, 0.03])
RHO_EACH = {(0, 5): 0.5, (1, 4): 0.8}


def true_model(rho_all: float = 0.3, d0: float = np.inf) -> joint.SeedModel:
    k = len(NUMBERS)
    each = np.eye(k)
    for (a, b), r in RHO_EACH.items():
        each[a, b] = each[b, a] = r
    full = np.full((k, k), rho_all)
    np.fill_diagonal(full, 1.0)
    for (a, b), r in RHO_EACH.items():
        full[a, b] = full[b, a] = r
    return joint.SeedModel(NUMBERS, tuple(COUNTS[n] for n in NUMBERS), PHI,
                           np.full(len(NUMBERS), d0), each, full, 0)


def synthetic(model: joint.SeedModel, n_readings: int, n_seeds: int, seed: int = 0,
              one_every: int = 0) -> tuple[pd.DataFrame, dict[str, bool]]:
    """Seeds drawn from ``model`` around random reading means in [15, 85] %, each reading's
    dispersion drawn from the model's prior (scaled inverse chi-square with ``d0`` df)."""
    rng = np.random.default_rng(seed)
    rows, one = [], {}
    for r in range(n_readings):
        name = f"R{r}"
        one[name] = bool(one_every and r % one_every == 0)
        mean = rng.uniform(15, 85, len(NUMBERS))
        d0 = model.d0
        phi = np.where(np.isinf(d0), model.phi,
                       model.phi * np.where(np.isinf(d0), 1.0, d0) / rng.chisquare(
                           np.where(np.isinf(d0), 1.0, d0)))
        x = rng.multivariate_normal(mean, model.covariance(mean, one[name], phi), size=n_seeds)
        rows += [{"reading": name, "seed": s, **dict(zip(NUMBERS, x[s], strict=True))}
                 for s in range(n_seeds)]
    return pd.DataFrame(rows), one


def test_the_fit_recovers_the_dispersion_and_the_correlations():
    truth = true_model()
    seeds, one = synthetic(truth, 800, 6, one_every=2)
    m = joint.fit_seed_model(seeds, NUMBERS, COUNTS, one)
    assert m.df == 800 * 5 and np.all(m.d0 > 15)  # one dispersion for all: a large d0
    np.testing.assert_allclose(m.phi, PHI, rtol=0.15)
    np.testing.assert_allclose(m.corr_each, truth.corr_each, atol=0.08)
    np.testing.assert_allclose(m.corr_all, truth.corr_all, atol=0.08)
    # the zeros of the per-size model are zeros by construction; the residuals agree with them
    raw = joint.residual_correlation(seeds, m, one, one=False)
    off = ~joint._block_mask(len(NUMBERS), joint.PAIRS_EACH)
    assert np.all(m.corr_each[off] == 0.0) and np.abs(raw[off]).max() < 0.1


def test_the_fit_recovers_a_finite_prior_df_and_moderates_towards_the_prior():
    truth = true_model(d0=8.0)
    seeds, one = synthetic(truth, 600, 6, seed=5)
    m = joint.fit_seed_model(seeds, NUMBERS, COUNTS, one)
    np.testing.assert_allclose(m.d0, 8.0, rtol=0.35)
    np.testing.assert_allclose(m.phi, PHI, rtol=0.15)
    mod = m.moderated(np.array([[0.0] * 6, list(PHI * 3)]), np.array([1.0, 100.0]))
    assert np.all(mod[0] < m.phi) and np.all(mod[0] > 0)  # one df: close to the prior
    np.testing.assert_allclose(mod[1], PHI * 3, rtol=0.1)  # many df: close to its own
    assert np.all(m.nu(np.array([1, 30])) == np.min(m.d0) + np.array([0, 29]))


def test_without_replicated_one_agent_readings_the_per_size_correlation_serves_both():
    seeds, _ = synthetic(true_model(), 40, 3)
    m = joint.fit_seed_model(seeds, NUMBERS, COUNTS)
    assert np.array_equal(m.corr_all, m.corr_each)


def test_a_fit_needs_replicated_seeds_and_the_named_columns():
    seeds, _ = synthetic(true_model(), 5, 1)
    with pytest.raises(ValueError, match="two seeds or more"):
        joint.fit_seed_model(seeds, NUMBERS, COUNTS)
    with pytest.raises(ValueError, match="missing: f3"):
        joint.fit_seed_model(seeds.drop(columns="f3"), NUMBERS, COUNTS)


def test_the_variance_is_quasi_binomial_and_clipped_at_half_an_episode():
    m = true_model()
    v = m.variance(np.array([50.0, 0.0, 100.0, 20.0, 0.0, 50.0]))
    assert v[0] == pytest.approx(1e4 * 0.04 * 0.25)
    p = 0.5 / 1000
    assert v[1] == pytest.approx(1e4 * 0.05 * p * (1 - p)) and v[2] == pytest.approx(1e4 * 0.03 * p * (1 - p))
    assert v[4] == pytest.approx(1e4 * 0.06 * (0.5 / 700) * (1 - 0.5 / 700))


def test_joint_probability_hand_cases():
    m = true_model()
    mean = np.array([[60.0, 30.0, 20.0, 5.0, 1.0, 85.0]])
    score, d2 = joint.joint_probability(m, mean, np.array([1]), np.array([False]), mean[0])
    assert d2[0] == pytest.approx(0.0) and score[0] == pytest.approx(0.0)  # log10 1
    # one number off by k predictive sd, the others at the mean: d2 = k^2 / (1 - rho^2) along a
    # correlated pair's axis is larger than the marginal k^2, and exactly k^2 for a lone number
    sd = np.sqrt(m.variance(mean[0]) * 2.0)  # (1 + 1/n) with n = 1
    target = mean[0].copy()
    target[2] += 2.0 * sd[2]
    _, d2 = joint.joint_probability(m, mean, np.array([1]), np.array([False]), target)
    assert d2[0] == pytest.approx(4.0)
    target = mean[0].copy()
    target[1] += 2.0 * sd[1]
    _, d2 = joint.joint_probability(m, mean, np.array([1]), np.array([False]), target)
    assert d2[0] == pytest.approx(4.0 / (1 - 0.8 ** 2))
    s, _ = joint.joint_probability(m, mean, np.array([1]), np.array([False]), target)
    assert s[0] == pytest.approx(np.log10(stats.chi2.sf(4.0 / 0.36, 6)))


def test_more_seeds_narrow_the_prediction():
    m = true_model()
    mean = np.array([[60.0, 30.0, 20.0, 5.0, 10.0, 70.0]] * 2)
    target = np.array([65.6, 31.3, 21.7, 4.8, 0.0, 85.0])
    _, d2 = joint.joint_probability(m, mean, np.array([1, 30]), np.array([False, False]), target)
    assert d2[1] == pytest.approx(d2[0] * 2.0 / (1 + 1 / 30))


def test_held_out_seeds_of_the_model_are_calibrated_and_seeds_of_another_are_not():
    truth = true_model()
    seeds, one = synthetic(truth, 60, 30, seed=1, one_every=3)
    fitted = joint.fit_seed_model(seeds, NUMBERS, COUNTS, one)
    check = joint.loo_check(fitted, seeds, one).set_index("check")
    for lev in (0.5, 0.9, 0.99):
        assert abs(check.loc[f"{100 * lev:g}% region", "observed"] - lev) < 0.04
    assert check.loc["ks", "seeds"] == 1800
    # heavier tails than the model: the 99 % region holds visibly fewer held-out seeds
    rng = np.random.default_rng(2)
    heavy = seeds.copy()
    for n in NUMBERS:
        heavy[n] = heavy.groupby("reading")[n].transform("mean") + (
            heavy[n] - heavy.groupby("reading")[n].transform("mean")) * rng.standard_t(2, len(heavy)) / 1.4
    bad = joint.loo_check(fitted, heavy, one).set_index("check")
    assert bad.loc["99% region", "observed"] < 0.95


def test_heterogeneous_readings_are_calibrated_by_the_t_prediction():
    truth = true_model(d0=6.0)
    seeds, one = synthetic(truth, 200, 12, seed=6)
    fitted = joint.fit_seed_model(seeds, NUMBERS, COUNTS, one)
    check = joint.loo_check(fitted, seeds, one).set_index("check")
    for lev in (0.5, 0.9, 0.99):
        assert abs(check.loc[f"{100 * lev:g}% region", "observed"] - lev) < 0.04


def test_the_empirical_joint_probability_is_high_at_the_centre_and_low_far_out():
    truth = true_model()
    rng = np.random.default_rng(3)
    mean = np.array([60.0, 30.0, 20.0, 5.0, 10.0, 70.0])
    x = rng.multivariate_normal(mean, truth.covariance(mean, False), size=30)
    assert joint.empirical_joint(truth, x, x.mean(axis=0)) == 1.0
    far = mean + 6 * np.sqrt(truth.variance(mean))
    assert joint.empirical_joint(truth, x, far) == pytest.approx(1 / 31)
    with pytest.raises(ValueError, match="3 seeds or more"):
        joint.empirical_joint(truth, x[:2], mean)


def test_bootstrap_noise_set_and_rank_intervals():
    m = true_model()
    target = np.array([65.6, 31.3, 21.7, 4.8, 1.0, 85.0])
    mean = np.array([target, target + 1.0, target + 15.0, target - 30.0])
    mean[:, 4] = [1.0, 2.0, 20.0, 1.0]
    r = joint.Readings(list("abcd"), np.array([30] * 4), mean, np.tile(m.phi, (4, 1)),
                       np.zeros(4, bool))
    boot = joint.bootstrap_scores(m, r, target, 400, np.random.default_rng(0))
    assert boot.shape == (4, 400) and np.all(boot <= 0.0)
    share, within = joint.within_noise(boot, 0)
    assert share[0] == 1.0 and within[1] and not within[2] and not within[3]
    ranks = joint.rank_intervals(boot)
    assert ranks.shape == (4, 2) and ranks[0, 0] == 1 and ranks[3, 0] >= 3
    # the same generator state gives the same replicates
    again = joint.bootstrap_scores(m, r, target, 400, np.random.default_rng(0))
    assert np.array_equal(boot, again)


def test_summarise_and_score_agree_with_the_direct_computation():
    truth = true_model(d0=10.0)
    seeds, one = synthetic(truth, 30, 4, seed=7, one_every=5)
    m = joint.fit_seed_model(seeds, NUMBERS, COUNTS, one)
    r = joint.summarise(m, seeds, one)
    assert r.names[:2] == ["R0", "R1"] and list(r.one_agent[:2]) == [True, False]
    target = np.array([65.6, 31.3, 21.7, 4.8, 0.0, 85.0])
    s, d2 = joint.score(m, r, target)
    s2, d22 = joint.joint_probability(m, r.mean, r.n, r.one_agent, target, r.phi)
    assert np.array_equal(s, s2) and np.array_equal(d2, d22)
    assert np.all(s <= 0)
    k = len(NUMBERS)
    np.testing.assert_allclose(10 ** s, stats.f.sf(d2 / k, k, m.nu(r.n)))


def test_table1_rms_and_reading_means():
    target = np.array([65.6, 31.3, 21.7, 4.8, 0.0, 85.0])
    mean = np.array([[65.6 + 2, 31.3 - 2, 21.7 + 2, 4.8 - 2, 50.0, 10.0]])
    assert joint.table1_rms(mean, target)[0] == pytest.approx(2.0)
    seeds = pd.DataFrame({"reading": ["b", "b", "a"], **{n: [1.0, 3.0, 5.0] for n in NUMBERS}})
    means = joint.reading_means(seeds, NUMBERS)
    assert list(means["reading"]) == ["b", "a"] and list(means["n"]) == [2, 1]
    assert list(means["t1"]) == [2.0, 5.0]


def test_the_dispersion_check_is_near_1_on_the_model_and_names_its_bins():
    truth = true_model()
    seeds, one = synthetic(truth, 200, 5, seed=4)
    fitted = joint.fit_seed_model(seeds, NUMBERS, COUNTS, one)
    d = joint.dispersion_check(seeds, fitted)
    assert set(d["number"]) == set(NUMBERS)
    big = d[d["df"] >= 200]
    assert len(big) and np.all(np.abs(big["observed / fitted variance"] - 1.0) < 0.25)
