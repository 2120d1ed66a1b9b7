"""The best planner against a random velocity, by dynamic programming (docs/model.md §8.3).

Velocity model (Table 3): during every step ``v = base + U[-a, a]`` m/s, drawn independently
of everything before. The planner sees ``(d_obs, v_obs)``; ``v_obs`` is the velocity of the
previous second, independent of the coming one, and the gap after a step depends only on the
gap before it, the step and the coming velocity. So the state ``(d, v_obs)`` has a transition
kernel and a success probability that do not depend on ``v_obs``: the optimal value, and an
optimal policy, are functions of ``d`` alone (and no policy using the history can do better,
since the gap is observed exactly and the velocities are i.i.d.).

With the gap ``d`` (m) before a step of length ``s`` (m) and ``v`` the velocity during it
(docs/model.md §1.3): stance crash if ``v >= d``; success if ``d - s + L < v < d``; landing crash if
``d - s <= v <= d - s + L``; otherwise the new gap is ``d - s - v > 0``. The success
probability ``V`` solves

    V(d) = max_s [ P(d - s + L < v < d) + E[ V(d - s - v); v < d - s ] ].

``V`` is represented by its values on a uniform grid of ``n_d`` gaps over ``[0, D]``
(piecewise linear between them), so the expectation is an exact integral of a piecewise
linear function; ``s`` ranges over ``n_actions`` evenly spaced lengths in ``[0.1, 0.5]``.
Value iteration from ``V = 0`` increases monotonically and stops at its fixed point (each step
shortens the gap by at least 0.1 m, so at most ``D / 0.1 + 1`` sweeps change anything).
The policy acts by one-step look-ahead on the converged ``V`` at the gap it observes.

This is the optimum for the model's observation (``v_obs_mode="previous"``). Under the named variant
``"current"`` (``v_obs`` is the coming step's velocity) ``v_obs`` is informative and this
policy, which ignores it, is still valid but no longer optimal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.config import PAPER, FQLConfig, check_config
from fql.model.env import STEP_MAX, STEP_MIN, SUCCESS, check_obstacle_size
from fql.model.policy import check_observation, check_observations, run_policy
from fql.model.velocity import NoisyVelocity

MAX_GRID = 100_000  # gap nodes or step lengths of a DP grid
TIE_TOL = 1e-12  # look-ahead values within this of the best count as best (first = shortest)


def _antiderivative(values: np.ndarray, h: float) -> np.ndarray:
    """``W`` at the nodes: cumulative trapezoid of piecewise-linear ``V`` (exact)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * h * (values[1:] + values[:-1]))])


def _locate(x: np.ndarray, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell index and position in it of points ``x`` (clipped to ``[0, (n-1) h]``)."""
    p = np.clip(x / h, 0.0, n - 1.0)
    i = np.minimum(p.astype(np.int64), n - 2)
    return i, p - i


class _Backup:
    """The Bellman backup at fixed query gaps ``d (m,)`` and actions ``s (A,)``."""

    def __init__(self, d: np.ndarray, s: np.ndarray, size: float, lo: float, hi: float,
                 h: float, n: int) -> None:
        self.h, self.n = h, n
        dd, ss = d[:, None], s[None, :]
        self.deterministic = hi - lo <= 0.0
        if self.deterministic:  # v = lo = hi exactly
            self.p_success = ((dd - ss + size < lo) & (lo < dd)).astype(float)
            x = dd - ss - lo
            self.live = x > 0
            self.i, self.t = _locate(np.where(self.live, x, 0.0), h, n)
        else:
            width = hi - lo
            self.p_success = np.clip(np.minimum(dd, hi) - np.maximum(dd - ss + size, lo), 0.0, None) / width
            # E[V(d - s - v); v < d - s] = (W(d - s - lo) - W(max(d - s - hi, 0))) / width
            x1 = dd - ss - lo
            x0 = np.maximum(dd - ss - hi, 0.0)
            self.live = x1 > 0
            self.i1, self.t1 = _locate(np.where(self.live, x1, 0.0), h, n)
            self.i0, self.t0 = _locate(np.where(self.live, x0, 0.0), h, n)
            self.scale = 1.0 / width

    def _w(self, w: np.ndarray, v: np.ndarray, i: np.ndarray, t: np.ndarray) -> np.ndarray:
        vi, vj = v[i], v[i + 1]
        return w[i] + self.h * t * (vi + 0.5 * (vj - vi) * t)

    def q(self, v: np.ndarray) -> np.ndarray:
        """Success probability of each (gap, action) when ``V`` (on the grid) follows."""
        if self.deterministic:
            cont = v[self.i] + (v[self.i + 1] - v[self.i]) * self.t
        else:
            w = _antiderivative(v, self.h)
            cont = (self._w(w, v, self.i1, self.t1) - self._w(w, v, self.i0, self.t0)) * self.scale
        return self.p_success + np.where(self.live, cont, 0.0)


@dataclass
class DPPolicy:
    """The solved planner. ``value (n_d,)`` success probability on ``d_grid`` (m);
    ``actions (A,)`` the step lengths (m) searched; ``success_probability`` the value at the
    start gap; ``sweeps`` value-iteration sweeps; ``history`` the start-gap value per sweep."""

    size: float
    base: float
    amplitude: float
    d_grid: np.ndarray
    actions: np.ndarray
    value: np.ndarray
    success_probability: float
    sweeps: int
    history: np.ndarray
    initial_distance: float

    @property
    def lo(self) -> float:
        return self.base - self.amplitude

    @property
    def hi(self) -> float:
        return self.base + self.amplitude

    def q_values(self, d_obs: np.ndarray) -> np.ndarray:
        """Success probability ``(m, A)`` of each action at gaps ``d_obs (m,)`` (m)."""
        d = np.clip(np.asarray(d_obs, dtype=float).ravel(), 0.0, self.d_grid[-1])
        h = float(self.d_grid[1] - self.d_grid[0])
        return _Backup(d, self.actions, self.size, self.lo, self.hi, h, self.d_grid.size).q(self.value)

    def step_for(self, d_obs: np.ndarray) -> np.ndarray:
        """Best step length (m) at each gap (first, i.e. shortest, of the near-ties)."""
        q = self.q_values(d_obs)
        best = q >= q.max(axis=1, keepdims=True) - TIE_TOL
        return self.actions[np.argmax(best, axis=1)]

    def decide(self, d_obs: float, v_obs: float) -> float:
        """The step (m) at one observation (:class:`fql.model.policy.Planner`); ``v_obs``
        carries no information (module doc) but must be finite."""
        d_obs, _ = check_observation(d_obs, v_obs)
        return float(self.step_for(np.array([d_obs]))[0])

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """Steps (m) at arrays of observations (same shape), vectorised."""
        d, _ = check_observations(d_obs, v_obs)
        return self.step_for(d).reshape(d.shape)


def solve_dp(size: float, base: float = 0.1, amplitude: float = 0.1, cfg: FQLConfig = PAPER,
             n_d: int = 2001, n_actions: int = 161, max_sweeps: int = 500, tol: float = 0.0
             ) -> DPPolicy:
    """Value iteration for obstacle ``size`` (m) against ``v = base + U[-amplitude, amplitude]``
    (m/s): ``n_d`` gap nodes over ``[0, cfg.initial_distance]``, ``n_actions`` step lengths
    over ``[0.1, 0.5]`` m. Stops when no value moves by more than ``tol``."""
    size = check_obstacle_size(size, "size")
    NoisyVelocity(base, amplitude)  # validates base >= 0 and 0 <= amplitude <= base
    cfg = check_config(cfg, "cfg")
    n_d = checks.integer(n_d, "n_d", 3, MAX_GRID, "the Bellman backup holds n_d x n_actions values")
    n_actions = checks.integer(n_actions, "n_actions", 1, MAX_GRID,
                               "the Bellman backup holds n_d x n_actions values")
    tol = checks.number(tol, "tol", 0.0)
    max_sweeps = checks.positive_int(max_sweeps, "max_sweeps")
    dist = cfg.initial_distance
    d = np.linspace(0.0, dist, int(n_d))
    s = np.linspace(STEP_MIN, STEP_MAX, int(n_actions)) if n_actions > 1 else np.array([STEP_MAX])
    h = float(d[1] - d[0])
    backup = _Backup(d, s, size, base - amplitude, base + amplitude, h, d.size)
    v = np.zeros(d.size)
    history = []
    sweeps = 0
    for sweeps in range(1, max_sweeps + 1):  # noqa: B007
        v_new = backup.q(v).max(axis=1)
        history.append(v_new[-1])
        change = float(np.max(np.abs(v_new - v)))
        v = v_new
        if change <= tol:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in max_sweeps={max_sweeps} sweeps")
    return DPPolicy(size, float(base), float(amplitude), d, s, v, float(v[-1]), sweeps,
                    np.array(history), dist)


def simulate_dp(policy: DPPolicy, cfg: FQLConfig, uniforms: np.ndarray) -> np.ndarray:
    """Outcome codes of the DP policy on the random-velocity trials ``uniforms`` (one per row)."""
    out, _ = run_policy(policy, uniforms.shape[0], policy.size,
                        NoisyVelocity(policy.base, policy.amplitude), cfg, uniforms)
    return out


def dp_convergence(size: float, cfg: FQLConfig, grids: list[tuple[int, int]], uniforms: np.ndarray,
                   base: float = 0.1, amplitude: float = 0.1) -> tuple[pd.DataFrame, list[DPPolicy]]:
    """One row per grid ``(n_d, n_actions)``: sweeps, predicted success (%), success on the
    trials ``uniforms`` (%), and the change of both from the previous row (points)."""
    rows, policies = [], []
    for n_d, n_a in grids:
        p = solve_dp(size, base, amplitude, cfg, n_d, n_a)
        sim = 100.0 * float(np.mean(simulate_dp(p, cfg, uniforms) == SUCCESS))
        rows.append({"L_obs (m)": float(size), "n_d": int(n_d), "n_actions": int(n_a),
                     "gap step (mm)": 1000.0 * float(p.d_grid[1] - p.d_grid[0]),
                     "action step (mm)": 1000.0 * float(p.actions[1] - p.actions[0]) if n_a > 1 else 0.0,
                     "sweeps": p.sweeps, "predicted (%)": 100.0 * p.success_probability,
                     f"{uniforms.shape[0]} trials (%)": sim})
        policies.append(p)
    df = pd.DataFrame(rows)
    df["change of predicted (points)"] = df["predicted (%)"].diff().abs()
    df["change on trials (points)"] = df[f"{uniforms.shape[0]} trials (%)"].diff().abs()
    return df, policies


def dp_check(policy: DPPolicy, cfg: FQLConfig, uniforms: np.ndarray) -> dict:
    """The policy's success on many trials ``uniforms`` against its prediction: rate (%),
    binomial standard error (points) and the difference in standard errors."""
    n = uniforms.shape[0]
    rate = float(np.mean(simulate_dp(policy, cfg, uniforms) == SUCCESS))
    se = float(np.sqrt(max(rate * (1 - rate), 1.0 / n) / n))
    return {"L_obs (m)": policy.size, "predicted (%)": 100.0 * policy.success_probability,
            "trials": n, "simulated (%)": 100.0 * rate, "standard error (points)": 100.0 * se,
            "difference (standard errors)": (rate - policy.success_probability) / se}


__all__ = ["DPPolicy", "dp_check", "dp_convergence", "simulate_dp", "solve_dp"]
