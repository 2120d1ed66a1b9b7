"""A* footstep search over a discrete step set (docs/model.md §8.4).

Footstep planning by search, in the manner of Kuffner et al. (2001) and Chestnutt et al. (2005):
A* over sequences of steps, the obstacle's future positions predicted from ``v_obs`` as if it
kept that velocity, a fresh plan at every double support of which only the first step is taken.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from fql.model import checks
from fql.model.config import PAPER, FQLConfig, check_config
from fql.model.env import STEP_MAX, STEP_MIN, check_obstacle_size
from fql.model.policy import check_observation, check_observations, run_policy
from fql.model.velocity import ConstantVelocity, NoisyVelocity, VelocityProcess

GAP_QUANTUM = 1e-9  # m: predicted gaps equal to this resolution are one search node
MIN_MARGIN = 1e-9  # m: a last step must clear both crashes by more than this (no exact ties)


class SearchPlanner:
    """A* footstep search with a constant-velocity prediction of the obstacle.

    A node is the predicted gap ``g`` (m) between the front foot and the near side; with the
    velocity ``v`` predicted constant the future from a node depends on ``g`` only, so nodes
    are deduplicated by ``g`` (to ``GAP_QUANTUM``). From ``g`` a step ``a`` in ``actions``
    continues if ``a < g - v`` (new gap ``g - v - a``) and steps over if ``g > v`` and
    ``a > g - v + L`` (docs/model.md §1.3 with the predicted ``v``). Path cost: 1 per step, plus
    ``clearance_weight * (1 - c / c_max)`` on the last step, where ``c = min(g - v, a - (g - v
    + L))`` is the margin (m, equivalently m/s of velocity error) by which the last step
    escapes both crashes and ``c_max = (max(actions) - L) / 2`` its largest possible value.
    With ``clearance_weight < 1`` (default 0.5) the plan has the fewest steps and, among
    those, the widest margin. Heuristic: a lower bound on the steps left (each step shortens
    the gap by at most ``max(actions) + v``), so A* returns an optimal plan.
    A last step counts only if its margin exceeds ``min_margin`` (1e-9 m), so that the plan
    never rests on floating-point rounding at an exact tie (the bound counts ties as failures).
    When no plan exists the planner takes the shortest step (and replans after it).
    """

    def __init__(self, size: float, cfg: FQLConfig = PAPER, actions: tuple[float, ...] | None = None,
                 clearance_weight: float = 0.5, max_expansions: int = 200_000,
                 min_margin: float = MIN_MARGIN) -> None:
        self.size = check_obstacle_size(size, "size")
        self.cfg = check_config(cfg, "cfg")
        acts = cfg.actions if actions is None else checks.numbers(
            actions, "actions", STEP_MIN, STEP_MAX, distinct=True, unit="m")
        self.actions = tuple(sorted(acts))
        self.a_max = self.actions[-1]
        self.clearance_weight = checks.number(clearance_weight, "clearance_weight", 0.0)
        self.c_max = max((self.a_max - self.size) / 2.0, 1e-12)
        self.max_expansions = checks.positive_int(max_expansions, "max_expansions")
        self.min_margin = checks.number(min_margin, "min_margin", 0.0, unit="m")
        self.expansions = 0  # nodes expanded by the last plan

    def _finish(self, g: float, v: float) -> tuple[float, float] | None:
        """Best last step from gap ``g``: ``(action, margin)``, or ``None`` if none succeeds."""
        stance = g - v
        if stance <= self.min_margin:
            return None
        best = None
        for a in self.actions:
            land = a - (stance + self.size)
            if land > self.min_margin:
                c = min(stance, land)
                if best is None or c > best[1]:
                    best = (a, c)
        return best

    def _h(self, g: float, v: float) -> float:
        reach = self.a_max + v - self.size  # a last step needs g < reach
        if g < reach:
            return 1.0
        return 1.0 + math.floor((g - reach) / (self.a_max + v)) + 1.0

    def plan(self, d_obs: float, v_obs: float) -> list[float] | None:
        """The optimal step sequence (m) from gap ``d_obs`` (m) at predicted ``v_obs`` (m/s)."""
        v = float(v_obs)
        w, c_max = self.clearance_weight, self.c_max
        start = float(d_obs)
        parent: dict[int, tuple[int | None, float]] = {}
        gaps: dict[int, float] = {}
        cost: dict[int, float] = {}
        key0 = round(start / GAP_QUANTUM)
        gaps[key0], cost[key0], parent[key0] = start, 0.0, (None, 0.0)
        heap: list[tuple[float, int, int, int]] = [(self._h(start, v), 0, 0, key0)]  # f, kind, tie, key
        counter = 0
        closed: set[int] = set()
        goal: dict[int, tuple[float, float]] = {}
        self.expansions = 0
        while heap:
            f, kind, _, key = heapq.heappop(heap)
            if kind == 1:  # a complete plan popped first is optimal
                return self._path(parent, key) + [goal[key][0]]
            if key in closed:
                continue
            closed.add(key)
            self.expansions += 1
            if self.expansions > self.max_expansions:
                break
            g, k = gaps[key], cost[key]
            fin = self._finish(g, v)
            if fin is not None:
                goal[key] = fin
                counter += 1
                heapq.heappush(heap, (k + 1.0 + w * (1.0 - fin[1] / c_max), 1, counter, key))
            for a in self.actions:
                g2 = g - v - a
                if g2 <= 0:
                    break  # actions are sorted: longer steps crash too
                key2 = round(g2 / GAP_QUANTUM)
                if key2 in closed or cost.get(key2, math.inf) <= k + 1.0:
                    continue
                gaps[key2], cost[key2], parent[key2] = g2, k + 1.0, (key, a)
                counter += 1
                heapq.heappush(heap, (k + 1.0 + self._h(g2, v), 0, counter, key2))
        return None

    @staticmethod
    def _path(parent: dict[int, tuple[int | None, float]], key: int) -> list[float]:
        steps = []
        while parent[key][0] is not None:
            prev, a = parent[key]
            steps.append(a)
            key = prev
        return steps[::-1]

    def decide(self, d_obs: float, v_obs: float) -> float:
        """The first step (m) of the plan from ``(d_obs, v_obs)``, or the shortest step."""
        p = self.plan(*check_observation(d_obs, v_obs))
        return p[0] if p else self.actions[0]

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """One fresh plan per observation: first steps (m), the shape of ``d_obs``."""
        d, v = check_observations(d_obs, v_obs)
        steps = [self.decide(a, b) for a, b in zip(d.ravel().tolist(), v.ravel().tolist(), strict=True)]
        return np.array(steps, dtype=float).reshape(d.shape)


def run_search(planner: SearchPlanner, velocity: VelocityProcess, n: int, cfg: FQLConfig = PAPER,
               uniforms: np.ndarray | None = None) -> np.ndarray:
    """Outcome codes ``(n,)`` of the search planner (replanning every step), one episode per row."""
    out, _ = run_policy(planner, n, planner.size, velocity, cfg, uniforms)
    return out


def search_constant(size: float, velocities: np.ndarray, cfg: FQLConfig = PAPER, **kwargs) -> np.ndarray:
    """Outcome codes of the search planner at each constant velocity (m/s)."""
    v = np.asarray(velocities, dtype=float)
    return run_search(SearchPlanner(size, cfg, **kwargs), ConstantVelocity(v), v.size, cfg)


def search_random(size: float, cfg: FQLConfig, uniforms: np.ndarray, base: float = 0.1,
                  amplitude: float = 0.1, **kwargs) -> np.ndarray:
    """Outcome codes of the search planner on the random-velocity trials ``uniforms``."""
    return run_search(SearchPlanner(size, cfg, **kwargs), NoisyVelocity(base, amplitude),
                      uniforms.shape[0], cfg, uniforms)


__all__ = ["SearchPlanner", "run_search", "search_constant", "search_random"]
