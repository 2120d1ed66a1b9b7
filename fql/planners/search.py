"""A* footstep search over a discrete step set (docs/model.md §8.4).

Footstep planning by search, in the manner of Kuffner et al. (2001) and Chestnutt et al. (2005):
A* over sequences of steps, the obstacle's future positions predicted from ``v_obs`` as if it
kept that velocity, a fresh plan at every double support of which only the first step is taken.
Every step lasts 1 s (the paper), or one of the candidate durations the planner chooses from.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from fql.model import checks
from fql.model.config import PAPER, FQLConfig, check_config
from fql.model.env import DT, STEP_MAX, STEP_MIN, check_duration_set, check_obstacle_size
from fql.model.policy import check_observation, check_observations
from fql.model.velocity import ConstantVelocity, NoisyVelocity, VelocityProcess
from fql.planners.episodes import run_planner
from fql.planners.search_compiled import first_actions

GAP_QUANTUM = 1e-9  # m: predicted gaps equal to this resolution are one search node
MIN_MARGIN = 1e-9  # m: a last step must clear both crashes by more than this (no exact ties)


class SearchPlanner:
    """A* footstep search with a constant-velocity prediction of the obstacle.

    A node is the predicted gap ``g`` (m) between the front foot and the near side; with the
    velocity ``v`` predicted constant the future from a node depends on ``g`` only, so nodes
    are deduplicated by ``g`` (to ``GAP_QUANTUM``). An action is a step ``a`` in ``actions``
    (m) lasting ``T`` in ``durations`` (s; default 1 s): from ``g`` it continues if
    ``a < g - v T`` (new gap ``g - v T - a``) and steps over if ``g > v T`` and
    ``a > g - v T + L`` (docs/model.md §1.3 with the predicted ``v``). Path cost: 1 per step,
    plus ``clearance_weight * (1 - c / c_max)`` on the last step, where
    ``c = min(g - v T, a - (g - v T + L)) / T`` is the margin by which the last step escapes
    both crashes, in m/s of velocity error (the obstacle's position error after a step of
    duration ``T`` is the velocity error times ``T``; with 1 s steps it is also the margin in
    m), and ``c_max = (max(actions) - L) / (2 min(durations))`` its largest possible value.
    With ``clearance_weight < 1`` (default 0.5) the plan has the fewest steps and, among
    those, the widest margin. Heuristic: a lower bound on the steps left (each step shortens
    the gap by at most ``max(actions) + v max(durations)``), so A* returns an optimal plan.
    A last step counts only if its margin exceeds ``min_margin`` (1e-9 m), so that the plan
    never rests on floating-point rounding at an exact tie (the bound counts ties as failures).
    When no plan exists the planner takes the shortest step, of 1 s or of the candidate
    duration nearest 1 s (and replans after it).

    It answers with a step length, or a ``(length, duration)`` pair with more than one
    duration. ``compiled`` (default) decides with :mod:`fql.planners.search_compiled`;
    ``False`` with :meth:`plan` in Python (the same decisions, and ``expansions`` counted).
    """

    def __init__(self, size: float, cfg: FQLConfig = PAPER, actions: tuple[float, ...] | None = None,
                 clearance_weight: float = 0.5, max_expansions: int = 200_000,
                 min_margin: float = MIN_MARGIN, durations: tuple[float, ...] = (DT,),
                 compiled: bool = True) -> None:
        self.size = check_obstacle_size(size, "size")
        self.cfg = check_config(cfg, "cfg")
        acts = cfg.actions if actions is None else checks.numbers(
            actions, "actions", STEP_MIN, STEP_MAX, distinct=True, unit="m")
        self.actions = tuple(sorted(acts))
        self.durations = check_duration_set(durations)
        self.a_max = self.actions[-1]
        self.t_min, self.t_max = self.durations[0], self.durations[-1]
        self.clearance_weight = checks.number(clearance_weight, "clearance_weight", 0.0)
        self.c_max = max((self.a_max - self.size) / 2.0, 1e-12) / self.t_min
        self.max_expansions = checks.positive_int(max_expansions, "max_expansions")
        self.min_margin = checks.number(min_margin, "min_margin", 0.0, unit="m")
        self.compiled = checks.flag(compiled, "compiled")
        self.pairs = len(self.durations) > 1  # answers with (length, duration) pairs
        self.fallback = (self.actions[0], min(self.durations, key=lambda t: (abs(t - DT), t)))
        self._arrays = np.array(self.actions), np.array(self.durations)
        # per duration T: each length a with the step as a plan lists it, a or (a, T)
        self._options = [(t, [(a, (a, t) if self.pairs else a) for a in self.actions])
                         for t in self.durations]
        self.expansions = 0  # nodes expanded by the last plan in Python

    def _finish(self, g: float, moves: list) -> tuple[float, float, float] | None:
        """Best last step from gap ``g``: ``(length, duration, margin)``, or ``None``;
        ``moves``: each duration ``T`` with the obstacle's predicted displacement ``v T``."""
        best = None
        for t, vt, _ in moves:
            stance = g - vt
            if stance <= self.min_margin:
                continue
            for a in self.actions:
                land = a - (stance + self.size)
                if land > self.min_margin:
                    c = min(stance, land) / t
                    if best is None or c > best[2]:
                        best = (a, t, c)
        return best

    def plan(self, d_obs: float, v_obs: float) -> list | None:
        """The optimal step sequence from gap ``d_obs`` (m) at predicted ``v_obs`` (m/s), in
        Python: lengths (m), or ``(length, duration)`` pairs with more than one duration."""
        v = float(v_obs)
        w, c_max = self.clearance_weight, self.c_max
        moves = [(t, v * t, options) for t, options in self._options]  # with the displacement v T
        stride = self.a_max + v * self.t_max  # the most a step shortens the gap
        reach = stride - self.size  # a last step needs g < reach

        def h(g: float) -> float:  # a lower bound on the steps left
            return 1.0 if g < reach else 1.0 + math.floor((g - reach) / stride) + 1.0

        start = float(d_obs)
        key0 = round(start / GAP_QUANTUM)
        gaps, cost = {key0: start}, {key0: 0.0}
        parent: dict[int, tuple[int | None, object]] = {key0: (None, None)}
        heap: list[tuple[float, int, int, int]] = [(h(start), 0, 0, key0)]  # f, kind, tie, key
        counter = 0
        closed: set[int] = set()
        goal: dict[int, tuple[float, float, float]] = {}
        self.expansions = 0
        while heap:
            _, kind, _, key = heapq.heappop(heap)
            if kind == 1:  # a complete plan popped first is optimal
                a, t, _ = goal[key]
                steps = [(a, t) if self.pairs else a]
                while parent[key][0] is not None:
                    key, step = parent[key]
                    steps.append(step)
                return steps[::-1]
            if key in closed:
                continue
            closed.add(key)
            self.expansions += 1
            if self.expansions > self.max_expansions:
                break
            g, k = gaps[key], cost[key]
            fin = self._finish(g, moves)
            if fin is not None:
                goal[key] = fin
                counter += 1
                heapq.heappush(heap, (k + 1.0 + w * (1.0 - fin[2] / c_max), 1, counter, key))
            for _, vt, options in moves:
                for a, step in options:
                    g2 = g - vt - a
                    if g2 <= 0:
                        break  # actions are sorted: longer steps crash too
                    key2 = round(g2 / GAP_QUANTUM)
                    if key2 in closed or cost.get(key2, math.inf) <= k + 1.0:
                        continue
                    gaps[key2], cost[key2], parent[key2] = g2, k + 1.0, (key, step)
                    counter += 1
                    heapq.heappush(heap, (k + 1.0 + h(g2), 0, counter, key2))
        return None

    def _decide_arrays(self, d: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First lengths and durations of fresh plans at observations ``d``, ``v`` (flat)."""
        if not self.compiled:
            first = [self._first(a, b) for a, b in zip(d.tolist(), v.tolist(), strict=True)]
            if not self.pairs:
                return np.array(first, dtype=float), np.full(d.size, self.durations[0])
            return np.array([f[0] for f in first], dtype=float), np.array([f[1] for f in first])
        lengths, durations = self._arrays
        ia, it = first_actions(d, v, lengths, durations, self.size, self.clearance_weight, self.c_max,
                               self.max_expansions, self.min_margin, GAP_QUANTUM)
        none = ia < 0
        return (np.where(none, self.fallback[0], lengths[np.maximum(ia, 0)]),
                np.where(none, self.fallback[1], durations[np.maximum(it, 0)]))

    def _first(self, d_obs: float, v_obs: float) -> float | tuple[float, float]:
        """The first step of the plan in Python, or the fallback step."""
        p = self.plan(d_obs, v_obs)
        return p[0] if p else (self.fallback if self.pairs else self.fallback[0])

    def decide(self, d_obs: float, v_obs: float) -> float | tuple[float, float]:
        """The first step of the plan from ``(d_obs, v_obs)``, or the fallback step: a length
        (m), or ``(length, duration)`` with more than one duration."""
        d_obs, v_obs = check_observation(d_obs, v_obs)
        if not self.compiled:
            return self._first(d_obs, v_obs)
        s, t = self._decide_arrays(np.array([d_obs]), np.array([v_obs]))
        return (float(s[0]), float(t[0])) if self.pairs else float(s[0])

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray
                     ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """One fresh plan per observation: first steps (m), or ``(lengths, durations)``, in the
        shape of ``d_obs``."""
        d, v = check_observations(d_obs, v_obs)
        s, t = self._decide_arrays(d.ravel(), v.ravel())
        return (s.reshape(d.shape), t.reshape(d.shape)) if self.pairs else s.reshape(d.shape)


def run_search(planner: SearchPlanner, velocity: VelocityProcess, n: int, cfg: FQLConfig = PAPER,
               uniforms: np.ndarray | None = None) -> np.ndarray:
    """Outcome codes ``(n,)`` of the search planner (replanning every step), one episode per row."""
    out, _ = run_planner(lambda rows, d, v: planner.decide_batch(d, v), n, planner.size, velocity,
                         cfg, uniforms, planner.durations, "the planner SearchPlanner")
    return out


def search_constant(size: float, velocities: np.ndarray, cfg: FQLConfig = PAPER, **kwargs) -> np.ndarray:
    """Outcome codes of the search planner at each constant velocity (m/s); ``kwargs`` (e.g.
    ``durations``) go to :class:`SearchPlanner`."""
    v = np.asarray(velocities, dtype=float)
    return run_search(SearchPlanner(size, cfg, **kwargs), ConstantVelocity(v), v.size, cfg)


def search_random(size: float, cfg: FQLConfig, uniforms: np.ndarray, base: float = 0.1,
                  amplitude: float = 0.1, **kwargs) -> np.ndarray:
    """Outcome codes of the search planner on the random-velocity trials ``uniforms``."""
    return run_search(SearchPlanner(size, cfg, **kwargs), NoisyVelocity(base, amplitude),
                      uniforms.shape[0], cfg, uniforms)


__all__ = ["SearchPlanner", "run_search", "search_constant", "search_random"]
