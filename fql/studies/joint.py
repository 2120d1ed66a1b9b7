"""The joint criterion of notebook ``13_which_reading``: how probable the paper's six published
numbers are, together, under one reading's distribution over seeds (docs/model.md §7.26).

A reading (one configuration of the open choices) gives, per seed, a six-vector of success
rates (%): Table 1 at the four sizes, Figure 3's number (the rate above 0.12 m/s at 0.2 m) and
the random-velocity rate. The paper's six numbers are one such vector, from one run. The
criterion asks: if the paper had run this reading, how atypical would its six numbers be?

**The model of the per-seed six-vector** (:class:`SeedModel`), fitted on readings with
replicated seeds (:func:`fit_seed_model`) and checked on held-out seeds (:func:`loo_check`):

- per number ``j``, a quasi-binomial variance: a seed's rate ``x`` (as a proportion) around the
  reading's mean ``p`` has variance ``phi_j p (1 - p)``, ``p`` clipped to ``[0.5 / N_j, 1 -
  0.5 / N_j]`` (``N_j`` the test episodes the rate is over, so that a rate at 0 or 1 keeps the
  variance of half an episode); ``phi_j`` is pooled over every replicated reading;
- the correlation between the numbers: for a reading with one agent per obstacle size
  (``train_sizes = "each"``) the four sizes are trained on independent streams, so the only
  correlated pairs are the numbers taken from one agent: Table 1 at 0.2 m with Figure 3's
  number, and Table 1 at 0.1 m with the random-velocity rate (every other correlation is 0 by
  construction); for a reading with one agent for every size (``"all"``), all six come from one
  table and the full correlation matrix is pooled over such readings;
- the six numbers are multivariate normal with these variances and correlations.

**The joint probability** (:func:`joint_probability`): with the reading's mean ``m`` over its
``n`` seeds and covariance ``S`` at that mean, a further seed ``y`` is predicted as ``N(m, (1 +
1/n) S)``; the paper's vector ``p`` lies at squared Mahalanobis distance ``d2``, and the joint
probability is ``P(D2 >= d2)`` with ``D2 ~ chi2(6)``: the probability that one run of this
reading lands at least as far from the reading's mean as the paper's six numbers do. It is 1
when the paper's vector is the reading's mean, and it is one number for all six, not six
marginal checks. The Table-1-only distance (:func:`table1_rms`) stands beside it.

**Uncertainty** (:func:`bootstrap_scores`): a parametric bootstrap of the reading's mean (``m*
~ N(m, S / n)``) gives an interval for ``log10 P`` and for the reading's rank; a reading is
*within noise of the best* (:func:`within_noise`) when its bootstrap score reaches the best's in
at least 5 % of the replicates.

Rates in %, distances in percentage points; every function is pure (no training).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from fql.model import checks

# the numbers of a six-vector, in order (fql.studies.readings.NUMBERS names them)
PAIRS_EACH = ((0, 5), (1, 4))  # (Table 1 at 0.1 m, random), (Table 1 at 0.2 m, Figure 3)
NOISE_LEVEL = 0.05  # within noise: the bootstrap reaches the best in at least this share


@dataclass(frozen=True)
class SeedModel:
    """The fitted model of the per-seed six-vector (module docstring).

    ``numbers``: the names, in order; ``counts``: the test episodes each rate is over (the
    clip of the variance function); ``phi``: the quasi-binomial dispersion per number;
    ``corr_each`` and ``corr_all``: the correlation matrices for readings with one agent per
    size and with one agent for all sizes; ``df``: the residual degrees of freedom the
    dispersion rests on (seeds minus readings)."""

    numbers: tuple[str, ...]
    counts: tuple[int, ...]
    phi: np.ndarray
    corr_each: np.ndarray
    corr_all: np.ndarray
    df: int

    def variance(self, mean: np.ndarray) -> np.ndarray:
        """The variance (%^2) of one seed's rates around the reading means ``mean (..., k)`` (%)."""
        n = np.asarray(self.counts, dtype=float)
        p = np.clip(np.asarray(mean, dtype=float) / 100.0, 0.5 / n, 1.0 - 0.5 / n)
        return 1e4 * self.phi * p * (1.0 - p)

    def covariance(self, mean: np.ndarray, one_agent: np.ndarray | bool) -> np.ndarray:
        """The covariance (%^2) of one seed's six-vector, ``(..., k, k)``, at ``mean (..., k)``."""
        sd = np.sqrt(self.variance(mean))
        one = np.broadcast_to(np.asarray(one_agent, dtype=bool), sd.shape[:-1])
        corr = np.where(one[..., None, None], self.corr_all, self.corr_each)
        return sd[..., :, None] * corr * sd[..., None, :]


def _proportion_variance(mean: np.ndarray, counts: np.ndarray) -> np.ndarray:
    p = np.clip(np.asarray(mean, dtype=float) / 100.0, 0.5 / counts, 1.0 - 0.5 / counts)
    return 1e4 * p * (1.0 - p)


def _check_long(seeds: pd.DataFrame, numbers: Sequence[str]) -> None:
    missing = [c for c in ("reading", *numbers) if c not in seeds.columns]
    if missing:
        checks.fail("seeds", f"<table with columns {list(seeds.columns)}>",
                    f"a long table with the columns reading, {', '.join(numbers)} (missing: "
                    f"{', '.join(missing)})")


def _block_mask(k: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    mask = np.eye(k, dtype=bool)
    for a, b in pairs:
        mask[a, b] = mask[b, a] = True
    return mask


def _residuals(seeds: pd.DataFrame, numbers: tuple[str, ...], one_agent: Mapping[str, bool]
               ) -> list[tuple[bool, np.ndarray, np.ndarray]]:
    """Per reading with two seeds or more: whether it has one agent for all sizes, its seeds'
    deviations from its mean scaled by ``sqrt(n / (n - 1))`` (so that each has the variance of
    one seed about the true mean), and its mean, broadcast to the seeds."""
    out = []
    for name, g in seeds.groupby("reading", sort=False):
        x = g[list(numbers)].to_numpy(dtype=float)
        if len(x) < 2:
            continue
        m = x.mean(axis=0)
        out.append((bool(one_agent.get(name, False)), (x - m) * np.sqrt(len(x) / (len(x) - 1)),
                    np.broadcast_to(m, x.shape)))
    return out


def _pooled_correlation(parts: list[tuple[bool, np.ndarray, np.ndarray]], one: bool,
                        phi: np.ndarray, counts: np.ndarray) -> np.ndarray | None:
    chosen = [(e, m) for o, e, m in parts if o == one]
    if not chosen:
        return None
    e = np.concatenate([e for e, _ in chosen]) / np.sqrt(
        phi * _proportion_variance(np.concatenate([m for _, m in chosen]), counts))
    c = e.T @ e
    d = np.sqrt(np.clip(np.diag(c), 1e-300, None))
    r = c / d[:, None] / d[None, :]
    np.fill_diagonal(r, 1.0)
    return r


def fit_seed_model(seeds: pd.DataFrame, numbers: Sequence[str], counts: Mapping[str, int],
                   one_agent: Mapping[str, bool] | None = None,
                   pairs: Sequence[tuple[int, int]] = PAIRS_EACH) -> SeedModel:
    """The :class:`SeedModel` of the long per-seed table ``seeds`` (columns ``reading`` and
    ``numbers``, %; one row per seed), pooled over every reading with two seeds or more.

    ``counts[n]``: the test episodes rate ``n`` is over; ``one_agent[reading]``: whether that
    reading trains one agent for all sizes (default: none does). ``phi_j`` is the pooled sum of
    squared deviations from the reading means over the pooled ``(n_r - 1) p (1 - p)``; the
    correlations are those of the residuals standardised by the fitted variance, pooled, with
    only the ``pairs`` (and the diagonal) kept for one-agent-per-size readings
    (:func:`residual_correlation` gives the others, which should be near 0). A correlation
    matrix that cannot be estimated (no replicated one-agent reading) is the per-size one."""
    numbers = tuple(numbers)
    _check_long(seeds, numbers)
    k = len(numbers)
    cnt = np.array([checks.positive_int(counts[n], f"counts[{n!r}]") for n in numbers], dtype=float)
    parts = _residuals(seeds, numbers, dict(one_agent or {}))
    df = int(sum(len(e) - 1 for _, e, _ in parts))
    if df == 0:
        checks.fail("seeds", f"<{len(seeds)} rows>", "at least one reading with two seeds or more "
                    "(the model's dispersion needs replicated seeds)")
    # (n - 1) s^2 summed, over (n - 1) p (1 - p) summed: the residuals carry n / (n - 1)
    ss = sum(((e ** 2) * (len(e) - 1) / len(e)).sum(axis=0) for _, e, _ in parts)
    vv = sum((len(e) - 1) * _proportion_variance(m[0], cnt) for _, e, m in parts)
    phi = ss / np.maximum(vv, 1e-300)
    r_each = _pooled_correlation(parts, False, phi, cnt)
    r_each = np.eye(k) if r_each is None else np.where(_block_mask(k, pairs), r_each, 0.0)
    r_all = _pooled_correlation(parts, True, phi, cnt)
    return SeedModel(numbers, tuple(int(c) for c in cnt), phi, r_each,
                     r_each if r_all is None else r_all, df)


def residual_correlation(seeds: pd.DataFrame, model: SeedModel,
                         one_agent: Mapping[str, bool] | None = None, one: bool = False
                         ) -> np.ndarray | None:
    """The pooled correlation of the standardised residuals, every entry estimated (none set to
    0): for one-agent-per-size readings (``one`` False) the entries between numbers of different
    agents check the model's zeros."""
    parts = _residuals(seeds, model.numbers, dict(one_agent or {}))
    return _pooled_correlation(parts, one, model.phi, np.asarray(model.counts, dtype=float))


def mahalanobis2(model: SeedModel, mean: np.ndarray, n: np.ndarray, one_agent: np.ndarray,
                 target: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of ``target (k,)`` (%) from each reading's mean ``mean (r,
    k)``, under the predictive covariance ``(1 + 1/n) S`` of one further seed (``n (r,)``: the
    reading's seeds)."""
    mean = np.atleast_2d(np.asarray(mean, dtype=float))
    n = np.broadcast_to(np.asarray(n, dtype=float), mean.shape[:1])
    cov = model.covariance(mean, one_agent) * (1.0 + 1.0 / n)[:, None, None]
    d = np.asarray(target, dtype=float)[None, :] - mean
    return np.einsum("ri,ri->r", d, np.linalg.solve(cov, d[..., None])[..., 0])


def joint_probability(model: SeedModel, mean: np.ndarray, n: np.ndarray, one_agent: np.ndarray,
                      target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(log10 P, d2)`` per reading: the joint probability ``P = P(chi2(k) >= d2)`` that one
    further seed of the reading lies at least as far from its mean as ``target`` (the paper's
    six numbers), in log10 (``log10 P`` stays finite far in the tail), and ``d2``."""
    d2 = mahalanobis2(model, mean, n, one_agent, target)
    return stats.chi2.logsf(d2, len(model.numbers)) / np.log(10.0), d2


def table1_rms(mean: np.ndarray, target: np.ndarray, columns: Sequence[int] = (0, 1, 2, 3)
               ) -> np.ndarray:
    """Root mean square (pp) of ``mean - target`` over the Table 1 ``columns``, per reading."""
    mean = np.atleast_2d(np.asarray(mean, dtype=float))
    d = mean[:, list(columns)] - np.asarray(target, dtype=float)[list(columns)]
    return np.sqrt(np.mean(d ** 2, axis=1))


def reading_means(seeds: pd.DataFrame, numbers: Sequence[str]) -> pd.DataFrame:
    """Per reading (first-appearance order): ``n`` (seeds) and the mean of each number (%)."""
    numbers = tuple(numbers)
    _check_long(seeds, numbers)
    g = seeds.groupby("reading", sort=False)
    out = g[list(numbers)].mean()
    out.insert(0, "n", g.size())
    return out.reset_index()


def bootstrap_scores(model: SeedModel, mean: np.ndarray, n: np.ndarray, one_agent: np.ndarray,
                     target: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """``log10 P`` of :func:`joint_probability` for ``n_boot`` parametric-bootstrap means per
    reading, ``(r, n_boot)``: each mean redrawn from ``N(m, S(m) / n)`` and clipped to [0, 100]
    %, the covariance re-evaluated at the redrawn mean."""
    n_boot = checks.positive_int(n_boot, "n_boot")
    mean = np.atleast_2d(np.asarray(mean, dtype=float))
    r, k = mean.shape
    n = np.broadcast_to(np.asarray(n, dtype=float), (r,))
    one = np.broadcast_to(np.asarray(one_agent, dtype=bool), (r,))
    chol = np.linalg.cholesky(model.covariance(mean, one) / n[:, None, None])
    z = rng.standard_normal((r, n_boot, k))
    draws = np.clip(mean[:, None, :] + np.einsum("rij,rbj->rbi", chol, z), 0.0, 100.0)
    flat = draws.reshape(r * n_boot, k)
    score, _ = joint_probability(model, flat, np.repeat(n, n_boot), np.repeat(one, n_boot), target)
    return score.reshape(r, n_boot)


def within_noise(boot: np.ndarray, best: int, level: float = NOISE_LEVEL) -> np.ndarray:
    """Per reading, the share of bootstrap replicates in which its score reaches the score of
    reading ``best`` (1 for ``best`` itself), and whether that share is at least ``level``:
    ``(share (r,), within (r,))``."""
    boot = np.asarray(boot, dtype=float)
    share = np.mean(boot >= boot[best][None, :], axis=1)
    share[best] = 1.0
    return share, share >= level


def rank_intervals(boot: np.ndarray, q: tuple[float, float] = (5.0, 95.0)) -> np.ndarray:
    """The ``q`` percentiles of each reading's rank (1 = highest score) over the bootstrap
    replicates, ``(r, 2)``."""
    boot = np.asarray(boot, dtype=float)
    ranks = (-boot).argsort(axis=0, kind="stable").argsort(axis=0, kind="stable") + 1
    return np.percentile(ranks, q, axis=1).T


def loo_check(model: SeedModel, seeds: pd.DataFrame, one_agent: Mapping[str, bool] | None = None,
              min_seeds: int = 10, levels: Sequence[float] = (0.5, 0.9, 0.99)) -> pd.DataFrame:
    """The model checked on held-out seeds: for every reading with ``min_seeds`` seeds or more,
    each seed left out in turn and predicted from the others (:func:`mahalanobis2` with ``n - 1``
    seeds); under the model its ``d2`` follows ``chi2(k)``. One row per ``levels`` value: the
    nominal coverage of the central region, the observed share of held-out seeds inside it, and
    the count; a last row ``"ks"`` with the Kolmogorov-Smirnov statistic and p-value of the
    held-out ``P(chi2 >= d2)`` against U[0, 1] (seeds of one reading are not independent
    draws of the whole model, so the p-value is descriptive)."""
    d2 = loo_distances(model, seeds, one_agent, min_seeds)
    k = len(model.numbers)
    rows = []
    for lev in levels:
        inside = d2 <= stats.chi2.ppf(lev, k)
        rows.append({"check": f"{100 * lev:g}% region", "nominal": float(lev),
                     "observed": float(np.mean(inside)) if d2.size else np.nan,
                     "seeds": int(d2.size)})
    if d2.size:
        ks = stats.kstest(stats.chi2.sf(d2, k), "uniform")
        rows.append({"check": "ks", "nominal": float(ks.statistic), "observed": float(ks.pvalue),
                     "seeds": int(d2.size)})
    return pd.DataFrame(rows)


def loo_distances(model: SeedModel, seeds: pd.DataFrame, one_agent: Mapping[str, bool] | None = None,
                  min_seeds: int = 10) -> np.ndarray:
    """The held-out ``d2`` of :func:`loo_check`, every seed of every reading with at least
    ``min_seeds`` seeds, in table order."""
    numbers = model.numbers
    _check_long(seeds, numbers)
    one_agent = dict(one_agent or {})
    out = []
    for name, g in seeds.groupby("reading", sort=False):
        x = g[list(numbers)].to_numpy(dtype=float)
        n = len(x)
        if n < min_seeds:
            continue
        rest = (x.sum(axis=0)[None, :] - x) / (n - 1)  # mean of the others, per left-out seed
        one = np.full(n, bool(one_agent.get(name, False)))
        out.append(np.array([mahalanobis2(model, rest[i], np.array([n - 1]), one[i:i + 1], x[i])[0]
                             for i in range(n)]))
    return np.concatenate(out) if out else np.zeros(0)


def empirical_joint(model: SeedModel, x: np.ndarray, target: np.ndarray, one_agent: bool = False
                    ) -> float:
    """A check of the joint probability that leans on the model only for the metric: the share
    of one reading's own seeds ``x (n, k)`` (%) that lie, held out, at least as far from the
    mean of the others as ``target`` lies from the mean of all, ``(1 + count) / (n + 1)``."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 3:
        checks.fail("x", f"<{n} seeds>", "3 seeds or more")
    rest = (x.sum(axis=0)[None, :] - x) / (n - 1)
    one = np.array([one_agent])
    d_seed = np.array([mahalanobis2(model, rest[i], np.array([n - 1]), one, x[i])[0]
                       for i in range(n)])
    d_target = mahalanobis2(model, x.mean(axis=0), np.array([n]), one, target)[0]
    return float((1 + np.sum(d_seed >= d_target)) / (n + 1))


def dispersion_check(seeds: pd.DataFrame, model: SeedModel, bins: Sequence[float] = (0, 5, 20, 50,
                                                                                      80, 95, 100)
                     ) -> pd.DataFrame:
    """The variance function checked: per number and bin of the reading mean (%), the pooled
    seed variance over the pooled fitted variance (1 where the quasi-binomial form holds), with
    the residual degrees of freedom behind it."""
    numbers = model.numbers
    _check_long(seeds, numbers)
    cnt = np.asarray(model.counts, dtype=float)
    edges = np.asarray(bins, dtype=float)
    acc: dict[tuple[int, int], list[float]] = {}
    for _, g in seeds.groupby("reading", sort=False):
        x = g[list(numbers)].to_numpy(dtype=float)
        if len(x) < 2:
            continue
        m = x.mean(axis=0)
        fitted = model.phi * _proportion_variance(m, cnt)
        for j in range(len(numbers)):
            b = int(np.clip(np.searchsorted(edges, m[j], side="right") - 1, 0, len(edges) - 2))
            a = acc.setdefault((j, b), [0.0, 0.0, 0.0])
            a[0] += float(((x[:, j] - m[j]) ** 2).sum())
            a[1] += float((len(x) - 1) * fitted[j])
            a[2] += len(x) - 1
    rows = [{"number": numbers[j], "mean from (%)": edges[b], "mean to (%)": edges[b + 1],
             "observed / fitted variance": a[0] / a[1] if a[1] > 0 else np.nan, "df": int(a[2])}
            for (j, b), a in sorted(acc.items())]
    return pd.DataFrame(rows)


__all__ = ["NOISE_LEVEL", "PAIRS_EACH", "SeedModel", "bootstrap_scores", "dispersion_check",
           "empirical_joint", "fit_seed_model", "joint_probability", "loo_check", "loo_distances",
           "mahalanobis2", "rank_intervals", "reading_means", "residual_correlation", "table1_rms",
           "within_noise"]
