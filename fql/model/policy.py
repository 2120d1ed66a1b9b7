"""Greedy (test-time) FQL policies: one decision, a batch of decisions, whole test episodes.

At test time there is no exploration: every firing rule takes its best action, the first best
(shortest step) on ties, and the step is eq. (3) over those.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fql.model.agent import rule_base_for
from fql.model.config import STEP_MAX, STEP_MIN, FQLConfig, check_obstacle_size
from fql.model.env import RUNNING, BatchStepOverEnv, check_step_lengths
from fql.model.kernels import fis_arrays, greedy_run, greedy_sweep
from fql.model.velocity import ConstantVelocity, NoisyVelocity, VelocityProcess


def greedy_table(q: np.ndarray, config: FQLConfig) -> np.ndarray:
    """Step length (m) of each rule's best action: ``q (..., rules, A) -> (..., rules)``."""
    q = np.asarray(q, dtype=float)
    if q.shape[-2:] != (config.n_rules, len(config.actions)):
        raise ValueError(f"q has shape {q.shape}: allowed (..., {config.n_rules}, "
                         f"{len(config.actions)}) for this configuration")
    return np.asarray(config.actions)[np.argmax(q, axis=-1)]


class GreedyPlanner:
    """A trained planner: maps ``(d_obs (m), v_obs (m/s))`` to a step length (m)."""

    def __init__(self, q: np.ndarray, config: FQLConfig) -> None:
        self.config = config
        self.table = greedy_table(q, config)
        self.rule_base = rule_base_for(config)
        self._rows = self.table.tolist()
        self._v = (config.v_range[0], (config.v_sets - 1) / (config.v_range[1] - config.v_range[0]),
                   config.v_sets)
        self._d = (config.d_range[0], (config.d_sets - 1) / (config.d_range[1] - config.d_range[0]),
                   config.d_sets)

    @staticmethod
    def _bracket(x: float, low: float, scale: float, n: int) -> tuple[int, float]:
        p = min(max((x - low) * scale, 0.0), n - 1.0)
        i = min(int(p), n - 2)
        return i, p - i

    def decide(self, d_obs: float, v_obs: float) -> float:
        """One greedy decision in plain Python (eqs. 2-3 over the four firing rules)."""
        iv, wv = self._bracket(v_obs, *self._v)
        jd, wd = self._bracket(d_obs, *self._d)
        t, n_d = self._rows, self._d[2]
        k = iv * n_d + jd
        return ((1.0 - wv) * ((1.0 - wd) * t[k] + wd * t[k + 1])
                + wv * ((1.0 - wd) * t[k + n_d] + wd * t[k + n_d + 1]))

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """Greedy decisions for arrays of states (same shape), vectorised."""
        rules, alpha = self.rule_base.fire_columns(np.ravel(v_obs), np.ravel(d_obs))
        return np.sum(alpha * self.table[rules], axis=0).reshape(np.shape(d_obs))


def run_policy(decide: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray], n: int,
               sizes: np.ndarray | float, velocity: VelocityProcess, config: FQLConfig,
               uniforms: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run one episode per row with any planner, vectorised over rows.

    ``decide(rows, d_obs, v_obs) -> step lengths (m)`` is called with the indices of the
    episodes still running and their observations. ``uniforms (n, max_steps + 1)`` feed the
    velocity process (column 0: the episode's base and the second before the first step;
    column k: step k); constant velocities need none. Returns the final outcome codes and the
    number of steps per episode.
    """
    if uniforms is None:
        uniforms = np.zeros((n, config.max_steps + 1))
    uniforms = np.asarray(uniforms, dtype=float)
    if uniforms.ndim != 2 or uniforms.shape[0] != n or uniforms.shape[1] < config.max_steps + 1:
        raise ValueError(f"uniforms has shape {uniforms.shape}: allowed (n={n}, >= max_steps + 1 = "
                         f"{config.max_steps + 1})")
    env = BatchStepOverEnv(n, sizes, velocity, config.initial_distance, config.max_steps,
                           config.v_obs_mode)
    env.reset_rows(np.arange(n), uniforms[:, 0], uniforms[:, 0])
    outcome = np.zeros(n, dtype=np.int64)
    n_steps = np.zeros(n, dtype=np.int64)
    live = np.arange(n)
    k = 0
    while live.size:
        k += 1
        y = check_step_lengths(decide(live, env.x_obs[live] - env.x_rob[live], env.v_obs[live]),
                               "decide(...)")
        _, out, trunc, _ = env.advance(y, uniforms[live, k], rows=live)
        n_steps[live] += 1
        done = (out != RUNNING) | trunc
        outcome[live[done]] = out[done]
        live = live[~done]
    return outcome, n_steps


def run_greedy(tables: np.ndarray, sizes: np.ndarray, velocity: VelocityProcess,
               config: FQLConfig, uniforms: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Greedy FQL tables ``(n, rules)`` of step lengths (m), one episode per row, compiled
    (:func:`fql.model.kernels.greedy_run`) for constant and redrawn velocities; the same
    outcomes and step counts as :func:`run_greedy_numpy`, which serves the other processes."""
    tables = np.asarray(tables, dtype=float)
    n = tables.shape[0]
    if not isinstance(velocity, (ConstantVelocity, NoisyVelocity)) or tables.ndim != 2 \
            or tables.shape[1] != config.n_rules:
        return run_greedy_numpy(tables, sizes, velocity, config, uniforms)
    u = np.zeros((n, config.max_steps + 1)) if uniforms is None else np.asarray(uniforms, dtype=float)
    if u.ndim != 2 or u.shape[0] != n or u.shape[1] < config.max_steps + 1:
        raise ValueError(f"uniforms has shape {u.shape}: allowed (n={n}, >= max_steps + 1 = "
                         f"{config.max_steps + 1})")
    sizes_a = np.broadcast_to(np.asarray(sizes, dtype=float), (n,)).copy()
    for s in np.unique(sizes_a):
        check_obstacle_size(float(s))
    constant = isinstance(velocity, ConstantVelocity)
    v_const = (np.broadcast_to(np.asarray(velocity.velocity, dtype=float), (n,)).copy()
               if constant else np.zeros(n))
    v_base, amp = (0.0, 0.0) if constant else (float(velocity.base), float(velocity.amplitude))
    fis, cv, cd = fis_arrays(rule_base_for(config))
    outcome, n_steps = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    bad = greedy_run(tables, sizes_a, np.ascontiguousarray(u[:, 0]), u, constant, v_const, v_base,
                     amp, fis, cv, cd, float(config.initial_distance), config.max_steps,
                     config.v_obs_mode == "current", outcome, n_steps)
    if bad >= 0:  # the message of the numpy runner's check
        run_greedy_numpy(tables[bad:bad + 1], sizes_a[bad:bad + 1], velocity if not constant else
                         ConstantVelocity(v_const[bad]), config, u[bad:bad + 1])
        raise ValueError(f"decide(...) of row {bad} is invalid: allowed [{STEP_MIN}, {STEP_MAX}] m")
    return outcome, n_steps


def run_greedy_numpy(tables: np.ndarray, sizes: np.ndarray, velocity: VelocityProcess,
                     config: FQLConfig, uniforms: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`run_policy` with greedy FQL tables ``(n, rules)`` of step lengths (m), one per row."""
    tables = np.asarray(tables, dtype=float)
    rb = rule_base_for(config)
    flat = tables.reshape(-1)
    offset = np.arange(tables.shape[0]) * tables.shape[1]

    def decide(rows: np.ndarray, d: np.ndarray, v: np.ndarray) -> np.ndarray:
        rules, alpha = rb.fire_columns(v, d)
        return np.sum(alpha * flat[offset[rows] + rules], axis=0)  # eq. (3), greedy

    return run_policy(decide, tables.shape[0], sizes, velocity, config, uniforms)


def evaluate_constant(tables: np.ndarray, sizes: np.ndarray, velocities: np.ndarray,
                      config: FQLConfig) -> np.ndarray:
    """Outcome codes ``(n, m)``: greedy table ``i`` with size ``sizes[i]`` (m) at each constant
    velocity (m/s)."""
    tables = np.asarray(tables, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    n, m = tables.shape[0], velocities.size
    sizes_a = np.broadcast_to(np.asarray(sizes, dtype=float), (n,)).copy()
    if tables.ndim == 2 and tables.shape[1] == config.n_rules and velocities.ndim == 1 \
            and np.all(np.isfinite(velocities)) and np.all(velocities >= 0):
        for s in np.unique(sizes_a):
            check_obstacle_size(float(s))
        outcome, n_steps = np.zeros((n, m), dtype=np.int64), np.zeros((n, m), dtype=np.int64)
        fis, cv, cd = fis_arrays(rule_base_for(config))
        bad = greedy_sweep(np.ascontiguousarray(tables), sizes_a, velocities, fis, cv, cd,
                           float(config.initial_distance), config.max_steps, outcome, n_steps)
        if bad < 0:
            return outcome
        # an invalid step: the compiled runner's error message
        run_greedy(tables[bad // m:bad // m + 1], sizes_a[bad // m:bad // m + 1],
                   ConstantVelocity(velocities[bad % m]), config)
    rows = np.repeat(np.arange(n), m)
    vel = np.tile(velocities, n)
    out, _ = run_greedy(tables[rows], np.asarray(sizes, dtype=float)[rows],
                        ConstantVelocity(vel), config)
    return out.reshape(n, m)
