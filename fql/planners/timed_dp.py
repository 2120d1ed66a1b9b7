"""The best planner against a random velocity when it chooses each step's length and duration
(docs/model.md §9).

Velocity model (Table 3): at the start of every step ``v = base + U[-a, a]`` m/s is drawn,
independently of everything before, and stays constant during the step, so a step of
duration ``T`` moves the obstacle by ``w = v T``, uniform on ``[(base - a) T, (base + a) T]``.
As in :mod:`fql.planners.dp`, ``v_obs`` (the previous step's velocity) is independent of the
coming one, and the gap after a step depends only on the gap before it, the action and the
coming velocity: the optimal success probability and an optimal policy are functions of the
gap ``d`` alone, and the observed ``v_obs`` carries no information. Neither does the time
elapsed (there is no deadline: the step cap of 100 is never reached, since every step shortens
the gap by at least 0.1 m). The Bellman equation is

    V(d) = max_{s, T} [ P(d - s + L < v T < d) + E[ V(d - s - v T); v T < d - s ] ],

solved by the same exact piecewise-linear value iteration (:class:`fql.planners.dp._Backup`
with the displacement's bounds), over ``n_lengths`` evenly spaced lengths in [0.1, 0.5] m and
the given durations. With the single duration 1 s it is :func:`fql.planners.dp.solve_dp`, bit
for bit. Ties between actions go to the first in (length, duration) order.

The sweeps and the policy's decisions run compiled (:mod:`fql.planners.timed_dp_kernel`);
:meth:`TimedDPPolicy.q_values`, :meth:`TimedDPPolicy.action_for_numpy` and
:func:`solve_timed_dp_numpy` are the same backups on numpy arrays, the second engine the
compiled one is tested against (bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fql.model import checks
from fql.model.config import PAPER, STEP_MAX, STEP_MIN, FQLConfig, check_obstacle_size
from fql.model.env import DURATIONS, SUCCESS, check_duration_set
from fql.model.policy import run_policy
from fql.model.velocity import NoisyVelocity
from fql.planners.dp import TIE_TOL, _antiderivative, _Backup
from fql.planners.timed_dp_kernel import best_pairs, sweep


@dataclass
class TimedDPPolicy:
    """The solved planner: ``value (n_d,)`` on ``d_grid`` (m); ``lengths (n_s,)`` (m) and
    ``durations (n_T,)`` (s) searched; ``success_probability`` at the start gap; ``sweeps``."""

    size: float
    base: float
    amplitude: float
    d_grid: np.ndarray
    lengths: np.ndarray
    durations: np.ndarray
    value: np.ndarray
    success_probability: float
    sweeps: int

    def __post_init__(self) -> None:
        self._w = _antiderivative(self.value, float(self.d_grid[1] - self.d_grid[0]))

    def q_values(self, d_obs: np.ndarray) -> np.ndarray:
        """Success probability ``(m, n_s * n_T)`` of each (length, duration) pair at gaps
        ``d_obs`` (m); pair ``i_s * n_T + i_T`` (numpy)."""
        d = np.clip(np.asarray(d_obs, dtype=float).ravel(), 0.0, self.d_grid[-1])
        h = float(self.d_grid[1] - self.d_grid[0])
        return _pair_q(_backups(d, self.lengths, self.durations, self.size, self.base - self.amplitude,
                                self.base + self.amplitude, h, self.d_grid.size), self.value)

    def action_for(self, d_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Best length (m) and duration (s) at each gap (first of the near-ties; compiled)."""
        d = np.clip(np.asarray(d_obs, dtype=float).ravel(), 0.0, self.d_grid[-1])
        lo, hi = _bounds(self.durations, self.base - self.amplitude, self.base + self.amplitude)
        best = best_pairs(d, self.lengths, lo, hi, self.size, float(self.d_grid[1] - self.d_grid[0]),
                          self.value, self._w, TIE_TOL)
        n_t = self.durations.size
        return self.lengths[best // n_t], self.durations[best % n_t]

    def action_for_numpy(self, d_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`action_for` from :meth:`q_values` on numpy arrays (the second engine)."""
        q = self.q_values(d_obs)
        best = np.argmax(q >= q.max(axis=1, keepdims=True) - TIE_TOL, axis=1)
        n_t = self.durations.size
        return self.lengths[best // n_t], self.durations[best % n_t]

    def decide(self, d_obs: float, v_obs: float) -> tuple[float, float]:
        """Step length (m) and duration (s) at one state; ``v_obs`` carries no information."""
        s, t = self.action_for(np.array([float(d_obs)]))
        return float(s[0]), float(t[0])

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step lengths (m) and durations (s) at many states (as :meth:`decide`)."""
        return self.action_for(np.asarray(d_obs, dtype=float))


def _bounds(durations: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The displacement bounds ``lo T``, ``hi T`` (m) per duration, as :func:`_backups` forms them."""
    return np.array([lo * t for t in durations]), np.array([hi * t for t in durations])


def _backups(d, lengths, durations, size, lo, hi, h, n) -> list[_Backup]:
    return [_Backup(d, lengths, size, lo * t, hi * t, h, n) for t in durations]


def _pair_q(backups: list[_Backup], value: np.ndarray) -> np.ndarray:
    q = np.stack([b.q(value) for b in backups], axis=2)  # (m, n_s, n_T)
    return q.reshape(q.shape[0], -1)


def solve_timed_dp(size: float, base: float = 0.1, amplitude: float = 0.1, cfg: FQLConfig = PAPER,
                   n_d: int = 2001, n_lengths: int = 161, durations: tuple[float, ...] = DURATIONS,
                   max_sweeps: int = 500) -> TimedDPPolicy:
    """Value iteration for obstacle ``size`` (m) against ``v = base + U[-amplitude, amplitude]``
    (m/s) with ``n_d`` gap nodes over ``[0, cfg.initial_distance]``, ``n_lengths`` lengths over
    [0.1, 0.5] m and the candidate ``durations`` (s); to its fixed point (compiled sweeps)."""
    return _solve(size, base, amplitude, cfg, n_d, n_lengths, durations, max_sweeps, numpy=False)


def solve_timed_dp_numpy(size: float, base: float = 0.1, amplitude: float = 0.1,
                         cfg: FQLConfig = PAPER, n_d: int = 2001, n_lengths: int = 161,
                         durations: tuple[float, ...] = DURATIONS, max_sweeps: int = 500
                         ) -> TimedDPPolicy:
    """:func:`solve_timed_dp` with the sweeps on numpy arrays (the second engine)."""
    return _solve(size, base, amplitude, cfg, n_d, n_lengths, durations, max_sweeps, numpy=True)


def _solve(size, base, amplitude, cfg, n_d, n_lengths, durations, max_sweeps, numpy: bool
           ) -> TimedDPPolicy:
    size = check_obstacle_size(size, "size")
    NoisyVelocity(base, amplitude)
    durations = check_duration_set(durations)
    n_d = checks.integer(n_d, "n_d", low=3)
    n_lengths = checks.positive_int(n_lengths, "n_lengths")
    d = np.linspace(0.0, cfg.initial_distance, int(n_d))
    s = np.linspace(STEP_MIN, STEP_MAX, int(n_lengths)) if n_lengths > 1 else np.array([STEP_MAX])
    t = np.asarray(durations, dtype=float)
    h = float(d[1] - d[0])
    if numpy:
        backups = _backups(d, s, t, size, base - amplitude, base + amplitude, h, d.size)
    else:
        lo, hi = _bounds(t, base - amplitude, base + amplitude)
    v = np.zeros(d.size)
    for sweeps in range(1, max_sweeps + 1):  # noqa: B007
        if numpy:
            v_new = _pair_q(backups, v).max(axis=1)
        else:
            v_new = sweep(d, s, lo, hi, size, h, v, _antiderivative(v, h))
        change = float(np.max(np.abs(v_new - v)))
        v = v_new
        if change <= 0.0:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in max_sweeps={max_sweeps} sweeps")
    return TimedDPPolicy(size, float(base), float(amplitude), d, s, t, v, float(v[-1]), sweeps)


def simulate_timed_dp(policy: TimedDPPolicy, cfg: FQLConfig, uniforms: np.ndarray) -> np.ndarray:
    """Outcome codes of the DP policy on the random-velocity trials ``uniforms`` (one per row)."""
    out, _ = run_policy(lambda rows, d, v: policy.decide_batch(d, v), uniforms.shape[0], policy.size,
                        NoisyVelocity(policy.base, policy.amplitude), cfg, uniforms)
    return out


def timed_dp_check(policy: TimedDPPolicy, cfg: FQLConfig, uniforms: np.ndarray) -> dict:
    """The policy's success on fresh trials ``uniforms`` against its prediction (%, points)."""
    n = uniforms.shape[0]
    rate = float(np.mean(simulate_timed_dp(policy, cfg, uniforms) == SUCCESS))
    se = float(np.sqrt(max(rate * (1 - rate), 1.0 / n) / n))
    return {"L_obs (m)": policy.size, "durations": _durations_label(policy.durations),
            "predicted (%)": 100.0 * policy.success_probability, "trials": n,
            "simulated (%)": 100.0 * rate, "standard error (points)": 100.0 * se,
            "difference (standard errors)": (rate - policy.success_probability) / se}


def _durations_label(t: np.ndarray) -> str:
    return "{" + ", ".join(f"{x:g}" for x in t) + "} s"


__all__ = ["TimedDPPolicy", "simulate_timed_dp", "solve_timed_dp", "solve_timed_dp_numpy",
           "timed_dp_check"]
