"""The sagittal-plane step-over world of docs/model.md §1-2 (metres, seconds).

``step_physics`` is the one place where the collision rules and the reward (eqs. 8-9) live;
:class:`StepOverEnv` (one episode, a ``gymnasium.Env``) and :class:`BatchStepOverEnv` (many
independent episodes on numpy arrays) both call it.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.velocity import (
    ConstantVelocity,
    NoisyUniformVelocity,
    NoisyVelocity,
    UniformConstantVelocity,
    UniformStepVelocity,
    VelocityProcess,
)

# The world's limits (docs/model.md §1), owned here; the configuration imports them.
DT = 1.0  # s, duration of one step (single support + instantaneous double support)
STEP_MIN = 0.1  # m, shortest step the robot can make
STEP_MAX = 0.5  # m, longest step
STEP_SLACK = 1e-12  # m, rounding of eq. (3) tolerated at both ends of the step range
MAX_OBSTACLE_SIZE = 0.4  # m, longest obstacle (the shortest is any length > 0)
MAX_VELOCITY = 0.4  # m/s, top of the paper's obstacle velocity range [0, 0.4] (docs/model.md §1.1)
INITIAL_DISTANCE = 2.5  # m, front foot to the near side at the start (docs/model.md §1.1)
MAX_STEPS = 100  # steps before truncation (never reached in the paper's settings, §1.5)
V_OBS_MODES = ("previous", "current", "gap")  # what v_obs measures (docs/model.md §2.2, §7.5)
V_OBS_STARTS = ("moving", "zero")  # v_obs before the first step (docs/model.md §2.3, §7.5)
D_OBS_SIDES = ("near", "far")  # where d_obs is measured to (docs/model.md §2.1, §7.17)
BAND_ATS = ("after", "before")  # the gap eq. (8) is evaluated on (docs/model.md §1.4, §7.18)
TRAIN_VELOCITIES = ("episode", "step")  # when the training velocity is drawn (§7.12)
# The step-duration axis (docs/model.md §9): every step may last T instead of DT.
T_MIN, T_MAX = 0.6, 1.4  # s, shortest and longest step duration
DURATIONS = (0.6, 0.8, 1.0, 1.2, 1.4)  # s, the candidate durations of the duration-choosing planners
BAND_UNITS = ("nominal", "step")  # eq. (8)'s band in units of v * DT, or of v * T (§9.3)
DURATION_SLACK = 1e-12  # s, rounding of eq. (3) for the duration tolerated at both ends

# outcome codes of a step
RUNNING, SUCCESS, CRASH_STANCE, CRASH_LANDING = 0, 1, 2, 3
OUTCOMES = ("running", "success", "crash_stance", "crash_landing")

# rewards (eqs. 8 and 9)
R_SUCCESS, R_CRASH = 2.0, -2.0
R_FAR, R_READY, R_CLOSE = 0.0, 1.0, -1.0
READY_HIGH, READY_LOW = 1.2, 1.1  # gap thresholds, in units of v*dt (eq. 8)


def shaping_reward(gap: np.ndarray, v: np.ndarray, dt: Any = DT) -> np.ndarray:
    """Eq. (8): reward of a step that leaves the robot before the obstacle.

    ``gap = x_obs' - x_rob'`` (m) after the step, ``v`` (m/s) the velocity during it, ``dt``
    (s) the band's unit of time (the paper's ``DT``, or the step's duration, docs/model.md
    §9.3): 0 if ``gap >= 1.2 v dt``, +1 if ``1.1 v dt <= gap < 1.2 v dt``, -1 if
    ``gap < 1.1 v dt``.
    """
    gap = np.asarray(gap, dtype=float)
    vdt = np.asarray(v, dtype=float) * dt
    return np.where(gap >= READY_HIGH * vdt, R_FAR, np.where(gap >= READY_LOW * vdt, R_READY, R_CLOSE))


def step_physics(x_rob: np.ndarray, x_obs: np.ndarray, step_length: np.ndarray, v: np.ndarray,
                 obstacle_size: np.ndarray, band_at: str = "after", duration: Any = DT,
                 band_unit: str = "nominal"
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance one step of ``duration`` seconds (``DT``, or per episode) for arrays of episodes.

    Returns ``(x_rob', x_obs', reward, outcome)`` with ``x_obs' = x_obs - v T``. The rules,
    checked with the positions before and after the step (exact, since both motions are linear
    within a step and the obstacle is flat): stance crash if ``x_obs' <= x_rob``; landing crash
    if ``x_obs' <= x_rob' <= x_obs' + L``; success if ``x_rob' > x_obs' + L``; otherwise eq. (8)
    on the gap ``x_obs' - x_rob'`` after the step, or (``band_at="before"``, docs/model.md
    §7.18) on the gap ``x_obs - x_rob`` before it, the band in units of ``v * DT``
    (``band_unit="nominal"``) or of ``v T`` (``band_unit="step"``, docs/model.md §9.3). With
    ``duration = DT`` the two units are the same number (``v * 1.0 == v``).
    """
    x_rob_new = x_rob + step_length
    x_obs_new = x_obs - v * duration
    far_side = x_obs_new + obstacle_size
    stance = x_obs_new <= x_rob
    success = ~stance & (x_rob_new > far_side)
    landing = ~stance & ~success & (x_rob_new >= x_obs_new)
    outcome = np.where(stance, CRASH_STANCE,
                       np.where(success, SUCCESS, np.where(landing, CRASH_LANDING, RUNNING)))
    band_gap = x_obs - x_rob if band_at == "before" else x_obs_new - x_rob_new
    band_dt = DT if checks.one_of(band_unit, "band_unit", BAND_UNITS) == "nominal" else duration
    reward = np.where(success, R_SUCCESS, np.where(stance | landing, R_CRASH,
                                                   shaping_reward(band_gap, v, band_dt)))
    return x_rob_new, x_obs_new, reward, outcome


def observed_gap(x_rob: Any, x_obs: Any, obstacle_size: Any, d_obs_side: str = "near") -> Any:
    """The observed ``d_obs`` (m) (docs/model.md §2.1): ``x_obs - x_rob`` to the near side, or
    ``(x_obs + L_obs) - x_rob`` to the far side (``d_obs_side="far"``)."""
    if d_obs_side == "far":
        return (x_obs + obstacle_size) - x_rob
    return x_obs - x_rob


def check_step_lengths(step_length: Any, name: str = "step_length") -> np.ndarray:
    """``step_length`` as a float array, or ``ValueError`` naming ``name`` unless every value is
    a real number (no string, no complex number), finite and in [STEP_MIN, STEP_MAX] m
    (``STEP_SLACK`` m of slack for eq. 3's rounding)."""
    return checks.array(step_length, name, low=STEP_MIN, high=STEP_MAX, unit="m", slack=STEP_SLACK)


def check_durations(duration: Any, name: str = "duration") -> np.ndarray:
    """``duration`` as a float array, or ``ValueError`` naming ``name`` unless every value is a
    real number, finite and in [T_MIN, T_MAX] s (``DURATION_SLACK`` s of slack for eq. 3's
    rounding)."""
    return checks.array(duration, name, low=T_MIN, high=T_MAX, unit="s", slack=DURATION_SLACK)


def check_duration_set(durations: Any, name: str = "durations") -> tuple[float, ...]:
    """A non-empty, strictly increasing tuple of candidate durations in [T_MIN, T_MAX] s."""
    allowed = f"one or more increasing durations in [{T_MIN:g}, {T_MAX:g}] s"
    try:
        t = checks.numbers(durations, name, T_MIN, T_MAX, unit="s")
    except ValueError:
        checks.fail(name, durations, allowed)
    if any(b <= a for a, b in zip(t[:-1], t[1:], strict=True)):
        checks.fail(name, durations, allowed)
    return t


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

    ``v_obs_mode`` "previous" (docs/model.md §2.2): ``v_obs`` is the velocity of the second just past;
    "current" (a named variant): ``v_obs`` is the velocity during the coming step, drawn one
    step ahead (the reset's second uniform gives the first step's velocity, each step's uniform
    the next step's), so the draws are the same in number and order in both modes.

    "gap" (a named reading, docs/model.md §7.5): after every step ``v_obs`` is the change of the
    observed ``d_obs`` over it divided by ``DT`` (the robot's step included), and before the
    first step the velocity of the second before it (the robot standing).

    ``v_obs_start`` "moving" (docs/model.md §2.3): the reset's second uniform gives the velocity
    of the second before the first step, the first ``v_obs``; "zero": ``v_obs = 0`` before the
    first step (the uniform is still consumed). ``d_obs_side`` "near" (docs/model.md §2.1):
    ``d_obs = x_obs - x_rob``; "far": ``d_obs = (x_obs + L_obs) - x_rob``, to the far side.
    ``band_at`` "after" or "before": the gap eq. (8) is evaluated on (:func:`step_physics`).
    """

    def __init__(self, n: int, obstacle_size: float | np.ndarray,
                 velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 v_obs_mode: str = "previous", v_obs_start: str = "moving",
                 d_obs_side: str = "near", band_at: str = "after") -> None:
        self.v_obs_mode = checks.one_of(v_obs_mode, "v_obs_mode", V_OBS_MODES)
        self.v_obs_start = checks.one_of(v_obs_start, "v_obs_start", V_OBS_STARTS)
        self.d_obs_side = checks.one_of(d_obs_side, "d_obs_side", D_OBS_SIDES)
        self.band_at = checks.one_of(band_at, "band_at", BAND_ATS)
        n = checks.positive_int(n, "n")
        sizes = checks.array(obstacle_size, "obstacle_size", low=0.0, high=MAX_OBSTACLE_SIZE,
                             low_open=True, unit="m")  # (0, 0.4], as check_obstacle_size says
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

    @classmethod
    def for_config(cls, config: Any, n: int, obstacle_size: float | np.ndarray,
                   velocity: VelocityProcess | None) -> BatchStepOverEnv:
        """The world of a learner configuration (``FQLConfig``: its start, cap and rule
        switches) with ``n`` episodes of ``obstacle_size`` (m) and ``velocity``."""
        return cls(n, obstacle_size, velocity, config.initial_distance, config.max_steps,
                   config.v_obs_mode, config.v_obs_start, config.d_obs_side, config.band_at)

    def observation(self) -> np.ndarray:
        """``(n, 2)`` array of ``(d_obs, v_obs)``: gap to the near side (m), and the velocity
        of the second just past (m/s; of the coming step with ``v_obs_mode="current"``)."""
        return np.stack([self.d_obs(), self.v_obs], axis=1)

    def d_obs(self, rows: np.ndarray | None = None) -> np.ndarray:
        """The observed ``d_obs`` (m) of every episode, or of ``rows``: the gap from the front
        foot to the near side, or to the far side with ``d_obs_side="far"``."""
        x_rob, x_obs = (self.x_rob, self.x_obs) if rows is None else (self.x_rob[rows],
                                                                      self.x_obs[rows])
        size = self.obstacle_size if rows is None else self.obstacle_size[rows]
        return observed_gap(x_rob, x_obs, size, self.d_obs_side)

    def reset_rows(self, rows: np.ndarray, u_base: np.ndarray, u_pre: np.ndarray) -> None:
        """Start new episodes in ``rows`` (indices) from the given uniforms (one per row)."""
        base = self.velocity.episode_base(u_base, rows)
        self.base[rows] = base
        self.v_obs[rows] = 0.0 if self.v_obs_start == "zero" else \
            self.velocity.step_velocity(base, u_pre)
        self.x_rob[rows] = 0.0
        self.x_obs[rows] = self.initial_distance
        self.steps[rows] = 0

    def advance(self, step_length: np.ndarray, u_step: np.ndarray, rows: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of every episode, or of ``rows`` only (indices; the others stay put).

        Returns ``(reward, outcome, truncated, v)`` for the rows stepped. No reset.
        """
        current = self.v_obs_mode == "current"
        gap = self.v_obs_mode == "gap"
        d_before = self.d_obs(rows) if gap else None
        if rows is None:
            drawn = self.velocity.step_velocity(self.base, u_step)
            v = self.v_obs.copy() if current else drawn
            self.x_rob, self.x_obs, reward, outcome = step_physics(
                self.x_rob, self.x_obs, step_length, v, self.obstacle_size, self.band_at)
            self.v_obs = (d_before - self.d_obs()) / DT if gap else drawn
            self.steps += 1
            steps = self.steps
        else:
            drawn = self.velocity.step_velocity(self.base[rows], u_step)
            v = self.v_obs[rows] if current else drawn
            self.x_rob[rows], self.x_obs[rows], reward, outcome = step_physics(
                self.x_rob[rows], self.x_obs[rows], step_length, v, self.obstacle_size[rows],
                self.band_at)
            self.v_obs[rows] = (d_before - self.d_obs(rows)) / DT if gap else drawn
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


def velocity_bound(velocity: VelocityProcess) -> float:
    """The highest velocity (m/s) ``velocity`` can produce: the top of its range."""
    if isinstance(velocity, ConstantVelocity):
        return float(np.max(velocity.velocity))
    if isinstance(velocity, NoisyVelocity):
        return float(velocity.base + velocity.amplitude)
    if isinstance(velocity, NoisyUniformVelocity):
        return float(velocity.high + velocity.amplitude)
    if isinstance(velocity, UniformStepVelocity):
        return float(velocity.high)
    return float(velocity.high)


class StepOverEnv(gymnasium.Env):
    """One biped stepping over one flat obstacle that comes towards it (docs/model.md §1-2).

    A ``gymnasium.Env``, registered as ``"fql/StepOver-v0"`` when :mod:`fql` is imported:
    ``gymnasium.make("fql/StepOver-v0", obstacle_size=0.2)``.

    ## Observation
    ``np.array([d_obs, v_obs])`` (float64): ``d_obs`` (m) the gap between the front foot and the
    obstacle's near side, ``v_obs`` (m/s) the distance the obstacle covered in the previous
    second. ``observation_space`` is ``Box([-(v_max dt + 0.5), 0], [initial_distance,
    v_max])``: the gap only shrinks, and is negative only after the step that ends the episode
    (by at most one second of obstacle motion and one longest step).

    ## Action
    ``step_length`` (m), a real number in [0.1, 0.5]: the swing foot lands at
    ``x_rob + step_length`` after one second of single support. ``action_space`` is
    ``Box(0.1, 0.5, (1,), float64)``; a plain float is accepted too.

    ## Reward
    +2 on success, -2 on either crash (eq. 9); otherwise eq. (8) on the gap after the step:
    0 (far), +1 (ready to step over), -1 (too close).

    ## Start
    Both feet at ``x = 0``, the near side at ``initial_distance`` (2.5 m). The velocity process
    draws the episode's base velocity and the velocity of the second before the first step,
    which is the first ``v_obs``. ``reset(seed=s)`` seeds the environment's generator (the
    only source of randomness); ``options={"velocity": v}`` fixes a constant velocity (m/s,
    in [0, v_max]) and ``options={"obstacle_size": L}`` an obstacle size (m, in (0, 0.4]),
    for that episode only.

    ## Episode end
    Terminated with ``info["outcome"]`` ``"success"`` (the swing foot lands beyond the far
    side), ``"crash_stance"`` (the obstacle reaches the stance foot) or ``"crash_landing"``
    (the swing foot lands on the obstacle). Truncated after ``max_steps`` steps.

    ## Arguments
    ``obstacle_size`` (m, (0, 0.4]), ``velocity`` (a process of :mod:`fql.model.velocity`;
    default U[0, 0.4] m/s per episode), ``initial_distance`` (m, > 0), ``max_steps`` (>= 1),
    ``v_obs_mode`` ("previous" or "current", as :class:`BatchStepOverEnv`), ``v_max`` (m/s, the
    observation space's top velocity; default the process's top and at least 0.4),
    ``render_mode`` (None or "ansi": ``render()`` returns one line of text).
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 1}  # one step per second (DT)

    def __init__(self, obstacle_size: float = 0.2, velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 v_obs_mode: str = "previous", v_max: float | None = None,
                 render_mode: str | None = None) -> None:
        self._batch = BatchStepOverEnv(1, obstacle_size, velocity, initial_distance, max_steps,
                                       v_obs_mode)
        self.velocity = self._batch.velocity  # the process used when reset() gets no velocity
        self.obstacle_size = float(self._batch.obstacle_size[0])
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r} is invalid: allowed None or "
                             f"one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        top = max(velocity_bound(self.velocity), MAX_VELOCITY)
        if v_max is None:
            v_max = top
        elif not (np.isfinite(v_max) and v_max >= velocity_bound(self.velocity) and v_max > 0):
            raise ValueError(f"v_max={v_max!r} is invalid: allowed a finite velocity > 0 m/s and "
                             f">= the velocity process's top {velocity_bound(self.velocity)} m/s")
        self.v_max = float(v_max)
        d_low = -(self.v_max * DT + STEP_MAX) - 1e-9  # 1e-9 m of slack for rounding
        self.observation_space = gymnasium.spaces.Box(
            low=np.array([d_low, 0.0]), high=np.array([self._batch.initial_distance, self.v_max]),
            dtype=np.float64)
        self.action_space = gymnasium.spaces.Box(STEP_MIN, STEP_MAX, (1,), np.float64)
        self._done = True

    @property
    def x_rob(self) -> float:
        return float(self._batch.x_rob[0])

    @property
    def x_obs(self) -> float:
        return float(self._batch.x_obs[0])

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """Start an episode; ``options`` (``"velocity"`` m/s, ``"obstacle_size"`` m) apply to this
        episode only (later resets without them use the constructor's values again)."""
        options = dict(options or {})
        unknown = sorted(set(options) - {"velocity", "obstacle_size"})
        if unknown:
            raise ValueError(f"options={unknown} is invalid: allowed keys 'velocity', "
                             "'obstacle_size'")
        velocity = self.velocity
        if "velocity" in options:
            v = float(options["velocity"])
            if not 0.0 <= v <= self.v_max:
                raise ValueError(f"options['velocity']={v!r} is invalid: allowed [0, "
                                 f"{self.v_max}] m/s (v_max)")
            velocity = ConstantVelocity(v)
        size = check_obstacle_size(float(options.get("obstacle_size", self.obstacle_size)),
                                   "options['obstacle_size']")
        super().reset(seed=int(seed) if isinstance(seed, np.integer) else seed)
        self._batch.velocity = velocity
        self._batch.obstacle_size[:] = size
        self._batch.np_random = self.np_random  # one generator: the one gymnasium seeds
        obs, _ = self._batch.reset()
        self._done = False
        return obs[0].copy(), {"v_obs": float(obs[0, 1])}

    def step(self, step_length: float | np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._done:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        a = np.asarray(check_step_lengths(step_length))
        if a.shape not in ((), (1,)):  # (1, 1) too: the action space's shape is (1,)
            checks.fail("step_length", checks.shaped(a), "a number or an array of shape (1,)")
        s = float(a.reshape(-1)[0])
        obs, reward, term, trunc, info = self._batch.step(np.array([s]))
        self._done = bool(term[0] or trunc[0])
        out = {"outcome": OUTCOMES[int(info["outcome"][0])], "v": float(info["v"][0]),
               "x_rob": self.x_rob, "x_obs": self.x_obs}
        return obs[0].copy(), float(reward[0]), bool(term[0]), bool(trunc[0]), out

    def render(self) -> str | None:
        """``"ansi"``: the feet, the obstacle and the gap as one line of text (m)."""
        if self.render_mode is None:
            return None
        b = self._batch
        return (f"step {int(b.steps[0])}: front foot {self.x_rob:.3f} m, obstacle "
                f"[{self.x_obs:.3f}, {self.x_obs + float(b.obstacle_size[0]):.3f}] m, gap "
                f"{self.x_obs - self.x_rob:.3f} m, v_obs {float(b.v_obs[0]):.3f} m/s")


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
