"""The constant-velocity bound: can ANY step sequence step over the obstacle? (docs/model.md §8.2)

Model (docs/model.md §1): gap ``D`` (2.5 m) at the start, the obstacle comes at a constant ``v`` (m/s),
steps ``s_i`` in ``[s_min, s_max]`` = [0.1, 0.5] m (continuous) or in the finite set
``config.actions`` (discrete). The robot succeeds at step ``n`` when, with ``S = s_1 + ... +
s_{n-1}`` the position of its front foot before that step and ``X = D - n v`` the near side
after it,

- the stance foot is not reached: ``S < X`` (this also keeps every earlier gap positive, since
  gaps only shrink, so no earlier step crashed), and
- the swing foot lands beyond the far side: ``S + s_n > X + L``; ``s_n = s_max`` is best.

So the success set is: some ``n >= 1`` and an achievable ``S`` in the open interval
``(X + L - s_max, X)``. The reachable gaps after ``k`` steps form the interval
``[D - k (v + s_max), D - k (v + s_min)] ∩ (0, inf)`` (continuous) or a finite set of sums
(discrete), which gives the two exact tests:

- continuous: ``s_min (n-1) < X`` and ``s_max (n-1) > X + L - s_max`` (and ``L < s_max``);
- discrete: a sum of ``n-1`` actions strictly inside ``(X + L - s_max, X)``; sums are
  enumerated exactly as integers in units of the actions' common decimal denominator.

Only ``n <= cfg.max_steps`` counts: the simulator truncates an episode after ``max_steps``
steps (never binding for the paper's 100 steps, since ``n <= D / s_min + 1 = 26``).

Exactness: the tests run vectorised in floating point; wherever a comparison is within
``1e-9`` of a tie it is redone in exact rational arithmetic, reading every number (``v``,
``L``, ``D``, the steps) as the decimal it prints as. The simulator works in floating point,
so on an exact tie (e.g. ``v = 0``, ``L = 0.4``, discrete steps: the gap before the last step
would have to be exactly 0.1 m) it may round either way; the bound counts a tie as failure.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import reduce

import numpy as np
import pandas as pd

from fql.model.config import PAPER, FQLConfig
from fql.model.env import STEP_MAX, STEP_MIN, check_obstacle_size
from fql.model.protocols import test_velocities

TIE = 1e-9  # comparisons closer than this (m) are redone exactly


def _dec(x: float) -> Fraction:
    """``x`` as the decimal number it prints as (0.1 -> 1/10), exactly."""
    return Fraction(repr(float(x)))


def _check_v(v: np.ndarray | float) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ValueError(f"v={np.ravel(v).tolist()[:5]} is invalid: allowed finite values >= 0 m/s")
    return v.ravel()


def _n_max(distance: float, s_min: float, max_steps: int) -> int:
    # s_min (n-1) < D - n v <= D  =>  n < D / s_min + 1; an episode also ends (truncated,
    # not a success) after max_steps steps, so a success needs n <= max_steps
    return min(int(math.floor(distance / s_min)) + 2, int(max_steps))


def feasible_continuous(v: np.ndarray | float, size: float, cfg: FQLConfig = PAPER,
                        step_range: tuple[float, float] = (STEP_MIN, STEP_MAX)) -> np.ndarray:
    """Whether some sequence of step lengths in ``step_range`` (m) steps over an obstacle of
    ``size`` (m) coming at constant ``v`` (m/s, array) from ``cfg.initial_distance``. Exact."""
    size = check_obstacle_size(size, "size")
    shape = np.shape(v)
    v = _check_v(v)
    s_min, s_max = (float(x) for x in step_range)
    if not 0 < s_min <= s_max:
        raise ValueError(f"step_range={step_range!r} is invalid: allowed 0 < s_min <= s_max")
    dist = cfg.initial_distance
    if not size < s_max:
        return np.zeros(shape, dtype=bool)
    out = np.zeros(v.shape, dtype=bool)
    for n in range(1, _n_max(dist, s_min, cfg.max_steps) + 1):
        x = dist - n * v
        a = x - s_min * (n - 1)                  # > 0 needed
        b = s_max * (n - 1) - (x + size - s_max)  # > 0 needed
        ok = (a > 0) & (b > 0)
        near = (np.abs(a) < TIE) | (np.abs(b) < TIE)
        out |= ok & ~near
        for i in np.flatnonzero(near & ~out):
            out[i] = _continuous_exact(float(v[i]), size, n, dist, s_min, s_max)
    return out.reshape(shape)


def _continuous_exact(v: float, size: float, n: int, dist: float, s_min: float, s_max: float
                      ) -> bool:
    x = _dec(dist) - n * _dec(v)
    return bool(_dec(s_min) * (n - 1) < x and _dec(s_max) * n > x + _dec(size))


def _action_units(actions: tuple[float, ...]) -> tuple[list[int], int]:
    """The actions as integers in units of ``1/den`` (their common decimal denominator)."""
    fr = [_dec(a) for a in actions]
    den = reduce(math.lcm, (f.denominator for f in fr), 1)
    return sorted({int(f * den) for f in fr}), den


def reachable_sums(actions: tuple[float, ...], n_steps: int) -> tuple[list[np.ndarray], int]:
    """Sums of ``j`` actions for ``j = 0 .. n_steps``, as sorted integer arrays in units of
    ``1/den``; returns ``(sums, den)``. Breadth-first over sums, deduplicated exactly."""
    units, den = _action_units(actions)
    sums = [np.array([0], dtype=np.int64)]
    for _ in range(n_steps):
        sums.append(np.unique((sums[-1][:, None] + np.array(units)[None, :]).ravel()))
    return sums, den


def feasible_discrete(v: np.ndarray | float, size: float, cfg: FQLConfig = PAPER,
                      actions: tuple[float, ...] | None = None) -> np.ndarray:
    """Whether some sequence of steps from ``actions`` (default ``cfg.actions``, m) steps over
    an obstacle of ``size`` (m) coming at constant ``v`` (m/s, array). Exact (see module)."""
    size = check_obstacle_size(size, "size")
    shape = np.shape(v)
    v = _check_v(v)
    actions = tuple(cfg.actions if actions is None else actions)
    if len(actions) < 1 or min(actions) <= 0:
        raise ValueError(f"actions={actions!r} is invalid: allowed one or more lengths > 0 m")
    dist = cfg.initial_distance
    s_max = max(actions)
    n_max = _n_max(dist, min(actions), cfg.max_steps)
    sums, den = reachable_sums(actions, n_max - 1)
    out = np.zeros(v.shape, dtype=bool)
    for n in range(1, n_max + 1):
        s = sums[n - 1]
        x = dist - n * v
        lo, hi = (x + size - s_max) * den, x * den  # need an integer sum in (lo, hi)
        j = np.searchsorted(s, lo, side="right")
        ok = (j < s.size) & (s[np.minimum(j, s.size - 1)] < hi)
        near = (np.abs(lo - np.round(lo)) < TIE * den) | (np.abs(hi - np.round(hi)) < TIE * den)
        out |= ok & ~near
        for i in np.flatnonzero(near & ~out):
            out[i] = _discrete_exact(float(v[i]), size, n, dist, s_max, s, den)
    return out.reshape(shape)


def _discrete_exact(v: float, size: float, n: int, dist: float, s_max: float, sums: np.ndarray,
                    den: int) -> bool:
    x = _dec(dist) - n * _dec(v)
    lo, hi = (x + _dec(size) - _dec(s_max)) * den, x * den
    return any(lo < int(m) < hi for m in sums)


def witness_continuous(v: float, size: float, cfg: FQLConfig = PAPER,
                       step_range: tuple[float, float] = (STEP_MIN, STEP_MAX)) -> list[float] | None:
    """A successful step sequence (m) at constant ``v`` with the fewest steps, or ``None``.

    The ``n-1`` approach steps are equal and put the front foot at the middle of the open
    interval of admissible positions; the last step is ``s_max``."""
    if not bool(feasible_continuous(np.array([v]), size, cfg, step_range)[0]):
        return None
    s_min, s_max = (_dec(x) for x in step_range)
    dist, vv, size_ = _dec(cfg.initial_distance), _dec(v), _dec(size)
    for n in range(1, _n_max(cfg.initial_distance, float(s_min), cfg.max_steps) + 1):  # exact
        x = dist - n * vv
        if n == 1:
            if x + size_ - s_max < 0 < x:
                return [float(s_max)]
            continue
        lo, hi = max(s_min * (n - 1), x + size_ - s_max), min(s_max * (n - 1), x)
        if lo < hi:
            return [float((lo + hi) / 2 / (n - 1))] * (n - 1) + [float(s_max)]
    return None


def witness_discrete(v: float, size: float, cfg: FQLConfig = PAPER,
                     actions: tuple[float, ...] | None = None) -> list[float] | None:
    """A successful sequence of steps from ``actions`` at constant ``v`` (fewest steps; among
    those the approach sum nearest the middle of the admissible interval), or ``None``."""
    actions = tuple(cfg.actions if actions is None else actions)
    if not bool(feasible_discrete(np.array([v]), size, cfg, actions)[0]):
        return None
    units, den = _action_units(actions)
    s_max = max(actions)
    n_max = _n_max(cfg.initial_distance, min(actions), cfg.max_steps)
    sums, _ = reachable_sums(actions, n_max - 1)
    for n in range(1, n_max + 1):
        x = _dec(cfg.initial_distance) - n * _dec(v)
        lo, hi = (x + _dec(size) - _dec(s_max)) * den, x * den
        inside = [int(m) for m in sums[n - 1] if lo < int(m) < hi]
        if inside:
            target = min(inside, key=lambda m: (abs(2 * m - (lo + hi)), m))
            return [u / den for u in _decompose(target, n - 1, units)] + [s_max]
    return None


def _decompose(total: int, parts: int, units: list[int]) -> list[int]:
    """``parts`` units summing to ``total`` (largest first), by backtracking over reachable sums."""
    out: list[int] = []
    reach = [{0}]
    for _ in range(parts):
        reach.append({r + u for r in reach[-1] for u in units})
    for k in range(parts, 0, -1):
        u = next(u for u in sorted(units, reverse=True) if total - u in reach[k - 1])
        out.append(u)
        total -= u
    return out


def bound_success_rate(size: float, cfg: FQLConfig = PAPER, discrete: bool = False) -> float:
    """Percentage of the test velocities (``fql.model.protocols.test_velocities(cfg)``) at which the
    obstacle of ``size`` (m) can be stepped over: the best success rate any planner can have."""
    v = test_velocities(cfg)
    ok = feasible_discrete(v, size, cfg) if discrete else feasible_continuous(v, size, cfg)
    return float(100.0 * np.mean(ok))


def bound_table(cfg: FQLConfig = PAPER, sizes: tuple[float, ...] | None = None) -> pd.DataFrame:
    """Per obstacle size: the bound's success rate (%) on the test velocities for continuous
    and discrete steps, and the test velocities (m/s) at which no sequence succeeds."""
    v = test_velocities(cfg)
    rows = []
    for size in cfg.obstacle_sizes if sizes is None else sizes:
        c, d = feasible_continuous(v, size, cfg), feasible_discrete(v, size, cfg)
        rows.append({"L_obs (m)": float(size), "continuous [0.1, 0.5] m (%)": 100.0 * c.mean(),
                     "discrete {0.1..0.5} m (%)": 100.0 * d.mean(),
                     "infeasible v, continuous (m/s)": _listing(v[~c]),
                     "infeasible v, discrete (m/s)": _listing(v[~d])})
    return pd.DataFrame(rows)


def _listing(v: np.ndarray, most: int = 6) -> str:
    if v.size == 0:
        return "none"
    text = ", ".join(f"{x:.4f}" for x in v[:most])
    return text + (f", ... ({v.size} in all)" if v.size > most else "")


__all__ = ["bound_success_rate", "bound_table", "feasible_continuous", "feasible_discrete", "reachable_sums",
           "witness_continuous", "witness_discrete"]
