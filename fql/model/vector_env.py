"""The step-over world for Gymnasium: a vector environment and the registration of both.

:class:`StepOverVectorEnv` runs ``num_envs`` :class:`fql.model.env.StepOverEnv` episodes
together on the arrays of one :class:`fql.model.env.BatchStepOverEnv`, with Gymnasium's
next-step autoreset. :func:`register_envs` (called by ``import fql``) registers
``"fql/StepOver-v0"``, so that ``gymnasium.make("fql/StepOver-v0", obstacle_size=0.2)`` and
``gymnasium.make_vec("fql/StepOver-v0", num_envs=8)`` build them.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from fql.model.env import (
    INITIAL_DISTANCE,
    MAX_STEPS,
    OUTCOMES,
    RUNNING,
    BatchStepOverEnv,
    StepOverEnv,
    check_step_lengths,
)
from fql.model.velocity import ConstantVelocity, VelocityProcess

ENV_ID = "fql/StepOver-v0"


class StepOverVectorEnv(VectorEnv):
    """``num_envs`` independent step-over episodes as one ``gymnasium.vector.VectorEnv``.

    The same world, spaces, rewards and outcomes as :class:`fql.model.env.StepOverEnv`, and
    the same numbers as ``gymnasium.vector.SyncVectorEnv`` over ``num_envs`` of them:
    sub-environment ``i`` draws from its own generator, seeded ``seed + i`` by
    ``reset(seed=seed)``, in the same order as a single environment (two uniforms at reset,
    one per step).

    ## Observation
    ``(num_envs, 2)`` float64, one ``(d_obs (m), v_obs (m/s))`` per sub-environment.

    ## Action
    ``(num_envs,)`` or ``(num_envs, 1)`` step lengths (m) in [0.1, 0.5].

    ## Autoreset
    ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP``: the step after a
    sub-environment terminates or truncates resets it (its action is ignored, its reward is 0,
    its info holds ``v_obs`` like a reset's) with the constructor's velocity and size.

    ## Info
    As ``SyncVectorEnv`` gathers the single environments' infos: arrays ``outcome`` (str),
    ``v``, ``x_rob``, ``x_obs`` (stepped sub-environments) and ``v_obs`` (reset ones), each
    with its boolean mask ``_outcome``, ``_v`` ...

    ## Arguments
    ``num_envs`` (>= 1), ``obstacle_size`` (m, one or one per sub-environment), ``velocity``
    (a process; ``ConstantVelocity`` may hold one velocity per sub-environment), and
    ``initial_distance``, ``max_steps``, ``v_obs_mode``, ``v_max`` as for ``StepOverEnv``.
    ``reset(options={"velocity": v, "obstacle_size": L})``: one value or one per
    sub-environment, for the episodes that reset starts.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, obstacle_size: float | np.ndarray = 0.2,
                 velocity: VelocityProcess | None = None,
                 initial_distance: float = INITIAL_DISTANCE, max_steps: int = MAX_STEPS,
                 v_obs_mode: str = "previous", v_max: float | None = None) -> None:
        self._batch = BatchStepOverEnv(num_envs, obstacle_size, velocity, initial_distance,
                                       max_steps, v_obs_mode)
        self.num_envs = self._batch.n
        self.velocity = self._batch.velocity
        self.obstacle_size = self._batch.obstacle_size.copy()  # m, per sub-environment
        single = StepOverEnv(float(self.obstacle_size[0]), self.velocity, initial_distance,
                             max_steps, v_obs_mode, v_max)  # the spaces, and their checks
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

    def _per_env(self, value: Any, name: str) -> np.ndarray:
        a = np.asarray(value, dtype=float)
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
        options = dict(options or {})
        unknown = sorted(set(options) - {"velocity", "obstacle_size"})
        if unknown:
            raise ValueError(f"options={unknown} is invalid: allowed keys 'velocity', "
                             "'obstacle_size'")
        fixed = np.full(self.num_envs, np.nan)
        if "velocity" in options:
            fixed = self._per_env(options["velocity"], "velocity")
            if not np.all((fixed >= 0) & (fixed <= self.v_max)):
                raise ValueError(f"options['velocity']={fixed.tolist()[:5]} is invalid: allowed "
                                 f"[0, {self.v_max}] m/s (v_max)")
        sizes = self.obstacle_size.copy()
        if "obstacle_size" in options:
            sizes = self._per_env(options["obstacle_size"], "obstacle_size")
            BatchStepOverEnv(self.num_envs, sizes)  # validates every size
        if seed is not None:
            seeds = ([int(seed) + i for i in range(self.num_envs)]
                     if isinstance(seed, (int, np.integer)) else [int(s) for s in seed])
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
        a = np.asarray(actions, dtype=float)
        if a.size != self.num_envs:
            raise ValueError(f"actions has shape {a.shape}: allowed ({self.num_envs},) or "
                             f"({self.num_envs}, 1)")
        a = a.reshape(self.num_envs)
        restart = np.flatnonzero(self._autoreset)
        live = np.flatnonzero(~self._autoreset)
        b = self._batch
        n = self.num_envs
        reward, term, trunc = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        outcome, v = np.full(n, None, dtype=object), np.zeros(n)
        if live.size:
            s = check_step_lengths(a[live], "actions")
            u = self._draw(live)
            fixed = ~np.isnan(self._fixed[live])
            for part, process in ((~fixed, self.velocity),
                                  (fixed, ConstantVelocity(np.nan_to_num(self._fixed)))):
                rows = live[part]
                if rows.size:
                    b.velocity = process
                    r, o, tr, vv = b.advance(s[part], u[part], rows=rows)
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
            for key, val in (("outcome", outcome), ("v", v), ("x_rob", x_rob),
                             ("x_obs", x_obs)):
                info[key], info[f"_{key}"] = val, stepped.copy()
        if restart.size:
            info["v_obs"] = np.where(stepped, 0.0, obs[:, 1])
            info["_v_obs"] = ~stepped
        return obs, reward, term, trunc, info


def register_envs() -> None:
    """Register ``"fql/StepOver-v0"`` (single and vector entry points) once."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(ENV_ID, entry_point="fql.model.env:StepOverEnv",
                           vector_entry_point="fql.model.vector_env:StepOverVectorEnv")
