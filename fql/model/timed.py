"""The step-over world with a duration for every step (docs/model.md §9; metres, seconds).

Each step has a length ``s`` in [0.1, 0.5] m and a duration ``T`` in [0.6, 1.4] s. During a
step the obstacle moves ``v T`` towards the robot, ``v`` (m/s) the velocity during that step
(constant, or drawn at the start of the step by the random-velocity process, constant during
it). ``v_obs`` is the obstacle's displacement during the previous step divided by that step's
duration, i.e. the previous step's velocity. The collision rules are those of
:func:`fql.model.env.step_physics`, on the positions before and after the step (still exact:
within a step both motions are linear). Eq. (8)'s band is ``1.2 / 1.1 v * 1 s``
(``band="nominal"``, the paper's nominal step) or ``1.2 / 1.1 v T`` (``band="step"``, the
duration of the step just taken). With every ``T = 1`` s this is the world of
:mod:`fql.model.env`, bit for bit (``v * 1.0 == v`` in floating point).

- :func:`timed_physics`: one step of many episodes (the one place of the rules with durations);
- :class:`BatchTimedEnv`: many independent episodes on numpy arrays, Gymnasium-like;
- :func:`run_timed_policy`: one episode per row with any planner returning ``(s, T)``;
- :func:`simulate_timed_sequence`: replay a given sequence of ``(s, T)``, with landing times.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.config import FQLConfig, check_obstacle_size, refuse_readings
from fql.model.env import (
    BAND_UNITS,
    DURATIONS,
    INITIAL_DISTANCE,
    MAX_STEPS,
    OUTCOMES,
    RUNNING,
    T_MAX,
    T_MIN,
    BatchStepOverEnv,
    check_duration_set,
    check_durations,
    check_step_lengths,
    step_physics,
)
from fql.model.velocity import VelocityProcess

BANDS = BAND_UNITS  # eq. (8)'s band in units of v * 1 s, or of v * T


def check_band(band: str) -> str:
    return checks.one_of(band, "band", BANDS)


def timed_physics(x_rob: np.ndarray, x_obs: np.ndarray, step_length: np.ndarray,
                  duration: np.ndarray, v: np.ndarray, obstacle_size: np.ndarray,
                  band: str = "nominal") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`fql.model.env.step_physics` of steps lasting ``duration`` (s), the band of eq. (8)
    in units of ``v * 1 s`` (``band="nominal"``) or ``v T`` (``band="step"``)."""
    return step_physics(x_rob, x_obs, step_length, v, obstacle_size, duration=duration,
                        band_unit=check_band(band))


class BatchTimedEnv(BatchStepOverEnv):
    """``n`` independent step-over episodes with step durations, on numpy arrays: the episodes
    of :class:`fql.model.env.BatchStepOverEnv` (same construction, reset and observation) with
    a duration for every step.

    ## Observation
    ``(n, 2)`` array of ``(d_obs, v_obs)``: the gap (m) between the front foot and the near
    side, and the obstacle's displacement during the previous step divided by its duration
    (m/s; before the first step, the velocity of the second before it).

    ## Action
    ``(step_length, duration)``: arrays of lengths in [0.1, 0.5] m and durations in
    [0.6, 1.4] s, one per episode.

    ## Reward, start, episode end
    As :class:`fql.model.env.StepOverEnv` (eqs. 8-9, band per ``band``); ``time`` (s) is
    the time elapsed in each episode (the sum of its steps' durations). Truncated after
    ``max_steps`` steps.

    ``reset_rows``/``advance`` take uniforms from the caller (one stream per agent in the
    trainers); ``reset``/``step`` draw from the environment's own generator.
    """

    def __init__(self, n: int, obstacle_size: float | np.ndarray,
                 velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 band: str = "nominal") -> None:
        self.band = check_band(band)
        super().__init__(n, obstacle_size, velocity, initial_distance, max_steps)
        self.time = np.zeros(self.n)

    def reset_rows(self, rows: np.ndarray, u_base: np.ndarray, u_pre: np.ndarray) -> None:
        """Start new episodes in ``rows`` (indices) from the given uniforms (one per row)."""
        super().reset_rows(rows, u_base, u_pre)
        self.time[rows] = 0.0

    def advance(self, step_length: np.ndarray, duration: np.ndarray, u_step: np.ndarray,
                rows: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of every episode, or of ``rows`` only; the velocity during it is drawn
        from ``u_step`` at its start. Returns ``(reward, outcome, truncated, v)``. No reset.
        ``v_obs`` becomes ``v`` (the displacement ``v T`` over the duration ``T``)."""
        if rows is None:
            v = self.velocity.step_velocity(self.base, u_step)
            self.x_rob, self.x_obs, reward, outcome = timed_physics(
                self.x_rob, self.x_obs, step_length, duration, v, self.obstacle_size, self.band)
            self.v_obs = v
            self.time += duration
            self.steps += 1
            steps = self.steps
        else:
            v = self.velocity.step_velocity(self.base[rows], u_step)
            self.x_rob[rows], self.x_obs[rows], reward, outcome = timed_physics(
                self.x_rob[rows], self.x_obs[rows], step_length, duration, v,
                self.obstacle_size[rows], self.band)
            self.v_obs[rows] = v
            self.time[rows] += duration
            self.steps[rows] += 1
            steps = self.steps[rows]
        truncated = (outcome == RUNNING) & (steps >= self.max_steps)
        return reward, outcome, truncated, v

    def step(self, action: tuple[np.ndarray, np.ndarray]
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        s = np.broadcast_to(check_step_lengths(action[0]), (self.n,))
        t = np.broadcast_to(check_durations(action[1]), (self.n,))
        reward, outcome, truncated, v = self.advance(s, t, self.np_random.random(self.n))
        info = {"outcome": outcome, "v": v, "time": self.time.copy()}
        return self.observation(), reward, outcome != RUNNING, truncated, info


TimedDecide = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def run_timed_policy(decide: TimedDecide, n: int, sizes: np.ndarray | float,
                     velocity: VelocityProcess, config: FQLConfig,
                     uniforms: np.ndarray | None = None, band: str = "nominal"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One episode per row with any planner ``decide(rows, d_obs, v_obs) -> (s, T)`` (m, s).

    Same protocol as :func:`fql.model.policy.run_policy` (``uniforms (n, max_steps + 1)``:
    column 0 the episode's base and the second before the first step, column ``k`` step ``k``).
    Returns the outcome codes, the steps taken and the episode's time (s) per row.
    """
    if uniforms is None:
        uniforms = np.zeros((n, config.max_steps + 1))
    uniforms = np.asarray(uniforms, dtype=float)
    if uniforms.ndim != 2 or uniforms.shape[0] != n or uniforms.shape[1] < config.max_steps + 1:
        raise ValueError(f"uniforms has shape {uniforms.shape}: allowed (n={n}, >= max_steps + 1 = "
                         f"{config.max_steps + 1})")
    refuse_readings(config, "durations")
    env = BatchTimedEnv(n, sizes, velocity, config.initial_distance, config.max_steps, band)
    env.reset_rows(np.arange(n), uniforms[:, 0], uniforms[:, 0])
    outcome = np.zeros(n, dtype=np.int64)
    n_steps = np.zeros(n, dtype=np.int64)
    live = np.arange(n)
    k = 0
    while live.size:
        k += 1
        s, t = decide(live, env.x_obs[live] - env.x_rob[live], env.v_obs[live])
        s = check_step_lengths(s, "decide(...) step length")
        t = check_durations(t, "decide(...) duration")
        _, out, trunc, _ = env.advance(s, t, uniforms[live, k], rows=live)
        n_steps[live] += 1
        done = (out != RUNNING) | trunc
        outcome[live[done]] = out[done]
        live = live[~done]
    return outcome, n_steps, env.time


def simulate_timed_sequence(step_lengths: Any, durations: Any, velocities: Any,
                            obstacle_size: float, initial_distance: float = INITIAL_DISTANCE,
                            band: str = "nominal") -> pd.DataFrame:
    """Replay a sequence of steps ``(s_k, T_k)``; one row per step actually taken.

    ``velocities`` (m/s): one constant or one value per step. Columns: ``step``, ``v`` (m/s),
    ``step_length`` (m), ``duration`` (s), ``t_start``/``t_end`` (s: lift-off and landing of
    the swing foot), ``d_before`` (m), ``x_rob``, ``x_obs``, ``d_obs`` (m, after the step),
    ``reward``, ``outcome``. Stops at the step that ends the episode.
    """
    steps = check_step_lengths(np.atleast_1d(step_lengths), "step_lengths")
    times = check_durations(np.broadcast_to(np.asarray(durations, dtype=float), steps.shape),
                            "durations")
    size = check_obstacle_size(obstacle_size)
    vel = np.asarray(velocities, dtype=float)
    vel = np.full(len(steps), float(vel)) if vel.ndim == 0 else vel
    if vel.shape != steps.shape:
        raise ValueError(f"velocities has {vel.size} values: allowed one, or one per step "
                         f"({steps.size})")
    if not np.all(np.isfinite(vel)) or np.any(vel < 0):
        raise ValueError(f"velocities={vel.tolist()} is invalid: allowed values >= 0 m/s")
    if not initial_distance > 0:
        raise ValueError(f"initial_distance={initial_distance!r} is invalid: allowed > 0 m")
    rows = []
    x_rob, x_obs, t = 0.0, float(initial_distance), 0.0
    for k, (s, dur, v) in enumerate(zip(steps, times, vel, strict=True), start=1):
        d_before = x_obs - x_rob
        x_rob, x_obs, r, o = (float(a) for a in timed_physics(
            np.float64(x_rob), np.float64(x_obs), s, dur, v, size, band))
        rows.append({"step": k, "v": float(v), "step_length": float(s), "duration": float(dur),
                     "t_start": t, "t_end": t + float(dur), "d_before": d_before, "x_rob": x_rob,
                     "x_obs": x_obs, "d_obs": x_obs - x_rob, "reward": r,
                     "outcome": OUTCOMES[int(o)]})
        t += float(dur)
        if o != RUNNING:
            break
    return pd.DataFrame(rows)


__all__ = ["BANDS", "DURATIONS", "T_MAX", "T_MIN", "BatchTimedEnv", "check_band",
           "check_duration_set", "check_durations", "run_timed_policy", "simulate_timed_sequence",
           "timed_physics"]
