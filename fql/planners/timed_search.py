"""A* footstep search over (length, duration) pairs (docs/model.md §9).

As :class:`fql.planners.search.SearchPlanner`, with every action a pair ``(a, T)`` of a
candidate length (m) and duration (s): a node is the predicted gap ``g`` (m), the obstacle
predicted to keep the velocity ``v = v_obs``. From ``g`` an action continues if ``a < g - v T``
(new gap ``g - v T - a``) and steps over if ``g > v T`` and ``a > g - v T + L``. Path cost: 1
per step, plus ``clearance_weight * (1 - c / c_max)`` on the last step, where ``c = min(g - v
T, a - (g - v T + L)) / T`` is the margin of the last step in m/s of velocity error (the
obstacle's position error after a step of duration ``T`` is the velocity error times ``T``)
and ``c_max = (max(a) - L) / (2 T_min)`` its largest value. So the plan has the fewest steps
and, among those, the widest velocity margin. Heuristic: each step shortens the gap by at most
``max(a) + v max(T)``, a lower bound on the steps left, so A* returns an optimal plan. With the
single duration 1 s it is the one-duration search planner, decision for decision.

Decisions run compiled (:mod:`fql.planners.timed_search_kernel`); :meth:`TimedSearchPlanner.plan`
and :meth:`TimedSearchPlanner.decide_python` are the same search in Python, the second engine
the compiled one is tested against (decision for decision).
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from fql.model.config import PAPER, FQLConfig, check_obstacle_size
from fql.model.env import DURATIONS, check_duration_set
from fql.model.policy import run_policy
from fql.model.velocity import ConstantVelocity, NoisyVelocity
from fql.planners.search import GAP_QUANTUM, MIN_MARGIN
from fql.planners.timed_search_kernel import first_actions


class TimedSearchPlanner:
    """A* over ``(length, duration)`` pairs with a constant-velocity prediction."""

    def __init__(self, size: float, cfg: FQLConfig = PAPER, durations: tuple[float, ...] = DURATIONS,
                 clearance_weight: float = 0.5, max_expansions: int = 200_000,
                 min_margin: float = MIN_MARGIN) -> None:
        self.size = check_obstacle_size(size, "size")
        self.lengths = tuple(sorted(float(a) for a in cfg.actions))
        self.durations = check_duration_set(durations)
        if not (math.isfinite(clearance_weight) and clearance_weight >= 0):
            raise ValueError(f"clearance_weight={clearance_weight!r} is invalid: allowed >= 0")
        self.a_max = self.lengths[-1]
        self.t_min, self.t_max = self.durations[0], self.durations[-1]
        self.clearance_weight = float(clearance_weight)
        self.c_max = max((self.a_max - self.size) / 2.0, 1e-12) / self.t_min
        self.max_expansions = int(max_expansions)
        self.min_margin = float(min_margin)

    def _finish(self, g: float, v: float) -> tuple[float, float, float] | None:
        """Best last step from gap ``g``: ``(length, duration, margin in m/s)`` or ``None``."""
        best = None
        for t in self.durations:
            stance = g - v * t
            if stance <= self.min_margin:
                continue
            for a in self.lengths:
                land = a - (stance + self.size)
                if land > self.min_margin:
                    c = min(stance, land) / t
                    if best is None or c > best[2]:
                        best = (a, t, c)
        return best

    def _h(self, g: float, v: float) -> float:
        reach = self.a_max + v * self.t_max - self.size
        if g < reach:
            return 1.0
        return 1.0 + math.floor((g - reach) / (self.a_max + v * self.t_max)) + 1.0

    def plan(self, d_obs: float, v_obs: float) -> list[tuple[float, float]] | None:
        """The optimal sequence of ``(length, duration)`` from ``d_obs`` (m) at ``v_obs`` (m/s)."""
        v = float(v_obs)
        w, c_max = self.clearance_weight, self.c_max
        start = float(d_obs)
        key0 = round(start / GAP_QUANTUM)
        gaps, cost, parent = {key0: start}, {key0: 0.0}, {key0: (None, None)}
        heap = [(self._h(start, v), 0, 0, key0)]
        counter, closed, goal, expansions = 0, set(), {}, 0
        while heap:
            _, kind, _, key = heapq.heappop(heap)
            if kind == 1:
                steps = []
                k = key
                while parent[k][0] is not None:
                    steps.append(parent[k][1])
                    k = parent[k][0]
                a, t, _ = goal[key]
                return steps[::-1] + [(a, t)]
            if key in closed:
                continue
            closed.add(key)
            expansions += 1
            if expansions > self.max_expansions:
                break
            g, k = gaps[key], cost[key]
            fin = self._finish(g, v)
            if fin is not None:
                goal[key] = fin
                counter += 1
                heapq.heappush(heap, (k + 1.0 + w * (1.0 - fin[2] / c_max), 1, counter, key))
            for t in self.durations:
                for a in self.lengths:
                    g2 = g - v * t - a
                    if g2 <= 0:
                        break
                    key2 = round(g2 / GAP_QUANTUM)
                    if key2 in closed or cost.get(key2, math.inf) <= k + 1.0:
                        continue
                    gaps[key2], cost[key2], parent[key2] = g2, k + 1.0, (key, (a, t))
                    counter += 1
                    heapq.heappush(heap, (k + 1.0 + self._h(g2, v), 0, counter, key2))
        return None

    def _fallback(self) -> tuple[float, float]:
        """The shortest step of 1 s (or of the candidate nearest 1 s), when no plan exists."""
        return self.lengths[0], min(self.durations, key=lambda t: (abs(t - 1.0), t))

    def decide_python(self, d_obs: float, v_obs: float) -> tuple[float, float]:
        """:meth:`decide` from :meth:`plan` in Python (the second engine)."""
        p = self.plan(d_obs, v_obs)
        if p:
            return p[0]
        return self._fallback()

    def decide(self, d_obs: float, v_obs: float) -> tuple[float, float]:
        """The first ``(length, duration)`` of the plan, or the shortest step of 1 s (or of
        the candidate nearest 1 s) when no plan exists (compiled)."""
        s, t = self.decide_batch(np.array([float(d_obs)]), np.array([float(v_obs)]))
        return float(s[0]), float(t[0])

    def decide_batch(self, d_obs: np.ndarray, v_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step lengths (m) and durations (s) at many states (as :meth:`decide`; compiled)."""
        d = np.asarray(d_obs, dtype=float).ravel()
        v = np.asarray(v_obs, dtype=float).ravel()
        lengths, durations = np.array(self.lengths), np.array(self.durations)
        ia, it = first_actions(d, v, lengths, durations, self.size, self.clearance_weight, self.c_max,
                               self.max_expansions, self.min_margin, GAP_QUANTUM)
        none = ia < 0
        fallback = self._fallback()
        s = np.where(none, fallback[0], lengths[np.maximum(ia, 0)])
        t = np.where(none, fallback[1], durations[np.maximum(it, 0)])
        return s, t


def timed_search_constant(size: float, velocities: np.ndarray, cfg: FQLConfig = PAPER,
                          durations: tuple[float, ...] = DURATIONS, **kwargs) -> np.ndarray:
    """Outcome codes of the planner (replanning every step) at each constant velocity (m/s)."""
    v = np.asarray(velocities, dtype=float)
    planner = TimedSearchPlanner(size, cfg, durations, **kwargs)
    out, _ = run_policy(lambda rows, d, v: planner.decide_batch(d, v), v.size, size,
                        ConstantVelocity(v), cfg)
    return out


def timed_search_random(size: float, cfg: FQLConfig, uniforms: np.ndarray, base: float = 0.1,
                        amplitude: float = 0.1, durations: tuple[float, ...] = DURATIONS,
                        **kwargs) -> np.ndarray:
    """Outcome codes of the planner on the random-velocity trials ``uniforms``."""
    planner = TimedSearchPlanner(size, cfg, durations, **kwargs)
    out, _ = run_policy(lambda rows, d, v: planner.decide_batch(d, v), uniforms.shape[0], size,
                        NoisyVelocity(base, amplitude), cfg, uniforms)
    return out


__all__ = ["TimedSearchPlanner", "timed_search_constant", "timed_search_random"]
