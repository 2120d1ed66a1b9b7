"""The step-over world for Gymnasium (docs/model.md §1-2): one episode, a vector of them, and
any planner as a policy.

- :class:`StepOverEnv`: one biped stepping over one obstacle, a ``gymnasium.Env`` registered as
  ``"fql/StepOver-v0"`` and, with the paper's five discrete steps, ``"fql/StepOverDiscrete-v0"``
  when :mod:`fql` is imported (:func:`register_envs`, :data:`VARIANTS`);
- :class:`ActionForm`: how an action reads as a step length and a duration: in the world's units,
  normalised to [-1, 1], or an index of discrete candidates (the ``action`` option);
- :class:`StepOverVectorEnv`: ``num_envs`` episodes together on the arrays of one
  :class:`fql.model.env.BatchStepOverEnv`, with Gymnasium's next-step autoreset
  (``gymnasium.make_vec("fql/StepOver-v0", num_envs=8)``);
- :class:`PlannerPolicy`: any planner (``decide(d_obs, v_obs) -> step length``, the interface
  :class:`fql.model.policy.Planner`) as a Gymnasium policy, observations to actions, and
  :func:`drive_episodes`, one episode per velocity with it; :class:`PolicyPlanner` the other
  way round: a Gymnasium policy (a deep-RL agent's ``predict``) as a planner of the suite, for
  its runner and protocols.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from fql.model import checks
from fql.model.config import FIELD_CHECKS, PAPER
from fql.model.env import (
    DT,
    INITIAL_DISTANCE,
    MAX_OBSTACLE_SIZE,
    MAX_STEPS,
    MAX_VELOCITY,
    OUTCOMES,
    RUNNING,
    STEP_MAX,
    STEP_MIN,
    SUCCESS,
    BatchStepOverEnv,
    check_batch,
    check_duration_set,
    check_obstacle_size,
)
from fql.model.velocity import (
    ConstantVelocity,
    NoisyUniformVelocity,
    NoisyVelocity,
    UniformStepVelocity,
    VelocityProcess,
)

if TYPE_CHECKING:  # the planner interface, for the annotations only (no numba at import)
    from fql.model.policy import Planner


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
    obstacle's near side, ``v_obs`` (m/s) the distance the obstacle covered during the previous
    step over its duration (the previous second's with 1-s steps). ``observation_space`` is
    ``Box([-(v_max T_max + 0.5), 0], [initial_distance, v_max])``: the gap only shrinks, and is
    negative only after the step that ends the episode (by at most one longest step's obstacle
    motion and one longest step).

    ## Action
    ``action="physical"`` (the default; ``"fql/StepOver-v0"``), in the world's units. With one
    candidate duration (the default, the paper's 1 s): ``step_length`` (m), a real number in
    [0.1, 0.5]: the swing foot lands at ``x_rob + step_length`` after one step of single support.
    ``action_space`` is ``Box(0.1, 0.5, (1,), float64)``; a plain float is accepted too. With
    several candidate ``durations`` (as LunarLander's ``continuous`` changes its action):
    ``[step_length, duration]`` (m, s), the duration a real number between the shortest and the
    longest candidate; ``action_space`` is ``Box([0.1, T_min], [0.5, T_max], (2,), float64)``
    (docs/model.md §1.2).

    ``action="normalised"``: the same action mapped linearly onto ``[-1, 1]``, each component on
    its own (-1 the shortest step or duration, +1 the longest); ``action_space`` is ``Box(-1, 1,
    (1,) or (2,), float32)``, the form deep-RL libraries ask for.

    ``action="discrete"`` (``"fql/StepOverDiscrete-v0"``): an integer index of the candidate
    step lengths ``steps`` (m; default the paper's five, 0.1, 0.2, 0.3, 0.4 and 0.5 m,
    ``FQLConfig.actions``), ``action_space`` ``Discrete(len(steps))``; with several candidate
    durations an index of the (length, duration) pairs, the length's index times
    ``len(durations)`` plus the duration's, ``Discrete(len(steps) * len(durations))``.

    Out-of-range actions of the two Box forms are clipped to the Box, as Gymnasium's
    continuous-control environments do (LunarLander, Pendulum, MountainCarContinuous); NaN and
    infinite components are refused with ``ValueError``, and so is an index outside the
    Discrete space.

    ## Reward
    +2 on success, -2 on either crash (eq. 9); otherwise eq. (8) on the gap after the step:
    0 (far), +1 (ready to step over), -1 (too close), the band in units of ``v * 1 s``
    (``band_unit="nominal"``) or ``v T`` (``"step"``).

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
    (the swing foot lands on the obstacle). Truncated after ``max_steps`` steps (100, never
    reached in the paper's settings); the registered ids say it as their
    ``spec.max_episode_steps``, so that ``gymnasium.make`` adds a ``TimeLimit`` at the same step
    (``gymnasium.make(..., max_episode_steps=N)`` truncates at ``min(N, max_steps)``). The last
    step's ``info["is_success"]`` is whether the episode ended in success (what
    stable-baselines3's ``Monitor`` and success-rate logging read).

    ## Arguments
    ``obstacle_size`` (m, (0, 0.4]), ``velocity`` (a process of :mod:`fql.model.velocity`;
    default U[0, 0.4] m/s per episode), ``initial_distance`` (m, > 0), ``max_steps`` (>= 1),
    ``v_obs_mode`` ("previous" or "current", as :class:`BatchStepOverEnv`), ``v_max`` (m/s, the
    observation space's top velocity; default the process's top and at least 0.4),
    ``render_mode`` (None or "ansi": ``render()`` returns one line of text), ``durations`` (s,
    the candidate durations, increasing, in [0.6, 1.4]; default ``(1.0,)``; one candidate: every
    step lasts it), ``band_unit`` ("nominal" or "step"), ``action`` ("physical", "normalised"
    or "discrete", see Action) and ``steps`` (m, the discrete action's candidate lengths: 1 to
    1000 distinct lengths in [0.1, 0.5]). With durations ``info`` also holds ``time`` (s), the
    time elapsed in the episode.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 1}  # one step per second (DT)

    def __init__(self, obstacle_size: float = 0.2, velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 v_obs_mode: str = "previous", v_max: float | None = None,
                 render_mode: str | None = None, durations: tuple[float, ...] = (DT,),
                 band_unit: str = "nominal", action: str = "physical",
                 steps: tuple[float, ...] = PAPER.actions) -> None:
        self._batch = BatchStepOverEnv(1, obstacle_size, velocity, initial_distance, max_steps,
                                       v_obs_mode, band_unit=band_unit)
        self.action_form = ActionForm(durations, action, steps)
        self.durations = self.action_form.durations
        self.velocity = self._batch.velocity  # the process used when reset() gets no velocity
        self.obstacle_size = float(self._batch.obstacle_size[0])
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r} is invalid: allowed None or "
                             f"one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        top = max(velocity_bound(self.velocity), MAX_VELOCITY)
        if v_max is None:
            v_max = top
        elif not (checks.is_real(v_max) and np.isfinite(v_max)
                  and v_max >= velocity_bound(self.velocity) and v_max > 0):
            raise ValueError(f"v_max={v_max!r} is invalid: allowed a finite velocity > 0 m/s and "
                             f">= the velocity process's top {velocity_bound(self.velocity)} m/s")
        self.v_max = float(v_max)
        d_low = -(self.v_max * self.durations[-1] + STEP_MAX) - 1e-9  # 1e-9 m of slack for rounding
        self.observation_space = gymnasium.spaces.Box(
            low=np.array([d_low, 0.0]), high=np.array([self._batch.initial_distance, self.v_max]),
            dtype=np.float64)
        self.action_space = self.action_form.space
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
        options = check_options(options)
        velocity = self.velocity
        if "velocity" in options:
            velocity = ConstantVelocity(checks.number(
                options["velocity"], "options['velocity']", 0.0, self.v_max, unit="m/s",
                why="v_max"))
        size = check_obstacle_size(options.get("obstacle_size", self.obstacle_size),
                                   "options['obstacle_size']")
        super().reset(seed=None if seed is None else checks.nonnegative_int(seed, "seed"))
        self._batch.velocity = velocity
        self._batch.obstacle_size[:] = size
        self._batch.np_random = self.np_random  # one generator: the one gymnasium seeds
        obs, _ = self._batch.reset()
        self._done = False
        return obs[0].copy(), {"v_obs": float(obs[0, 1])}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One step: ``action`` the step length (m), or ``[step_length, duration]`` (m, s)
        with several candidate durations, in the form ``action`` chose (see Action)."""
        if self._done:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        s, t = self.action_form.decode(self.action_form.rows(action, 1, "step_length", single=True),
                                       "step_length")
        obs, reward, term, trunc, info = self._batch.step(s, t)
        self._done = bool(term[0] or trunc[0])
        out = {"outcome": OUTCOMES[int(info["outcome"][0])], "v": float(info["v"][0]),
               "x_rob": self.x_rob, "x_obs": self.x_obs}
        if self.durations != (DT,):
            out["time"] = float(info["time"][0])
        if self._done:
            out["is_success"] = bool(info["outcome"][0] == SUCCESS)
        return obs[0].copy(), float(reward[0]), bool(term[0]), bool(trunc[0]), out

    def render(self) -> str | None:
        """``"ansi"``: the feet, the obstacle and the gap as one line of text (m)."""
        if self.render_mode is None:
            return None
        b = self._batch
        return (f"step {int(b.steps[0])}: front foot {self.x_rob:.3f} m, obstacle "
                f"[{self.x_obs:.3f}, {self.x_obs + float(b.obstacle_size[0]):.3f}] m, gap "
                f"{self.x_obs - self.x_rob:.3f} m, v_obs {float(b.v_obs[0]):.3f} m/s")



ACTIONS = ("physical", "normalised", "discrete")  # the forms of StepOverEnv's action (Action)
RESET_OPTIONS = ("velocity", "obstacle_size")  # what reset(options=...) may fix for an episode


def check_options(options: Any) -> dict:
    """``reset``'s ``options`` as a dict: None, or a mapping with keys of
    :data:`RESET_OPTIONS` only."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        checks.fail("options", options, "None or a dict with keys 'velocity', 'obstacle_size'")
    unknown = sorted(map(str, set(options) - set(RESET_OPTIONS)))
    if unknown:
        raise ValueError(f"options={unknown} is invalid: allowed keys 'velocity', "
                         "'obstacle_size'")
    return dict(options)


class ActionForm:
    """How an action of :class:`StepOverEnv` reads as a step length (m) and a duration (s).

    ``durations`` (s): the candidate durations (one: every step lasts it, and the action is the
    length alone); ``action``: "physical" (the world's units, ``Box`` float64 over [0.1, 0.5] m
    and the durations' range), "normalised" (``Box(-1, 1)`` float32, mapped linearly onto those
    ranges) or "discrete" (``Discrete``: an index of ``steps``, or of the (length, duration)
    pairs, length-major); ``steps`` (m): the discrete candidates. ``space`` is the action space
    of one episode. :meth:`rows` checks the shape of one action or of ``n``, :meth:`decode`
    their values and turns them into lengths and durations, Box actions clipped to the Box.
    """

    def __init__(self, durations: tuple[float, ...] = (DT,), action: str = "physical",
                 steps: tuple[float, ...] = PAPER.actions) -> None:
        self.durations = check_duration_set(durations)
        self.action = checks.one_of(action, "action", ACTIONS)
        self.steps = FIELD_CHECKS["actions"](steps, "steps")
        self.width = 1 if len(self.durations) == 1 else 2  # a length, or (length, duration)
        self.low = np.array([STEP_MIN, self.durations[0]][:self.width])
        self.high = np.array([STEP_MAX, self.durations[-1]][:self.width])
        t = self.durations if self.width == 2 else self.durations[:1]
        self.pairs = np.array([(x, y) for x in self.steps for y in t])  # the discrete actions
        if self.action == "discrete":
            self.space: gymnasium.spaces.Space = gymnasium.spaces.Discrete(len(self.pairs))
        elif self.action == "normalised":
            self.space = gymnasium.spaces.Box(-1.0, 1.0, (self.width,), np.float32)
        elif self.width == 1:
            self.space = gymnasium.spaces.Box(STEP_MIN, STEP_MAX, (1,), np.float64)
        else:
            self.space = gymnasium.spaces.Box(self.low, self.high, (2,), np.float64)

    def _shape_text(self, n: int, single: bool) -> str:
        if self.action == "discrete":
            return "an integer or an array of shape (1,)" if single else f"an array of shape ({n},)"
        if self.width == 1:
            return "a number or an array of shape (1,)" if single else f"({n},) or ({n}, 1)"
        return "[step_length m, duration s], shape (2,)" if single else \
            f"rows (step_length m, duration s), shape ({n}, 2)"

    def rows(self, actions: Any, n: int, name: str = "actions", single: bool = False) -> np.ndarray:
        """``n`` actions (one episode's with ``single``) as an array of ``n`` rows, ``(n,)`` for
        discrete actions and ``(n, width)`` for Box ones, or ``ValueError`` naming ``name``
        unless they are real numbers of the expected shape."""
        a = np.asarray(actions)
        if a.dtype.kind not in "iuf":
            checks.fail(name, checks.short(actions), "real numbers, " + self._shape_text(n, single))
        if self.action == "discrete" or self.width == 1:
            shapes = ((), (1,)) if single else ((n,), (n, 1)) if self.action != "discrete" else ((n,),)
        else:
            shapes = ((2,),) if single else ((n, 2),)
        if a.shape not in shapes:
            checks.fail(name, checks.shaped(a), self._shape_text(n, single))
        return a.reshape(n) if self.action == "discrete" else a.astype(float).reshape(n, self.width)

    def decode(self, rows: np.ndarray, name: str = "actions") -> tuple[np.ndarray, np.ndarray]:
        """Step lengths (m) and durations (s), each ``(n,)``, of ``rows`` (:meth:`rows`), or
        ``ValueError`` naming ``name``: discrete indices must be integers in the space, Box
        components finite (NaN and infinities refused); Box actions are clipped to the Box."""
        if self.action == "discrete":
            k = len(self.pairs)
            if rows.dtype.kind not in "iu" or np.any((rows < 0) | (rows >= k)):
                checks.fail(name, checks.short(rows.tolist()), f"integers in [0, {k - 1}] "
                            f"(Discrete({k}): indices of the candidate steps)")
            pair = self.pairs[rows.astype(np.int64)]
            return pair[:, 0], pair[:, 1]
        a = checks.array(rows, name, unit="m" if self.width == 1 else "m, s")  # finite
        if self.action == "normalised":
            a = self.low + (np.clip(a, -1.0, 1.0) + 1.0) / 2.0 * (self.high - self.low)
        a = np.clip(a, self.low, self.high)
        n = a.shape[0]
        return a[:, 0], (a[:, 1] if self.width == 2 else np.full(n, self.durations[0]))


ENV_ID = "fql/StepOver-v0"  # the action in the world's units
DISCRETE_ID = "fql/StepOverDiscrete-v0"  # the paper's five discrete steps, Discrete(5)
VARIANTS = {ENV_ID: {}, DISCRETE_ID: {"action": "discrete"}}  # registered id: StepOverEnv keywords


class StepOverVectorEnv(VectorEnv):
    """``num_envs`` independent step-over episodes as one ``gymnasium.vector.VectorEnv``.

    The same world, spaces, rewards and outcomes as :class:`StepOverEnv`, and
    the same numbers as ``gymnasium.vector.SyncVectorEnv`` over ``num_envs`` of them:
    sub-environment ``i`` draws from its own generator, seeded ``seed + i`` by
    ``reset(seed=seed)``, in the same order as a single environment (two uniforms at reset,
    one per step).

    ## Observation
    ``(num_envs, 2)`` float64, one ``(d_obs (m), v_obs (m/s))`` per sub-environment.

    ## Action
    ``(num_envs,)`` or ``(num_envs, 1)`` step lengths (m) in [0.1, 0.5]; with several candidate
    ``durations``, ``(num_envs, 2)`` rows of (step length m, duration s); in the form ``action``
    chooses, as for :class:`StepOverEnv` (normalised rows, or ``(num_envs,)`` discrete indices),
    Box actions clipped to the Box.

    ## Autoreset
    ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP``: the step after a
    sub-environment terminates or truncates resets it (its action is ignored, its reward is 0,
    its info holds ``v_obs`` like a reset's) with the constructor's velocity and size.

    ## Info
    As ``SyncVectorEnv`` gathers the single environments' infos: arrays ``outcome`` (str),
    ``v``, ``x_rob``, ``x_obs`` (and ``time`` with durations; stepped sub-environments) and
    ``v_obs`` (reset ones), each with its boolean mask ``_outcome``, ``_v`` ...; ``is_success``
    for the sub-environments whose episode ended at that step.

    ## Arguments
    ``num_envs`` (>= 1), ``obstacle_size`` (m, one or one per sub-environment), ``velocity``
    (a process; ``ConstantVelocity`` may hold one velocity per sub-environment), and
    ``initial_distance``, ``max_steps``, ``v_obs_mode``, ``v_max``, ``durations``,
    ``band_unit``, ``action``, ``steps`` as for ``StepOverEnv``. ``max_episode_steps``: the time
    limit ``gymnasium.make_vec`` passes from the registered spec (Gymnasium has no vector
    ``TimeLimit``); episodes truncate after ``min(max_steps, max_episode_steps)`` steps, as
    ``gymnasium.make`` gives a single environment.
    ``reset(options={"velocity": v, "obstacle_size": L})``: one value or one per
    sub-environment, for the episodes that reset starts.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, obstacle_size: float | np.ndarray = 0.2,
                 velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 v_obs_mode: str = "previous", v_max: float | None = None,
                 durations: tuple[float, ...] = (DT,), band_unit: str = "nominal",
                 action: str = "physical", steps: tuple[float, ...] = PAPER.actions,
                 max_episode_steps: int | None = None) -> None:
        if max_episode_steps is not None:
            max_steps = min(checks.positive_int(max_steps, "max_steps"),
                            checks.positive_int(max_episode_steps, "max_episode_steps"))
        self._batch = BatchStepOverEnv(check_batch(num_envs, "num_envs"), obstacle_size, velocity,
                                       initial_distance, max_steps, v_obs_mode,
                                       band_unit=band_unit)
        self.num_envs = self._batch.n
        self.velocity = self._batch.velocity
        self.obstacle_size = self._batch.obstacle_size.copy()  # m, per sub-environment
        single = StepOverEnv(float(self.obstacle_size[0]), self.velocity, initial_distance,
                             max_steps, v_obs_mode, v_max, durations=durations,
                             band_unit=band_unit, action=action, steps=steps)  # the spaces
        self.action_form = single.action_form
        self.durations = single.durations
        self.v_max = single.v_max
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._gens: list[np.random.Generator | None] = [None] * self.num_envs
        self._fixed = np.full(self.num_envs, np.nan)  # m/s: the episode's constant velocity
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def _draw(self, rows: np.ndarray) -> np.ndarray:
        """One uniform from the generator of each sub-environment in ``rows``."""
        for i in rows:
            if self._gens[i] is None:
                self._gens[i] = seeding.np_random()[0]
        return np.array([self._gens[i].random() for i in rows])

    def _per_env(self, value: Any, name: str, **bounds: Any) -> np.ndarray:
        a = checks.array(value, f"options[{name!r}]", **bounds)
        if a.ndim > 1 or (a.ndim == 1 and a.size != self.num_envs):
            raise ValueError(f"options[{name!r}] has shape {a.shape}: allowed one value or "
                             f"{self.num_envs}")
        return np.broadcast_to(a, (self.num_envs,)).copy()

    def _start(self, rows: np.ndarray) -> None:
        """Start new episodes in ``rows``: two uniforms each (base, then the second before)."""
        u_base, u_pre = self._draw(rows), self._draw(rows)
        fixed = ~np.isnan(self._fixed[rows])
        b = self._batch
        for mask, process in ((~fixed, self.velocity),
                              (fixed, ConstantVelocity(np.nan_to_num(self._fixed)))):
            if mask.any():
                b.velocity = process
                b.reset_rows(rows[mask], u_base[mask], u_pre[mask])

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """Start every sub-environment's episode; ``seed`` an int (``seed + i`` for
        sub-environment ``i``) or one seed per sub-environment."""
        options = check_options(options)
        fixed = np.full(self.num_envs, np.nan)
        if "velocity" in options:
            fixed = self._per_env(options["velocity"], "velocity", low=0.0, high=self.v_max,
                                  unit="m/s")
        sizes = self.obstacle_size.copy()
        if "obstacle_size" in options:
            sizes = self._per_env(options["obstacle_size"], "obstacle_size", low=0.0,
                                  high=MAX_OBSTACLE_SIZE, low_open=True, unit="m")
        if seed is not None:
            allowed = f"an integer >= 0, or a sequence of {self.num_envs} of them"
            if checks.is_integer(seed):
                seeds = [checks.nonnegative_int(seed, "seed") + i for i in range(self.num_envs)]
            elif isinstance(seed, (Sequence, np.ndarray)) and not isinstance(seed, (str, bytes)):
                if any(not checks.is_integer(s) or s < 0 for s in seed):  # 1.5 was taken as 1
                    checks.fail("seed", seed, allowed)
                seeds = [int(s) for s in seed]
            else:
                checks.fail("seed", seed, allowed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed has {len(seeds)} values: allowed an int or "
                                 f"{self.num_envs} seeds")
            super().reset(seed=seeds[0])
            self._gens = [seeding.np_random(s)[0] for s in seeds]
        self._fixed = fixed
        self._batch.obstacle_size[:] = sizes
        self._start(np.arange(self.num_envs))
        self._autoreset[:] = False
        self._started = True
        obs = self._batch.observation()
        return obs, {"v_obs": obs[:, 1].copy(), "_v_obs": np.ones(self.num_envs, dtype=bool)}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict]:
        if not self._started:
            raise RuntimeError("step() called before reset()")
        n = self.num_envs
        a = self.action_form.rows(actions, n)
        restart = np.flatnonzero(self._autoreset)
        live = np.flatnonzero(~self._autoreset)
        b = self._batch
        reward, term, trunc = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        outcome, v = np.full(n, None, dtype=object), np.zeros(n)
        if live.size:
            s, t = self.action_form.decode(a[live])
            u = self._draw(live)
            fixed = ~np.isnan(self._fixed[live])
            for part, process in ((~fixed, self.velocity),
                                  (fixed, ConstantVelocity(np.nan_to_num(self._fixed)))):
                rows = live[part]
                if rows.size:
                    b.velocity = process
                    r, o, tr, vv = b.advance(s[part], u[part], rows=rows, duration=t[part])
                    reward[rows], v[rows], trunc[rows] = r, vv, tr
                    term[rows] = o != RUNNING
                    outcome[rows] = [OUTCOMES[int(k)] for k in o]
        if restart.size:  # next-step autoreset with the constructor's velocity and size
            self._fixed[restart] = np.nan
            b.obstacle_size[restart] = self.obstacle_size[restart]
            self._start(restart)
        self._autoreset = term | trunc
        obs = b.observation()
        stepped = np.zeros(n, dtype=bool)
        stepped[live] = True
        info: dict[str, Any] = {}
        if live.size:
            x_rob, x_obs = np.where(stepped, b.x_rob, 0.0), np.where(stepped, b.x_obs, 0.0)
            items = [("outcome", outcome), ("v", v), ("x_rob", x_rob), ("x_obs", x_obs)]
            if self.durations != (DT,):
                items.append(("time", np.where(stepped, b.time, 0.0)))
            for key, val in items:
                info[key], info[f"_{key}"] = val, stepped.copy()
            ended = stepped & (term | trunc)
            if ended.any():
                info["is_success"] = ended & (outcome == OUTCOMES[SUCCESS])
                info["_is_success"] = ended
        if restart.size:
            info["v_obs"] = np.where(stepped, 0.0, obs[:, 1])
            info["_v_obs"] = ~stepped
        return obs, reward, term, trunc, info


def register_envs() -> None:
    """Register every variant of :data:`VARIANTS` once (single and vector entry points), each
    with ``spec.max_episode_steps`` the environments' own truncation, ``MAX_STEPS``."""
    for env_id, kwargs in VARIANTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="fql.model.gym_env:StepOverEnv",
                               vector_entry_point="fql.model.gym_env:StepOverVectorEnv",
                               max_episode_steps=MAX_STEPS, kwargs=dict(kwargs))


class PlannerPolicy:
    """``policy(obs) -> action``: observation ``(2,)`` to action ``(1,)``, or a batch
    ``(n, 2)`` to ``(n, 1)``, each through ``planner.decide(d_obs, v_obs)``; a planner whose
    decision is a (length, duration) pair gives actions ``(2,)`` or ``(n, 2)``."""

    def __init__(self, planner: Planner) -> None:
        if not callable(getattr(planner, "decide", None)):
            raise ValueError(f"planner={planner!r} is invalid: allowed an object with "
                             "decide(d_obs: float, v_obs: float) -> float or (float, float)")
        self.planner = planner

    def _action(self, d_obs: float, v_obs: float) -> list[float]:
        a = self.planner.decide(d_obs, v_obs)
        return [float(a[0]), float(a[1])] if isinstance(a, tuple) else [float(a)]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        if o.shape == (2,):
            return np.array(self._action(float(o[0]), float(o[1])))
        if o.ndim == 2 and o.shape[1] == 2:
            return np.array([self._action(float(d), float(v)) for d, v in o])
        raise ValueError(f"obs has shape {o.shape}: allowed (2,) or (n, 2) rows of "
                         "(d_obs, v_obs)")


def drive_episode(env: gymnasium.Env, planner: Planner, seed: int | None = None,
                options: dict[str, Any] | None = None) -> tuple[int, int, float]:
    """One episode of ``env`` driven by ``planner``: ``(outcome code, steps, return)``; the code
    indexes :data:`fql.model.env.OUTCOMES` ("running" when truncated)."""
    policy = PlannerPolicy(planner)
    obs, _ = env.reset(seed=seed, options=options)
    steps, total = 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        steps += 1
        total += float(reward)
        if terminated or truncated:
            return OUTCOMES.index(info["outcome"]), steps, total


def drive_episodes(env: gymnasium.Env, planner: Planner, velocities: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """One episode per constant velocity (m/s, ``reset(options={"velocity": v})``): the outcome
    codes and the steps of each, as :func:`fql.model.policy.run_policy` returns them."""
    vel = np.asarray(velocities, dtype=float).reshape(-1)
    res = [drive_episode(env, planner, options={"velocity": float(v)}) for v in vel]
    return (np.array([r[0] for r in res], dtype=np.int64),
            np.array([r[1] for r in res], dtype=np.int64))


class PolicyPlanner:
    """A Gymnasium policy as a planner of the suite (:class:`fql.model.policy.Planner`), so that
    the suite's runner and protocols test it as they test every planner.

    ``policy(obs) -> actions`` maps observations ``(n, 2)`` rows of ``(d_obs m, v_obs m/s)``
    to ``n`` actions of ``env``'s action space (a trained deep-RL agent: ``lambda obs:
    model.predict(obs, deterministic=True)[0]``); ``env`` is the :class:`StepOverEnv` (or a
    wrapper of it) the policy acts in, whose :class:`ActionForm` turns the actions into step
    lengths (m), or (lengths, durations) (m, s) with several candidate durations.
    """

    def __init__(self, policy: Callable[[np.ndarray], Any], env: gymnasium.Env) -> None:
        if not callable(policy):
            checks.fail("policy", policy, "a function of observations (n, 2) to n actions")
        form = getattr(getattr(env, "unwrapped", None), "action_form", None)
        if not isinstance(form, ActionForm):
            checks.fail("env", env, "a StepOverEnv or a wrapper of one")
        self.policy, self.action_form = policy, form

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> Any:
        """Step lengths (m) for arrays of observations of one shape (the same shape out), or
        (lengths, durations) (m, s) with several candidate durations."""
        d = checks.array(d_obs, "d_obs", unit="m")
        v = checks.array(v_obs, "v_obs", unit="m/s")
        if d.shape != v.shape:
            checks.fail("v_obs", checks.shaped(v), f"the shape of d_obs, {d.shape}")
        n = d.size
        obs = np.stack([d.reshape(n), v.reshape(n)], axis=1)
        s, t = self.action_form.decode(self.action_form.rows(np.asarray(self.policy(obs)), n,
                                                             "policy(obs)"), "policy(obs)")
        if self.action_form.width == 1:
            return s.reshape(d.shape)
        return s.reshape(d.shape), t.reshape(d.shape)

    def decide(self, d_obs: float, v_obs: float) -> Any:
        """The step length (m) for one observation, or (length, duration) (m, s)."""
        out = self.decide_batch(np.array([d_obs], dtype=float), np.array([v_obs], dtype=float))
        if self.action_form.width == 1:
            return float(out[0])
        return float(out[0][0]), float(out[1][0])
