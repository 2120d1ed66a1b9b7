"""Any planner drives a Gymnasium environment: ``decide(d_obs, v_obs) -> step length``.

Every planner of the suite answers one question, ``decide(d_obs: float, v_obs: float) -> float``
(the gap to the obstacle in m and its velocity in m/s, to a step length in m).
:class:`PlannerPolicy` turns such a planner into a Gymnasium policy, observations to actions,
for ``"fql/StepOver-v0"`` (one episode) or its vector environment (a batch of them);
:func:`drive_episodes` plays one episode per velocity with it. The planner interface is
:class:`fql.model.policy.Planner`; only its ``decide`` is used here.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from fql.model.env import OUTCOMES
from fql.model.policy import Planner


class PlannerPolicy:
    """``policy(obs) -> action``: observation ``(2,)`` to action ``(1,)``, or a batch
    ``(n, 2)`` to ``(n, 1)``, each through ``planner.decide(d_obs, v_obs)``."""

    def __init__(self, planner: Planner) -> None:
        if not callable(getattr(planner, "decide", None)):
            raise ValueError(f"planner={planner!r} is invalid: allowed an object with "
                             "decide(d_obs: float, v_obs: float) -> float")
        self.planner = planner

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        if o.shape == (2,):
            return np.array([float(self.planner.decide(float(o[0]), float(o[1])))])
        if o.ndim == 2 and o.shape[1] == 2:
            return np.array([[float(self.planner.decide(float(d), float(v)))] for d, v in o])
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
