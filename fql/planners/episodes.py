"""Test episodes of the planners of this package, with 1 s steps or with step durations
(docs/model.md §1, §8): the one place where they call the world's episode runner,
:func:`fql.model.policy.run_policy`.

A planner given the single duration 1 s (the default, the paper's steps) answers with step
lengths; given other durations it answers with ``(lengths, durations)`` when it chooses among
several of them (``v_obs`` the previous step's velocity), or with lengths that all last the one
candidate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fql.model import checks
from fql.model.config import FQLConfig, check_config, refuse_readings
from fql.model.env import DT, check_duration_set
from fql.model.policy import run_policy
from fql.model.velocity import VelocityProcess

Decide = Callable[[np.ndarray, np.ndarray, np.ndarray], "np.ndarray | tuple[np.ndarray, np.ndarray]"]


def check_world(cfg: FQLConfig, durations: tuple[float, ...], where: str) -> tuple[float, ...]:
    """The candidate ``durations`` (s) checked, or ``ValueError`` if ``cfg`` asks for a reading
    of docs/model.md §7 that ``where`` (e.g. "tabular Q-learning") does not implement; with
    durations other than 1 s, ``v_obs`` is the previous step's velocity (``v_obs_mode``
    ``"previous"``)."""
    refuse_readings(check_config(cfg, "cfg"), where)
    durations = check_duration_set(durations)
    if durations != (DT,) and cfg.v_obs_mode != "previous":
        checks.fail("v_obs_mode", cfg.v_obs_mode, f"'previous' with {where} and step durations "
                    f"{durations!r} s (v_obs is the previous step's velocity)")
    return durations


def run_planner(decide: Decide, n: int, sizes: np.ndarray | float, velocity: VelocityProcess,
                cfg: FQLConfig, uniforms: np.ndarray | None, durations: tuple[float, ...],
                where: str) -> tuple[np.ndarray, np.ndarray]:
    """One episode per row: ``decide(rows, d_obs, v_obs)`` gives the steps of the episodes
    ``rows`` still running, as lengths (m), or as ``(lengths, durations)`` (m, s) when
    ``durations`` has more than one candidate; a single candidate is every step's duration.
    ``uniforms (n, max_steps + 1)`` feed the velocity process as in
    :func:`fql.model.policy.run_policy`. Returns the outcome codes and the steps per episode."""
    durations = check_world(cfg, durations, where)
    if len(durations) == 1 and durations != (DT,):
        def decide_pairs(rows, d, v):
            s = decide(rows, d, v)
            return s, np.full(np.shape(s), durations[0])
    else:
        decide_pairs = decide
    return run_policy(decide_pairs, n, sizes, velocity, cfg, uniforms)


__all__ = ["check_world", "run_planner"]
