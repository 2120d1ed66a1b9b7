"""The constant-velocity bound when every step also has a duration (docs/model.md §9).

With steps ``(s_i, T_i)`` and a constant ``v`` the near side after step ``n`` is
``X = D - v (T_1 + ... + T_n)``; as in :mod:`fql.planners.bound`, the robot succeeds at step
``n`` iff the sum ``S`` of its first ``n - 1`` lengths lies in the open interval
``(X + L - s_max, X)`` (the stance foot is not reached, which keeps every earlier gap
positive since gaps only shrink; the last step ``s_max`` lands beyond the far side).
Lengths and durations are chosen independently, so:

- continuous ``T`` in ``[T_min, T_max]``: ``X`` sweeps ``[D - v n T_max, D - v n T_min]`` and
  the union of the open intervals is ``(D - v n T_max + L - s_max, D - v n T_min)``, so a
  success at step ``n`` needs ``s_min (n-1) < D - v n T_min`` and
  ``s_max (n-1) > D - v n T_max + L - s_max`` (and ``L < s_max``);
- discrete: the total duration is one of the exact sums of ``n`` candidate durations
  (enumerated as integers in units of their common decimal denominator), and the sums of
  ``n - 1`` candidate lengths are enumerated as in :func:`fql.planners.bound.feasible_discrete`.

Comparisons within ``1e-9`` of a tie are redone in exact rational arithmetic; a tie counts as
failure. With the single duration 1 s both tests are those of :mod:`fql.planners.bound`, bit
for bit.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from fql.model.config import PAPER, STEP_MAX, STEP_MIN, FQLConfig, check_obstacle_size
from fql.model.env import DURATIONS, T_MAX, T_MIN, check_duration_set
from fql.model.protocols import test_velocities
from fql.planners.bound import TIE, reachable_sums


def _dec(x: float) -> Fraction:
    return Fraction(repr(float(x)))


def _check_v(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError(f"v={np.ravel(v).tolist()[:5]} is invalid: allowed finite values >= 0 m/s")
    return v.ravel()


def _n_max(distance: float, s_min: float, max_steps: int) -> int:
    return min(int(np.floor(distance / s_min)) + 2, int(max_steps))


def feasible_timed_continuous(v, size: float, cfg: FQLConfig = PAPER,
                              step_range: tuple[float, float] = (STEP_MIN, STEP_MAX),
                              duration_range: tuple[float, float] = (T_MIN, T_MAX)) -> np.ndarray:
    """Whether some sequence of ``(s, T)`` with ``s`` in ``step_range`` (m) and ``T`` in
    ``duration_range`` (s) steps over an obstacle of ``size`` (m) at constant ``v`` (m/s). Exact."""
    size = check_obstacle_size(size, "size")
    shape = np.shape(v)
    v = _check_v(v)
    s_min, s_max = (float(x) for x in step_range)
    t_min, t_max = (float(x) for x in duration_range)
    if not 0 < s_min <= s_max:
        raise ValueError(f"step_range={step_range!r} is invalid: allowed 0 < s_min <= s_max")
    if not 0 < t_min <= t_max:
        raise ValueError(f"duration_range={duration_range!r} is invalid: allowed 0 < T_min <= T_max")
    dist = cfg.initial_distance
    if not size < s_max:
        return np.zeros(shape, dtype=bool)
    out = np.zeros(v.shape, dtype=bool)
    for n in range(1, _n_max(dist, s_min, cfg.max_steps) + 1):
        x_hi = dist - n * v * t_min  # near side after the quickest n steps
        x_lo = dist - n * v * t_max  # ... after the slowest
        a = x_hi - s_min * (n - 1)
        b = s_max * (n - 1) - (x_lo + size - s_max)
        ok = (a > 0) & (b > 0)
        near = (np.abs(a) < TIE) | (np.abs(b) < TIE)
        out |= ok & ~near
        for i in np.flatnonzero(near & ~out):
            vv = _dec(v[i])
            xh, xl = _dec(dist) - n * vv * _dec(t_min), _dec(dist) - n * vv * _dec(t_max)
            out[i] = bool(_dec(s_min) * (n - 1) < xh and _dec(s_max) * n > xl + _dec(size))
    return out.reshape(shape)


def feasible_timed_discrete(v, size: float, cfg: FQLConfig = PAPER,
                            actions: tuple[float, ...] | None = None,
                            durations: tuple[float, ...] = DURATIONS) -> np.ndarray:
    """Whether some sequence of lengths from ``actions`` (m, default ``cfg.actions``) and
    durations from ``durations`` (s) steps over an obstacle of ``size`` (m) at constant ``v``
    (m/s, array). Exact (see the module docstring)."""
    size = check_obstacle_size(size, "size")
    shape = np.shape(v)
    v = _check_v(v)
    actions = tuple(cfg.actions if actions is None else actions)
    durations = check_duration_set(durations)
    if len(actions) < 1 or min(actions) <= 0:
        raise ValueError(f"actions={actions!r} is invalid: allowed one or more lengths > 0 m")
    dist = cfg.initial_distance
    s_max = max(actions)
    n_max = _n_max(dist, min(actions), cfg.max_steps)
    sums, den = reachable_sums(actions, n_max - 1)
    t_sums, t_den = reachable_sums(durations, n_max)
    out = np.zeros(v.shape, dtype=bool)
    for n in range(1, n_max + 1):
        s = sums[n - 1]
        for m in t_sums[n].tolist():
            x = dist - v * (m / t_den)
            lo, hi = (x + size - s_max) * den, x * den  # need an integer sum in (lo, hi)
            j = np.searchsorted(s, lo, side="right")
            ok = (j < s.size) & (s[np.minimum(j, s.size - 1)] < hi)
            near = (np.abs(lo - np.round(lo)) < TIE * den) | (np.abs(hi - np.round(hi)) < TIE * den)
            out |= ok & ~near
            for i in np.flatnonzero(near & ~out):
                xe = _dec(dist) - _dec(v[i]) * Fraction(m, t_den)
                lo_e, hi_e = (xe + _dec(size) - _dec(s_max)) * den, xe * den
                out[i] = any(lo_e < int(k) < hi_e for k in s)
    return out.reshape(shape)


def timed_bound_rates(size: float, cfg: FQLConfig = PAPER, durations: tuple[float, ...] = DURATIONS
                      ) -> dict[str, float]:
    """Percentage of the test velocities at which some sequence succeeds: continuous and
    discrete lengths, each with continuous durations in [T_MIN, T_MAX] or the ``durations``."""
    v = test_velocities(cfg)
    lo, hi = min(durations), max(durations)
    return {"continuous s, continuous T": 100.0 * feasible_timed_continuous(v, size, cfg,
                                                                           duration_range=(lo, hi)).mean(),
            "discrete s, discrete T": 100.0 * feasible_timed_discrete(v, size, cfg,
                                                                     durations=durations).mean()}


__all__ = ["feasible_timed_continuous", "feasible_timed_discrete", "timed_bound_rates"]
