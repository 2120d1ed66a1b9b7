"""Planners at test time: the one planner interface, the greedy FQL planner, and whole test
episodes for any planner.

Every planner (the greedy FQL planner here, :class:`fql.planners.tabular.TabularPlanner`,
:class:`fql.planners.search.SearchPlanner`, :class:`fql.planners.dp.DPPolicy`) follows
:class:`Planner`: ``decide(d_obs, v_obs) -> step length`` for one observation and
``decide_batch(d_obs, v_obs) -> step lengths`` for arrays of them. :func:`run_policy` runs any
planner on many episodes.

At test time there is no exploration: every firing rule takes its best action, the first best
(shortest step) on ties (docs/model.md §4.1; a random one with ``test_ties="random"``, §7.8),
and the step is eq. (3) over those.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from fql.model import checks
from fql.model.agent import rule_base_for, test_steps
from fql.model.compiled import fis_arrays, greedy_run, greedy_sweep, world_flags
from fql.model.config import FQLConfig, check_config, refuse_readings
from fql.model.env import (
    RUNNING,
    STEP_MAX,
    STEP_MIN,
    BatchStepOverEnv,
    check_obstacle_size,
    check_step_lengths,
)
from fql.model.velocity import ConstantVelocity, NoisyVelocity, VelocityProcess


@runtime_checkable
class Planner(Protocol):
    """A footstep planner: observations in, step lengths out.

    ``d_obs`` (m) is the gap between the front foot and the obstacle's near side, ``v_obs``
    (m/s) the observed velocity (docs/model.md §2); the answer is the next step length (m),
    in [0.1, 0.5]. Non-finite observations are refused with ``ValueError``.
    """

    def decide(self, d_obs: float, v_obs: float) -> float:
        """The step length (m) for one observation."""
        ...

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """Step lengths (m) for arrays of observations of the same shape (same shape out)."""
        ...


def check_observation(d_obs: float, v_obs: float) -> tuple[float, float]:
    """One observation as floats, or ``ValueError`` unless both are finite real numbers."""
    return checks.number(d_obs, "d_obs", unit="m"), checks.number(v_obs, "v_obs", unit="m/s")


def check_observations(d_obs: np.ndarray, v_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arrays of observations as float arrays, or ``ValueError`` unless both are real, finite
    and of the same shape."""
    d = checks.array(d_obs, "d_obs", unit="m")
    v = checks.array(v_obs, "v_obs", unit="m/s")
    if d.shape != v.shape:
        checks.fail("v_obs", checks.shaped(v), f"the shape of d_obs {d.shape}")
    return d, v


def check_q(q: np.ndarray, config: FQLConfig, leading: int | None = None, name: str = "q"
            ) -> np.ndarray:
    """q-tables as a float array, or ``ValueError`` unless every value is finite and the
    shape is ``(..., rules, actions)`` of ``config`` with ``leading`` axes before them
    (``None``: any number)."""
    q = np.asarray(q)
    tail = (config.n_rules, len(config.actions))
    lead = q.ndim - 2 if leading is None else leading
    shape = (None,) * max(lead, 0) + tail
    names = ("n", "n_seeds", "n_sizes")[:max(lead, 0)][::-1]
    what = ("shape (" + ", ".join([*names, *map(str, tail)]) + ")"
            + " (rules x actions of this configuration)")
    if q.dtype.kind not in "iuf" or q.ndim != len(shape) or q.shape[q.ndim - 2:] != tail:
        checks.fail(name, checks.shaped(q), what)
    return checks.array(q, name, what=what)


def at_least_shortest(y: np.ndarray, config: FQLConfig) -> np.ndarray:
    """Eq. (3)'s step ``y`` (m) as taken: with triangular end sets (``set_ends="triangles"``,
    docs/model.md §7.19) the strengths may sum to less than 1, and a step below ``STEP_MIN``
    is taken as ``STEP_MIN``; otherwise ``y`` itself."""
    return np.maximum(y, STEP_MIN) if config.set_ends == "triangles" else y


def greedy_table(q: np.ndarray, config: FQLConfig) -> np.ndarray:
    """Step length (m) of each rule's best action: ``q (..., rules, A) -> (..., rules)``."""
    return test_steps(check_q(q, check_config(config)), config)


class GreedyPlanner:
    """A trained FQL agent at test time (:class:`Planner`): ``q (rules, actions)`` of
    ``config``, every value finite (checked here, before any decision)."""

    def __init__(self, q: np.ndarray, config: FQLConfig) -> None:
        self.config = check_config(config)
        self.table = greedy_table(check_q(q, config, leading=0), config)
        self.rule_base = rule_base_for(config)
        self._rows = self.table.tolist()
        self._v = (config.v_range[0], (config.v_sets - 1) / (config.v_range[1] - config.v_range[0]),
                   config.v_sets)
        self._d = (config.d_range[0], (config.d_sets - 1) / (config.d_range[1] - config.d_range[0]),
                   config.d_sets)
        # decide() by the even-spacing formula, else through decide_batch
        self._plain = config.d_centres == "even" and config.set_ends == "shoulders"

    @staticmethod
    def _bracket(x: float, low: float, scale: float, n: int) -> tuple[int, float]:
        p = min(max((x - low) * scale, 0.0), n - 1.0)
        i = min(int(p), n - 2)
        return i, p - i

    def decide(self, d_obs: float, v_obs: float) -> float:
        """One greedy decision in plain Python (eqs. 2-3 over the four firing rules)."""
        d_obs, v_obs = check_observation(d_obs, v_obs)
        if not self._plain:
            return float(self.decide_batch(np.array([d_obs]), np.array([v_obs]))[0])
        iv, wv = self._bracket(v_obs, *self._v)
        jd, wd = self._bracket(d_obs, *self._d)
        t, n_d = self._rows, self._d[2]
        k = iv * n_d + jd
        return ((1.0 - wv) * ((1.0 - wd) * t[k] + wd * t[k + 1])
                + wv * ((1.0 - wd) * t[k + n_d] + wd * t[k + n_d + 1]))

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """Greedy decisions for arrays of states (same shape), vectorised."""
        d, v = check_observations(d_obs, v_obs)
        rules, alpha = self.rule_base.fire_columns(v.ravel(), d.ravel())
        y = np.sum(alpha * self.table[rules], axis=0)
        return at_least_shortest(y, self.config).reshape(d.shape)


def run_policy(planner: Planner, n: int, sizes: np.ndarray | float, velocity: VelocityProcess,
               config: FQLConfig, uniforms: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Run ``n`` episodes with one planner (:class:`Planner`), vectorised over episodes.

    ``planner.decide_batch`` is called with the observations of the episodes still running.
    ``uniforms`` as in :func:`run_episodes`. Returns the final outcome codes and the number of
    steps per episode.
    """
    if not isinstance(planner, Planner):
        checks.fail("planner", planner, "an object with decide(d_obs, v_obs) and "
                    "decide_batch(d_obs, v_obs) (fql.model.policy.Planner)")
    if not isinstance(planner, GreedyPlanner):  # the other planners read the default world
        refuse_readings(check_config(config), f"the planner {type(planner).__name__}")
    return run_episodes(lambda rows, d, v: planner.decide_batch(d, v), n, sizes, velocity,
                        config, uniforms)


def run_episodes(decide_rows: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray], n: int,
                 sizes: np.ndarray | float, velocity: VelocityProcess, config: FQLConfig,
                 uniforms: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run one episode per row, each row with its own policy, vectorised over rows (the engine
    of :func:`run_policy`, and of many trained agents tested side by side).

    ``decide_rows(rows, d_obs, v_obs) -> step lengths (m)`` is called with the indices of the
    episodes still running and their observations. ``uniforms (n, max_steps + 1)`` feed the
    velocity process (column 0: the episode's base and the second before the first step;
    column k: step k); constant velocities need none. Returns the final outcome codes and the
    number of steps per episode.
    """
    check_config(config)
    n = checks.positive_int(n, "n")
    if uniforms is None:
        uniforms = np.zeros((n, config.max_steps + 1))
    uniforms = np.asarray(uniforms, dtype=float)
    if uniforms.ndim != 2 or uniforms.shape[0] != n or uniforms.shape[1] < config.max_steps + 1:
        raise ValueError(f"uniforms has shape {uniforms.shape}: allowed (n={n}, >= max_steps + 1 = "
                         f"{config.max_steps + 1})")
    env = BatchStepOverEnv.for_config(config, n, sizes, velocity)
    env.reset_rows(np.arange(n), uniforms[:, 0], uniforms[:, 0])
    outcome = np.zeros(n, dtype=np.int64)
    n_steps = np.zeros(n, dtype=np.int64)
    live = np.arange(n)
    k = 0
    while live.size:
        k += 1
        y = check_step_lengths(decide_rows(live, env.d_obs(live), env.v_obs[live]),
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
    (:func:`fql.model.compiled.greedy_run`) for constant and redrawn velocities; the same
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
                     config.v_obs_mode == "current", outcome, n_steps, world_flags(config))
    if bad >= 0:  # the message of the numpy runner's check
        run_greedy_numpy(tables[bad:bad + 1], sizes_a[bad:bad + 1], velocity if not constant else
                         ConstantVelocity(v_const[bad]), config, u[bad:bad + 1])
        raise ValueError(f"decide(...) of row {bad} is invalid: allowed [{STEP_MIN}, {STEP_MAX}] m")
    return outcome, n_steps


def run_greedy_numpy(tables: np.ndarray, sizes: np.ndarray, velocity: VelocityProcess,
                     config: FQLConfig, uniforms: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`run_episodes` with greedy FQL tables ``(n, rules)`` of step lengths (m), one per row."""
    tables = np.asarray(tables, dtype=float)
    rb = rule_base_for(config)
    flat = tables.reshape(-1)
    offset = np.arange(tables.shape[0]) * tables.shape[1]

    def decide(rows: np.ndarray, d: np.ndarray, v: np.ndarray) -> np.ndarray:
        rules, alpha = rb.fire_columns(v, d)
        return at_least_shortest(np.sum(alpha * flat[offset[rows] + rules], axis=0), config)

    return run_episodes(decide, tables.shape[0], sizes, velocity, config, uniforms)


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
                           float(config.initial_distance), config.max_steps, outcome, n_steps,
                           world_flags(config))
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
