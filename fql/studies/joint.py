"""The joint criterion of notebook ``13_which_reading``: how probable the paper's six published
numbers are, together, under one reading's distribution over seeds (docs/model.md §7.24).

A reading (one configuration of the open choices) gives, per seed, a six-vector of success
rates (%): Table 1 at the four sizes, Figure 3's number (the rate above 0.12 m/s at 0.2 m) and
the random-velocity rate. The paper's six numbers are one such vector, from one run. The
criterion asks: if the paper had run this reading, how atypical would its six numbers be?

**The model of the per-seed six-vector** (:class:`SeedModel`), fitted on readings with
replicated seeds (:func:`fit_seed_model`) and checked on held-out seeds (:func:`loo_check`):

- per number ``j``, a quasi-binomial variance: a seed's rate ``x`` (as a proportion) around the
  reading's mean ``p`` has variance ``phi_rj p (1 - p)``, ``p`` clipped to ``[0.5 / N_j, 1 -
  0.5 / N_j]`` (``N_j`` the test episodes the rate is over, so that a rate at 0 or 1 keeps the
  variance of half an episode);
- the dispersion ``phi_rj`` differs between readings: it is the reading's own estimate
  moderated towards a prior ``s0_j^2`` with ``d0_j`` degrees of freedom, both estimated from
  the spread of the readings' estimates (the empirical-Bayes moments of Smyth's *limma*):
  ``phi_rj = (d0_j s0_j^2 + (n_r - 1) phi^_rj) / (d0_j + n_r - 1)``; a reading with one seed
  has ``phi_rj = s0_j^2``;
- the correlation between the numbers: for a reading with one agent per obstacle size
  (``train_sizes = "each"``) the four sizes are trained on independent streams, so the only
  correlated pairs are the numbers taken from one agent: Table 1 at 0.2 m with Figure 3's
  number, and Table 1 at 0.1 m with the random-velocity rate (every other correlation is 0 by
  construction); for a reading with one agent for every size (``"all"``), all six come from one
  table and the full correlation matrix is pooled over such readings;
- given the dispersions the six numbers are multivariate normal with these variances and
  correlations; the uncertainty of the dispersion makes the prediction of a further seed a
  multivariate t with ``nu = min_j d0_j + n_r - 1`` degrees of freedom (the smallest prior
  df: the heavier tail, which can only raise the joint probability).

**The joint probability** (:func:`joint_probability`): with the reading's mean ``m`` over its
``n`` seeds and covariance ``S`` at that mean, a further seed ``y`` is predicted as ``N(m, (1 +
1/n) S)`` (a t with ``nu`` df); the paper's vector ``p`` lies at squared Mahalanobis distance
``d2``, and the joint probability is ``P(D2 >= d2)`` with ``D2 / 6 ~ F(6, nu)`` (``chi2(6)``
when ``nu`` is infinite): the probability that one run of this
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
from scipy import special, stats

from fql.model import checks

# the numbers of a six-vector, in order (fql.studies.readings.NUMBERS names them)
PAIRS_EACH = ((0, 5), (1, 4))  # (Table 1 at 0.1 m, random), (Table 1 at 0.2 m, Figure 3)
NOISE_LEVEL = 0.05  # within noise: the bootstrap reaches the best in at least this share


@dataclass(frozen=True)
class SeedModel:
    """The fitted model of the per-seed six-vector (module docstring).

    ``numbers``: the names, in order; ``counts``: the test episodes each rate is over (the
    clip of the variance function); ``phi`` and ``d0``: the prior dispersion ``s0_j^2`` and its
    degrees of freedom per number (``inf``: the readings share one dispersion); ``corr_each``
    and ``corr_all``: the correlation matrices for readings with one agent per size and with
    one agent for all sizes; ``df``: the residual degrees of freedom of the fit (seeds minus
    readings, over the replicated readings)."""

    numbers: tuple[str, ...]
    counts: tuple[int, ...]
    phi: np.ndarray
    d0: np.ndarray
    corr_each: np.ndarray
    corr_all: np.ndarray
    df: int

    def variance(self, mean: np.ndarray, phi: np.ndarray | None = None) -> np.ndarray:
        """The variance (%^2) of one seed's rates around the reading means ``mean (..., k)`` (%),
        with the dispersions ``phi`` (``(..., k)``; default the prior ``self.phi``)."""
        return (self.phi if phi is None else np.asarray(phi, dtype=float)) * _proportion_variance(
            mean, np.asarray(self.counts, dtype=float))

    def covariance(self, mean: np.ndarray, one_agent: np.ndarray | bool,
                   phi: np.ndarray | None = None) -> np.ndarray:
        """The covariance (%^2) of one seed's six-vector, ``(..., k, k)``, at ``mean (..., k)``."""
        sd = np.sqrt(self.variance(mean, phi))
        one = np.broadcast_to(np.asarray(one_agent, dtype=bool), sd.shape[:-1])
        corr = np.where(one[..., None, None], self.corr_all, self.corr_each)
        return sd[..., :, None] * corr * sd[..., None, :]

    def moderated(self, phi_hat: np.ndarray, df: np.ndarray) -> np.ndarray:
        """The readings' dispersions ``(r, k)`` from their own estimates ``phi_hat (r, k)`` on
        ``df (r,)`` degrees of freedom (``n - 1``), moderated towards the prior."""
        phi_hat = np.nan_to_num(np.atleast_2d(np.asarray(phi_hat, dtype=float)))
        df = np.asarray(df, dtype=float)[:, None]
        d0 = self.d0[None, :]
        with np.errstate(invalid="ignore"):
            mixed = (d0 * self.phi + df * phi_hat) / (d0 + df)
        return np.where(np.isinf(d0), self.phi, mixed)

    def nu(self, n: np.ndarray) -> np.ndarray:
        """Degrees of freedom of the prediction of a further seed of readings with ``n`` seeds."""
        return float(np.min(self.d0)) + np.asarray(n, dtype=float) - 1.0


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


def trigamma_inverse(x: np.ndarray) -> np.ndarray:
    """``y`` with ``trigamma(y) = x`` (x > 0), by Newton's method from ``0.5 + 1/x`` (as
    *limma*'s ``trigammaInverse``)."""
    x = np.asarray(x, dtype=float)
    y = 0.5 + 1.0 / x
    for _ in range(50):
        tri = special.polygamma(1, y)
        step = tri * (1.0 - tri / x) / special.polygamma(2, y)
        y = y + step
        if np.all(np.abs(step / y) < 1e-10):
            break
    return y


def prior_dispersion(phi_hat: np.ndarray, df: np.ndarray) -> tuple[float, float]:
    """``(s0^2, d0)``: the scaled inverse-chi-square prior of the dispersions ``phi_hat`` (each
    on ``df`` degrees of freedom), by the moments of their logs (Smyth 2004, *limma*'s
    ``fitFDist``); estimates of 0 (every seed equal) carry no information on the log scale and
    are left out; ``d0 = inf`` when the estimates spread no more than sampling alone makes them."""
    phi_hat, df = np.asarray(phi_hat, dtype=float), np.asarray(df, dtype=float)
    ok = (phi_hat > 0) & (df > 0)
    if ok.sum() < 2:
        return (float(np.mean(phi_hat[ok])) if ok.any() else 0.0), float("inf")
    z, d = np.log(phi_hat[ok]), df[ok]
    e = z - special.digamma(d / 2) + np.log(d / 2)
    emean = float(e.mean())
    evar = float(np.sum((e - emean) ** 2) / (e.size - 1) - np.mean(special.polygamma(1, d / 2)))
    if evar <= 0:
        return float(np.exp(emean)), float("inf")
    d0 = float(2.0 * trigamma_inverse(np.array(evar)))
    return float(np.exp(emean + special.digamma(d0 / 2) - np.log(d0 / 2))), d0


def reading_stats(model_numbers: Sequence[str], counts: np.ndarray, seeds: pd.DataFrame
                  ) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Per reading (first-appearance order): names, seeds ``n (r,)``, means ``(r, k)`` (%) and
    own dispersion estimates ``phi_hat (r, k)`` (the seed variance over ``p (1 - p)`` at the
    mean; NaN with one seed)."""
    numbers = tuple(model_numbers)
    _check_long(seeds, numbers)
    names, ns, means, phis = [], [], [], []
    for name, g in seeds.groupby("reading", sort=False):
        x = g[list(numbers)].to_numpy(dtype=float)
        m = x.mean(axis=0)
        var = x.var(axis=0, ddof=1) if len(x) > 1 else np.full(len(numbers), np.nan)
        names.append(name)
        ns.append(len(x))
        means.append(m)
        phis.append(var / _proportion_variance(m, counts))
    return names, np.array(ns), np.array(means), np.array(phis)


def fit_seed_model(seeds: pd.DataFrame, numbers: Sequence[str], counts: Mapping[str, int],
                   one_agent: Mapping[str, bool] | None = None,
                   pairs: Sequence[tuple[int, int]] = PAIRS_EACH) -> SeedModel:
    """The :class:`SeedModel` of the long per-seed table ``seeds`` (columns ``reading`` and
    ``numbers``, %; one row per seed), from every reading with two seeds or more.

    ``counts[n]``: the test episodes rate ``n`` is over; ``one_agent[reading]``: whether that
    reading trains one agent for all sizes (default: none does). The prior dispersion and its
    df per number: :func:`prior_dispersion` of the readings' own estimates. The correlations
    are those of the residuals standardised by the pooled dispersion, pooled, with only the
    ``pairs`` (and the diagonal) kept for one-agent-per-size readings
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
    _, n, _, phi_hat = reading_stats(numbers, cnt, seeds)
    rep = n >= 2
    prior = [prior_dispersion(phi_hat[rep, j], n[rep] - 1) for j in range(k)]
    phi = np.array([p[0] for p in prior])
    d0 = np.array([p[1] for p in prior])
    # the pooled dispersion standardises the residuals of the correlation
    ss = sum(((e ** 2) * (len(e) - 1) / len(e)).sum(axis=0) for _, e, _ in parts)
    vv = sum((len(e) - 1) * _proportion_variance(m[0], cnt) for _, e, m in parts)
    pooled = ss / np.maximum(vv, 1e-300)
    r_each = _pooled_correlation(parts, False, pooled, cnt)
    r_each = np.eye(k) if r_each is None else np.where(_block_mask(k, pairs), r_each, 0.0)
    r_all = _pooled_correlation(parts, True, pooled, cnt)
    return SeedModel(numbers, tuple(int(c) for c in cnt), phi, d0, r_each,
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
                 target: np.ndarray, phi: np.ndarray | None = None) -> np.ndarray:
    """Squared Mahalanobis distance of ``target (k,)`` or ``(r, k)`` (%) from each reading's mean
    ``mean (r, k)``, under the predictive scale ``(1 + 1/n) S`` of one further seed (``n (r,)``:
    the reading's seeds; ``phi (r, k)``: its dispersions, default the prior)."""
    mean = np.atleast_2d(np.asarray(mean, dtype=float))
    n = np.broadcast_to(np.asarray(n, dtype=float), mean.shape[:1])
    cov = model.covariance(mean, one_agent, phi) * (1.0 + 1.0 / n)[:, None, None]
    d = np.asarray(target, dtype=float) - mean
    return np.einsum("ri,ri->r", d, np.linalg.solve(cov, d[..., None])[..., 0])


def tail_log10(model: SeedModel, d2: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``log10 P(D2 >= d2)`` for a further seed of readings with ``n`` seeds: ``D2 / k ~ F(k,
    nu)`` (:meth:`SeedModel.nu`), ``chi2(k)`` when ``nu`` is infinite."""
    k = len(model.numbers)
    nu = np.broadcast_to(model.nu(n), np.shape(d2))
    d2 = np.asarray(d2, dtype=float)
    with np.errstate(divide="ignore"):
        f = np.log10(np.maximum(stats.f.sf(d2 / k, k, np.where(np.isinf(nu), 1.0, nu)), 1e-300))
    return np.where(np.isinf(nu), stats.chi2.logsf(d2, k) / np.log(10.0), f)


def joint_probability(model: SeedModel, mean: np.ndarray, n: np.ndarray, one_agent: np.ndarray,
                      target: np.ndarray, phi: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(log10 P, d2)`` per reading: the joint probability that one further seed of the reading
    lies at least as far from its mean as ``target`` (the paper's six numbers), in log10
    (:func:`tail_log10`; floored at 1e-300 when the F tail underflows), and ``d2``."""
    d2 = mahalanobis2(model, mean, n, one_agent, target, phi)
    return tail_log10(model, d2, np.broadcast_to(np.asarray(n, dtype=float), d2.shape)), d2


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


@dataclass(frozen=True)
class Readings:
    """Readings summarised for the criterion (:func:`summarise`): ``names``, seeds ``n (r,)``,
    means ``(r, k)`` (%), moderated dispersions ``phi (r, k)`` and ``one_agent (r,)``."""

    names: list[str]
    n: np.ndarray
    mean: np.ndarray
    phi: np.ndarray
    one_agent: np.ndarray


def summarise(model: SeedModel, seeds: pd.DataFrame, one_agent: Mapping[str, bool] | None = None
              ) -> Readings:
    """The readings of the long per-seed table ``seeds`` under ``model``: their means and their
    dispersions moderated towards the model's prior (:meth:`SeedModel.moderated`)."""
    names, n, mean, phi_hat = reading_stats(model.numbers, np.asarray(model.counts, float), seeds)
    one = np.array([bool(dict(one_agent or {}).get(r, False)) for r in names])
    return Readings(names, n, mean, model.moderated(phi_hat, n - 1), one)


def score(model: SeedModel, r: Readings, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`joint_probability` of ``target`` for every reading of ``r``: ``(log10 P, d2)``."""
    return joint_probability(model, r.mean, r.n, r.one_agent, target, r.phi)


def bootstrap_scores(model: SeedModel, r: Readings, target: np.ndarray, n_boot: int,
                     rng: np.random.Generator) -> np.ndarray:
    """``log10 P`` of :func:`joint_probability` for ``n_boot`` parametric-bootstrap means per
    reading, ``(r, n_boot)``: each mean redrawn from ``N(m, S(m) / n)`` (the reading's
    dispersions) and clipped to [0, 100] %, the covariance re-evaluated at the redrawn mean."""
    n_boot = checks.positive_int(n_boot, "n_boot")
    mean = np.atleast_2d(r.mean)
    nr, k = mean.shape
    cov = model.covariance(mean, r.one_agent, r.phi) / r.n[:, None, None]
    chol = np.linalg.cholesky(cov + 1e-12 * np.eye(k))
    z = rng.standard_normal((nr, n_boot, k))
    draws = np.clip(mean[:, None, :] + np.einsum("rij,rbj->rbi", chol, z), 0.0, 100.0)
    flat = draws.reshape(nr * n_boot, k)
    out, _ = joint_probability(model, flat, np.repeat(r.n, n_boot), np.repeat(r.one_agent, n_boot),
                               target, np.repeat(r.phi, n_boot, axis=0))
    return out.reshape(nr, n_boot)


def within_noise(boot: np.ndarray, best: int, level: float = NOISE_LEVEL
                 ) -> tuple[np.ndarray, np.ndarray]:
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


def _held_out(model: SeedModel, x: np.ndarray, one_agent: bool) -> tuple[np.ndarray, np.ndarray]:
    """Each seed of one reading ``x (n, k)`` predicted from the others: ``(d2 (n,), log10 P (n,))``
    with the others' mean and moderated dispersion on ``n - 2`` df."""
    n = len(x)
    cnt = np.asarray(model.counts, dtype=float)
    idx = np.arange(n)
    rest = [x[idx != i] for i in range(n)]
    mean = np.array([r.mean(axis=0) for r in rest])
    phi_hat = np.array([r.var(axis=0, ddof=1) for r in rest]) / _proportion_variance(mean, cnt)
    phi = model.moderated(phi_hat, np.full(n, n - 2.0))
    d2 = mahalanobis2(model, mean, np.full(n, n - 1.0), np.full(n, one_agent), x, phi)
    return d2, tail_log10(model, d2, np.full(n, n - 1.0))


def loo_check(model: SeedModel, seeds: pd.DataFrame, one_agent: Mapping[str, bool] | None = None,
              min_seeds: int = 10, levels: Sequence[float] = (0.5, 0.9, 0.99)) -> pd.DataFrame:
    """The model checked on held-out seeds: for every reading with ``min_seeds`` seeds or more,
    each seed left out in turn and predicted from the others; under the model its tail
    probability (:func:`tail_log10`) is uniform. One row per ``levels`` value: the nominal
    coverage of the central region, the observed share of held-out seeds inside it, and the
    count; a last row ``"ks"`` with the Kolmogorov-Smirnov statistic and p-value of the held-out
    tail probabilities against U[0, 1] (seeds of one reading are not independent draws of the
    whole model, so the p-value is descriptive)."""
    p = loo_tails(model, seeds, one_agent, min_seeds)
    rows = [{"check": f"{100 * lev:g}% region", "nominal": float(lev),
             "observed": float(np.mean(p >= 1.0 - lev)) if p.size else np.nan, "seeds": int(p.size)}
            for lev in levels]
    if p.size:
        ks = stats.kstest(p, "uniform")
        rows.append({"check": "ks", "nominal": float(ks.statistic), "observed": float(ks.pvalue),
                     "seeds": int(p.size)})
    return pd.DataFrame(rows)


def loo_tails(model: SeedModel, seeds: pd.DataFrame, one_agent: Mapping[str, bool] | None = None,
              min_seeds: int = 10) -> np.ndarray:
    """The held-out tail probabilities of :func:`loo_check` (not in log10), every seed of every
    reading with at least ``min_seeds`` seeds, in table order."""
    numbers = model.numbers
    _check_long(seeds, numbers)
    one_agent = dict(one_agent or {})
    out = []
    for name, g in seeds.groupby("reading", sort=False):
        x = g[list(numbers)].to_numpy(dtype=float)
        if len(x) >= max(min_seeds, 3):
            out.append(10.0 ** _held_out(model, x, bool(one_agent.get(name, False)))[1])
    return np.concatenate(out) if out else np.zeros(0)


def empirical_joint(model: SeedModel, x: np.ndarray, target: np.ndarray, one_agent: bool = False
                    ) -> float:
    """A check of the joint probability that leans on the model only for the metric: the share
    of one reading's own seeds ``x (n, k)`` (%) that lie, held out, at least as far from the
    others as ``target`` lies from all of them (squared distances under the reading's
    moderated dispersion), ``(1 + count) / (n + 1)``."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 3:
        checks.fail("x", f"<{n} seeds>", "3 seeds or more")
    d_seed, _ = _held_out(model, x, one_agent)
    cnt = np.asarray(model.counts, dtype=float)
    m = x.mean(axis=0)
    phi = model.moderated((x.var(axis=0, ddof=1) / _proportion_variance(m, cnt))[None, :],
                          np.array([n - 1.0]))
    d_target = mahalanobis2(model, m, np.array([n]), np.array([one_agent]), target, phi)[0]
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


__all__ = ["NOISE_LEVEL", "PAIRS_EACH", "Readings", "SeedModel", "bootstrap_scores",
           "dispersion_check", "empirical_joint", "fit_seed_model", "joint_probability",
           "loo_check", "loo_tails", "mahalanobis2", "prior_dispersion", "rank_intervals",
           "reading_means", "reading_stats", "residual_correlation", "score", "summarise",
           "table1_rms", "tail_log10", "trigamma_inverse", "within_noise"]
