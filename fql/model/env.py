"""The sagittal-plane step-over world of SPEC sections 1 and 2 (metres, seconds).

``step_physics`` is the one place where the collision rules and the reward (eqs. 8-9) live;
:class:`StepOverEnv` (one episode, Gymnasium-style) and :class:`BatchStepOverEnv` (many
independent episodes on numpy arrays) both call it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.velocity import ConstantVelocity, UniformConstantVelocity, VelocityProcess

# The world's limits (docs/model.md §1), owned here; the configuration imports them.
DT = 1.0  # s, duration of one step (single support + instantaneous double support)
STEP_MIN = 0.1  # m, shortest step the robot can make
STEP_MAX = 0.5  # m, longest step
STEP_SLACK = 1e-12  # m, rounding of eq. (3) tolerated at both ends of the step range
MAX_OBSTACLE_SIZE = 0.4  # m, longest obstacle (the shortest is any length > 0)
INITIAL_DISTANCE = 2.5  # m, front foot to the near side at the start (docs/model.md §1.1)
MAX_STEPS = 100  # steps before truncation (never reached in the paper's settings, §1.5)
V_OBS_MODES = ("previous", "current")  # what v_obs measures (docs/model.md §2.2)

# outcome codes of a step
RUNNING, SUCCESS, CRASH_STANCE, CRASH_LANDING = 0, 1, 2, 3
OUTCOMES = ("running", "success", "crash_stance", "crash_landing")

# rewards (eqs. 8 and 9)
R_SUCCESS, R_CRASH = 2.0, -2.0
R_FAR, R_READY, R_CLOSE = 0.0, 1.0, -1.0
READY_HIGH, READY_LOW = 1.2, 1.1  # gap thresholds, in units of v*dt (eq. 8)


def shaping_reward(gap: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Eq. (8): reward of a step that leaves the robot before the obstacle.

    ``gap = x_obs' - x_rob'`` (m) after the step, ``v`` (m/s) the velocity during it:
    0 if ``gap >= 1.2 v dt``, +1 if ``1.1 v dt <= gap < 1.2 v dt``, -1 if ``gap < 1.1 v dt``.
    """
    gap = np.asarray(gap, dtype=float)
    vdt = np.asarray(v, dtype=float) * DT
    return np.where(gap >= READY_HIGH * vdt, R_FAR, np.where(gap >= READY_LOW * vdt, R_READY, R_CLOSE))


def step_physics(x_rob: np.ndarray, x_obs: np.ndarray, step_length: np.ndarray, v: np.ndarray,
                 obstacle_size: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance one step of ``DT`` seconds for arrays of episodes.

    Returns ``(x_rob', x_obs', reward, outcome)``. The rules, checked with the positions before
    and after the step (exact, since motion is linear and the obstacle flat):
    stance crash if ``x_obs' <= x_rob``; landing crash if ``x_obs' <= x_rob' <= x_obs' + L``;
    success if ``x_rob' > x_obs' + L``; otherwise eq. (8) on the gap ``x_obs' - x_rob'``.
    """
    x_rob_new = x_rob + step_length
    x_obs_new = x_obs - v * DT
    far_side = x_obs_new + obstacle_size
    stance = x_obs_new <= x_rob
    success = ~stance & (x_rob_new > far_side)
    landing = ~stance & ~success & (x_rob_new >= x_obs_new)
    outcome = np.where(stance, CRASH_STANCE,
                       np.where(success, SUCCESS, np.where(landing, CRASH_LANDING, RUNNING)))
    reward = np.where(success, R_SUCCESS, np.where(stance | landing, R_CRASH,
                                                   shaping_reward(x_obs_new - x_rob_new, v)))
    return x_rob_new, x_obs_new, reward, outcome


def check_step_lengths(step_length: Any, name: str = "step_length") -> np.ndarray:
    """``step_length`` as a float array, or ``ValueError`` naming ``name`` unless every value is
    a real number (no string, no complex number), finite and in [STEP_MIN, STEP_MAX] m
    (``STEP_SLACK`` m of slack for eq. 3's rounding)."""
    return checks.array(step_length, name, low=STEP_MIN, high=STEP_MAX, unit="m", slack=STEP_SLACK)


def check_obstacle_size(size: Any, name: str = "obstacle_size") -> float:
    """``size`` (m) as a float, or ``ValueError`` unless it is a finite number in (0, 0.4]."""
    return checks.number(size, name, 0.0, MAX_OBSTACLE_SIZE, low_open=True, unit="m")


def check_initial_distance(distance: Any, name: str = "initial_distance") -> float:
    """The start gap (m) as a float, or ``ValueError`` unless it is a finite number > 0."""
    return checks.number(distance, name, 0.0, low_open=True, unit="m")


class BatchStepOverEnv:
    """``n`` independent step-over episodes advanced together on numpy arrays.

    Same model as :class:`StepOverEnv`; ``obstacle_size`` may be one size or one per episode.
    ``reset``/``step`` draw from the environment's own generator. The trainer uses
    ``reset_rows``/``advance`` instead, with uniforms from each agent's own stream.

    ``v_obs_mode`` "previous" (SPEC 2): ``v_obs`` is the velocity of the second just past;
    "current" (a named variant): ``v_obs`` is the velocity during the coming step, drawn one
    step ahead (the reset's second uniform gives the first step's velocity, each step's uniform
    the next step's), so the draws are the same in number and order in both modes.
    """

    def __init__(self, n: int, obstacle_size: float | np.ndarray,
                 velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 v_obs_mode: str = "previous") -> None:
        self.v_obs_mode = checks.one_of(v_obs_mode, "v_obs_mode", V_OBS_MODES)
        n = checks.positive_int(n, "n")
        sizes = checks.array(obstacle_size, "obstacle_size", low=0.0, high=MAX_OBSTACLE_SIZE, unit="m")
        if sizes.ndim > 1 or sizes.ndim == 1 and sizes.size != n:
            checks.fail("obstacle_size", obstacle_size, f"one size, or one per episode ({n})")
        sizes = np.broadcast_to(sizes, (n,)).copy()
        for s in np.unique(sizes):
            check_obstacle_size(float(s))
        self.n = n
        self.obstacle_size = sizes
        self.velocity = velocity if velocity is not None else UniformConstantVelocity()
        self.initial_distance = check_initial_distance(initial_distance)
        self.max_steps = checks.positive_int(max_steps, "max_steps")
        self.x_rob = np.zeros(n)
        self.x_obs = np.full(n, self.initial_distance)
        self.base = np.zeros(n)
        self.v_obs = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.np_random = np.random.default_rng()

    def observation(self) -> np.ndarray:
        """``(n, 2)`` array of ``(d_obs, v_obs)``: gap to the near side (m), and the velocity
        of the second just past (m/s; of the coming step with ``v_obs_mode="current"``)."""
        return np.stack([self.x_obs - self.x_rob, self.v_obs], axis=1)

    def reset_rows(self, rows: np.ndarray, u_base: np.ndarray, u_pre: np.ndarray) -> None:
        """Start new episodes in ``rows`` (indices) from the given uniforms (one per row)."""
        base = self.velocity.episode_base(u_base, rows)
        self.base[rows] = base
        self.v_obs[rows] = self.velocity.step_velocity(base, u_pre)
        self.x_rob[rows] = 0.0
        self.x_obs[rows] = self.initial_distance
        self.steps[rows] = 0

    def advance(self, step_length: np.ndarray, u_step: np.ndarray, rows: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of every episode, or of ``rows`` only (indices; the others stay put).

        Returns ``(reward, outcome, truncated, v)`` for the rows stepped. No reset.
        """
        current = self.v_obs_mode == "current"
        if rows is None:
            drawn = self.velocity.step_velocity(self.base, u_step)
            v = self.v_obs.copy() if current else drawn
            self.x_rob, self.x_obs, reward, outcome = step_physics(
                self.x_rob, self.x_obs, step_length, v, self.obstacle_size)
            self.v_obs = drawn
            self.steps += 1
            steps = self.steps
        else:
            drawn = self.velocity.step_velocity(self.base[rows], u_step)
            v = self.v_obs[rows] if current else drawn
            self.x_rob[rows], self.x_obs[rows], reward, outcome = step_physics(
                self.x_rob[rows], self.x_obs[rows], step_length, v, self.obstacle_size[rows])
            self.v_obs[rows] = drawn
            self.steps[rows] += 1
            steps = self.steps[rows]
        truncated = (outcome == RUNNING) & (steps >= self.max_steps)
        return reward, outcome, truncated, v

    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        if seed is not None:
            self.np_random = np.random.default_rng(seed)
        self.reset_rows(np.arange(self.n), self.np_random.random(self.n),
                        self.np_random.random(self.n))
        return self.observation(), {}

    def step(self, step_length: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        s = np.broadcast_to(check_step_lengths(step_length), (self.n,))
        reward, outcome, truncated, v = self.advance(s, self.np_random.random(self.n))
        info = {"outcome": outcome, "v": v}
        return self.observation(), reward, outcome != RUNNING, truncated, info


class StepOverEnv:
    """One biped stepping over one flat obstacle that comes towards it (SPEC 1-2).

    ## Observation
    ``np.array([d_obs, v_obs])``: ``d_obs`` (m) the gap between the front foot and the
    obstacle's near side, ``v_obs`` (m/s) the distance the obstacle covered in the previous
    second.

    ## Action
    ``step_length`` (m), a real number in [0.1, 0.5]: the swing foot lands at
    ``x_rob + step_length`` after one second of single support.

    ## Reward
    +2 on success, -2 on either crash (eq. 9); otherwise eq. (8) on the gap after the step:
    0 (far), +1 (ready to step over), -1 (too close).

    ## Start
    Both feet at ``x = 0``, the near side at ``initial_distance`` (2.5 m). The velocity process
    draws the episode's base velocity and the velocity of the second before the first step,
    which is the first ``v_obs``.

    ## Episode end
    Terminated with ``info["outcome"]`` ``"success"`` (the swing foot lands beyond the far
    side), ``"crash_stance"`` (the obstacle reaches the stance foot) or ``"crash_landing"``
    (the swing foot lands on the obstacle). Truncated after ``max_steps`` steps.
    """

    def __init__(self, obstacle_size: float = 0.2, velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS) -> None:
        self._batch = BatchStepOverEnv(1, obstacle_size, velocity, initial_distance, max_steps)
        self.velocity = self._batch.velocity  # the process used when reset() gets no velocity
        self.obstacle_size = float(self._batch.obstacle_size[0])
        self._done = True

    @property
    def x_rob(self) -> float:
        return float(self._batch.x_rob[0])

    @property
    def x_obs(self) -> float:
        return float(self._batch.x_obs[0])

    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """Start an episode; ``options={"velocity": v}`` fixes a constant velocity (m/s) for this
        episode only (later resets without it use the environment's velocity process again)."""
        if options and "velocity" in options:
            self._batch.velocity = ConstantVelocity(float(options["velocity"]))
        else:
            self._batch.velocity = self.velocity
        obs, _ = self._batch.reset(seed=seed)
        self._done = False
        return obs[0], {"v_obs": float(obs[0, 1])}

    def step(self, step_length: float) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._done:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        s = float(check_step_lengths(step_length))
        obs, reward, term, trunc, info = self._batch.step(np.array([s]))
        self._done = bool(term[0] or trunc[0])
        out = {"outcome": OUTCOMES[int(info["outcome"][0])], "v": float(info["v"][0]),
               "x_rob": self.x_rob, "x_obs": self.x_obs}
        return obs[0], float(reward[0]), bool(term[0]), bool(trunc[0]), out


def simulate_sequence(step_lengths: Any, velocities: Any, obstacle_size: float,
                      initial_distance: float = INITIAL_DISTANCE) -> pd.DataFrame:
    """Replay a given sequence of steps; one row per step actually taken.

    ``velocities`` (m/s) is one constant or one value per step (the velocity during that
    step). Columns: ``step`` (1-based), ``v`` (m/s), ``step_length`` (m), ``d_before`` (gap
    before the step, m), ``x_rob``, ``x_obs``, ``d_obs`` (positions and gap after it, m),
    ``reward``, ``outcome``. Stops at the step that ends the episode. An empty sequence is
    refused (an episode has at least one step).
    """
    steps = np.atleast_1d(check_step_lengths(step_lengths, "step_lengths"))
    if steps.ndim != 1 or steps.size == 0:
        checks.fail("step_lengths", step_lengths, "a sequence of one or more step lengths (m)")
    size = check_obstacle_size(obstacle_size)
    vel = checks.array(velocities, "velocities", low=0.0, unit="m/s")
    vel = np.full(len(steps), float(vel)) if vel.ndim == 0 else vel
    initial_distance = check_initial_distance(initial_distance)
    if vel.shape != steps.shape:
        checks.fail("velocities", checks.shaped(vel), f"one velocity (m/s), or one per step "
                    f"(shape ({steps.size},))")
    rows = []
    x_rob, x_obs = 0.0, float(initial_distance)
    for k, (s, v) in enumerate(zip(steps, vel, strict=True), start=1):
        d_before = x_obs - x_rob
        x_rob, x_obs, r, o = (float(a) for a in step_physics(
            np.float64(x_rob), np.float64(x_obs), s, v, size))
        rows.append({"step": k, "v": float(v), "step_length": float(s), "d_before": d_before,
                     "x_rob": x_rob, "x_obs": x_obs, "d_obs": x_obs - x_rob, "reward": r,
                     "outcome": OUTCOMES[int(o)]})
        if o != RUNNING:
            break
    return pd.DataFrame(rows)
