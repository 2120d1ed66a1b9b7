"""Two baselines on the paper's protocols (issue 5, part 2).

- :class:`SearchPlanner`: footstep planning by search over a discrete step set, in the manner
  of Kuffner et al. (2001) and Chestnutt et al. (2005): A* over sequences of steps, the
  obstacle's future positions predicted from ``v_obs`` as if it kept that velocity, a fresh
  plan at every double support of which only the first step is taken.
- Tabular Watkins Q-learning (:func:`train_tabular`) on a grid of cells over ``(d_obs,
  v_obs)``, with the paper's reward, episodes and training velocities, many agents in
  lock-step on :class:`fql.model.env.BatchStepOverEnv`, one :mod:`fql.model.seeding` stream per agent;
  :class:`TabularPlanner` and :func:`run_tabular` use the greedy tables.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fql.model.agent import pick_tied
from fql.model.config import PAPER, FQLConfig, check_obstacle_size
from fql.model.env import RUNNING, BatchStepOverEnv
from fql.model.policy import run_policy
from fql.model.seeding import DrawBuffer, generator, size_key
from fql.model.stats import summarize
from fql.model.train import agent_rows
from fql.model.velocity import ConstantVelocity, NoisyVelocity, UniformConstantVelocity, VelocityProcess
from fql.planners.tabular_kernel import train_tabular_kernel

# ---------------------------------------------------------------------------------------------
# search planner

GAP_QUANTUM = 1e-9  # m: predicted gaps equal to this resolution are one search node
MIN_MARGIN = 1e-9  # m: a last step must clear both crashes by more than this (no exact ties)


class SearchPlanner:
    """A* footstep search with a constant-velocity prediction of the obstacle.

    A node is the predicted gap ``g`` (m) between the front foot and the near side; with the
    velocity ``v`` predicted constant the future from a node depends on ``g`` only, so nodes
    are deduplicated by ``g`` (to ``GAP_QUANTUM``). From ``g`` a step ``a`` in ``actions``
    continues if ``a < g - v`` (new gap ``g - v - a``) and steps over if ``g > v`` and
    ``a > g - v + L`` (SPEC 1 with the predicted ``v``). Path cost: 1 per step, plus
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
        acts = tuple(sorted(float(a) for a in (cfg.actions if actions is None else actions)))
        if not acts or acts[0] <= 0:
            raise ValueError(f"actions={acts!r} is invalid: allowed one or more lengths > 0 m")
        if not (math.isfinite(clearance_weight) and clearance_weight >= 0):
            raise ValueError(f"clearance_weight={clearance_weight!r} is invalid: allowed >= 0")
        if max_expansions < 1:
            raise ValueError(f"max_expansions={max_expansions!r} is invalid: allowed >= 1")
        self.cfg = cfg
        self.actions = acts
        self.a_max = acts[-1]
        self.clearance_weight = float(clearance_weight)
        self.c_max = max((self.a_max - self.size) / 2.0, 1e-12)
        self.max_expansions = int(max_expansions)
        self.min_margin = float(min_margin)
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

    def decide_one(self, d_obs: float, v_obs: float) -> float:
        """The first step (m) of the plan from ``(d_obs, v_obs)``, or the shortest step."""
        p = self.plan(d_obs, v_obs)
        return p[0] if p else self.actions[0]

    def decide(self, rows: np.ndarray, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """For :func:`fql.model.policy.run_policy`: one plan per row, first steps (m)."""
        return np.array([self.decide_one(d, v) for d, v in zip(d_obs.tolist(), v_obs.tolist(),
                                                                  strict=True)])


def run_search(planner: SearchPlanner, velocity: VelocityProcess, n: int, cfg: FQLConfig = PAPER,
               uniforms: np.ndarray | None = None) -> np.ndarray:
    """Outcome codes ``(n,)`` of the search planner (replanning every step), one episode per row."""
    out, _ = run_policy(planner.decide, n, planner.size, velocity, cfg, uniforms)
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


# ---------------------------------------------------------------------------------------------
# tabular Q-learning

TABULAR_KEY = 1  # stream key of tabular Q-learning under the "baseline" purpose
DRAWS = 6  # per agent and step: explore-or-not, random action, tie-break, velocity, 2 for a reset


@dataclass(frozen=True)
class TabularGrid:
    """Cells over ``(d_obs, v_obs)``: ``n_d x n_v`` centres equally spaced over ``d_range`` (m)
    and ``v_range`` (m/s); a state falls in the cell of the nearest centres (clipped at the
    ends). ``(11, 6)`` over the FIS ranges gives one cell per fuzzy rule."""

    n_d: int = 11
    n_v: int = 6
    d_range: tuple[float, float] = (0.0, 2.5)
    v_range: tuple[float, float] = (0.0, 0.4)

    def __post_init__(self) -> None:
        for name in ("n_d", "n_v"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 2:
                raise ValueError(f"{name}={val!r} is invalid: allowed an integer >= 2")
        for name in ("d_range", "v_range"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
                raise ValueError(f"{name}={getattr(self, name)!r} is invalid: allowed (low, high), "
                                 "0 <= low < high")

    @classmethod
    def like_fis(cls, cfg: FQLConfig, refine: int = 1) -> TabularGrid:
        """The FIS centres of ``cfg`` (refined ``refine`` times: ``(n-1) refine + 1`` centres)."""
        return cls((cfg.d_sets - 1) * refine + 1, (cfg.v_sets - 1) * refine + 1,
                   tuple(cfg.d_range), tuple(cfg.v_range))

    @property
    def n_cells(self) -> int:
        return self.n_d * self.n_v

    @property
    def label(self) -> str:
        return f"{self.n_d}x{self.n_v}"

    def cell(self, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        """Cell index ``i_v * n_d + i_d`` of states (arrays of the same shape)."""
        def idx(x: np.ndarray, lo: float, hi: float, n: int) -> np.ndarray:
            p = np.rint((np.asarray(x, dtype=float) - lo) * ((n - 1) / (hi - lo)))
            return np.clip(p, 0, n - 1).astype(np.int64)

        return idx(v_obs, *self.v_range, self.n_v) * self.n_d + idx(d_obs, *self.d_range, self.n_d)


@dataclass
class TabularResult:
    """q-tables ``(n, cells, actions)`` of agents ``(sizes[i], seeds[i])`` on ``grid``."""

    q: np.ndarray
    sizes: np.ndarray
    seeds: np.ndarray
    grid: TabularGrid
    config: FQLConfig
    steps: np.ndarray


def tabular_generator(root: int, size: float, seed_index: int) -> np.random.Generator:
    """The stream of tabular agent ``seed_index`` for obstacle ``size`` (m)."""
    return generator(root, "baseline", TABULAR_KEY, size_key(size), seed_index)


def train_tabular(cfg: FQLConfig, sizes: np.ndarray, seed_indices: np.ndarray,
                  grid: TabularGrid | None = None, block: int = 512, compiled: bool = True
                  ) -> TabularResult:
    """Watkins Q-learning, one agent per ``(sizes[i], seed_indices[i])``, in lock-step.

    Per agent: ``cfg.episodes`` episodes, velocity ``U[train_v_low, train_v_high]`` constant in
    an episode, start gap ``cfg.initial_distance``; epsilon-greedy with ``cfg.p_greedy``
    (probability of the greedy action, ties broken at random), the paper's reward (eqs. 8-9),
    ``Q(c, a) += beta (r + gamma max_a' Q(c', a') - Q(c, a))`` with ``max Q = 0`` after a
    success or crash (bootstrapped from the pre-reset state on truncation). Its stream:
    :func:`tabular_generator` (the grid does not change the draws). The observation follows
    ``cfg.v_obs_mode``, the initial value ``cfg.q_init``; the FQL-only extras (schedules,
    traces, training noise) are not used. ``compiled`` (default) runs
    :func:`fql.planners.tabular_kernel.train_tabular_kernel` (bit-identical, agents over the
    default executor); ``False`` the numpy loop below.
    """
    sizes, seeds = agent_rows(sizes, seed_indices)
    grid = grid or TabularGrid.like_fis(cfg)
    n = sizes.size
    acts = np.asarray(cfg.actions, dtype=float)
    n_a = acts.size
    gens = [tabular_generator(cfg.seed, s, i) for s, i in zip(sizes, seeds, strict=True)]
    if compiled:
        q, steps = train_tabular_kernel(cfg, sizes, gens, (grid.n_d, grid.n_v, tuple(grid.d_range),
                                                            tuple(grid.v_range)))
        return TabularResult(q, sizes, seeds, grid, cfg, steps)
    env = BatchStepOverEnv(n, sizes, UniformConstantVelocity(cfg.train_v_low, cfg.train_v_high),
                           cfg.initial_distance, cfg.max_steps, cfg.v_obs_mode)
    first = np.array([g.random(2) for g in gens])
    env.reset_rows(np.arange(n), first[:, 0], first[:, 1])
    q = np.full((n, grid.n_cells, n_a), cfg.q_init)
    qf = q.reshape(-1)
    base = np.arange(n) * grid.n_cells
    a_off = np.arange(n_a)[:, None]
    p_greedy = cfg.p_greedy
    episodes = np.zeros(n, dtype=np.int64)
    steps = np.zeros(n, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    draws = DrawBuffer(gens, DRAWS, block)
    cell = base + grid.cell(env.x_obs - env.x_rob, env.v_obs)
    while active.any():
        u = draws.next()
        qa = qf[cell * n_a + a_off]  # (A, n)
        greedy = pick_tied(qa == qa.max(axis=0), u[2])
        rand = np.minimum((u[1] * n_a).astype(np.int64), n_a - 1)
        a = np.where(u[0] < p_greedy, greedy, rand)
        reward, outcome, truncated, _ = env.advance(acts[a], u[3])
        terminal = outcome != RUNNING
        ended = terminal | truncated
        cell_pre = base + grid.cell(env.x_obs - env.x_rob, env.v_obs)
        v_next = qf[cell_pre * n_a + a_off].max(axis=0)
        if not cfg.terminal_bootstrap:
            v_next = np.where(terminal, 0.0, v_next)
        idx = np.flatnonzero(ended)
        if idx.size:
            env.reset_rows(idx, u[4, idx], u[5, idx])
        flat = cell * n_a + a
        qf[flat] += np.where(active, cfg.beta * (reward + cfg.gamma * v_next - qf[flat]), 0.0)
        steps += active
        if idx.size:
            episodes[idx[active[idx]]] += 1
            active = episodes < cfg.episodes
            cell = base + grid.cell(env.x_obs - env.x_rob, env.v_obs)
        else:
            cell = cell_pre
    return TabularResult(q, sizes, seeds, grid, cfg, steps)


def greedy_steps(q: np.ndarray, cfg: FQLConfig) -> np.ndarray:
    """Step length (m) of each cell's best action, first best on ties: ``(..., cells)``."""
    return np.asarray(cfg.actions, dtype=float)[np.argmax(q, axis=-1)]


class TabularPlanner:
    """One greedy tabular agent: ``(d_obs, v_obs) -> step`` (m) by cell lookup."""

    def __init__(self, q: np.ndarray, grid: TabularGrid, cfg: FQLConfig = PAPER) -> None:
        self.grid = grid
        self.table = greedy_steps(q, cfg)
        self._rows = self.table.tolist()
        self._d = (grid.d_range[0], (grid.n_d - 1) / (grid.d_range[1] - grid.d_range[0]), grid.n_d)
        self._v = (grid.v_range[0], (grid.n_v - 1) / (grid.v_range[1] - grid.v_range[0]), grid.n_v)

    def decide_one(self, d_obs: float, v_obs: float) -> float:
        """One decision in plain Python (the latency the bench measures)."""
        lo, sc, n = self._d
        i_d = min(max(round((d_obs - lo) * sc), 0), n - 1)
        lo, sc, n = self._v
        i_v = min(max(round((v_obs - lo) * sc), 0), n - 1)
        return self._rows[i_v * self.grid.n_d + i_d]

    def decide(self, rows: np.ndarray, d_obs: np.ndarray, v_obs: np.ndarray) -> np.ndarray:
        return self.table[self.grid.cell(d_obs, v_obs)]


def run_tabular(q: np.ndarray, grid: TabularGrid, sizes: np.ndarray, velocity: VelocityProcess,
                cfg: FQLConfig, uniforms: np.ndarray | None = None) -> np.ndarray:
    """Outcome codes ``(n,)``: greedy table ``q[i] (cells, A)`` on episode ``i``."""
    tables = greedy_steps(np.asarray(q, dtype=float), cfg)
    flat = tables.reshape(-1)
    offset = np.arange(tables.shape[0]) * grid.n_cells

    def decide(rows: np.ndarray, d: np.ndarray, v: np.ndarray) -> np.ndarray:
        return flat[offset[rows] + grid.cell(d, v)]

    out, _ = run_policy(decide, tables.shape[0], sizes, velocity, cfg, uniforms)
    return out


def tabular_constant(q: np.ndarray, grid: TabularGrid, sizes: np.ndarray, velocities: np.ndarray,
                     cfg: FQLConfig) -> np.ndarray:
    """Outcome codes ``(n, m)``: agent ``q[i]`` with ``sizes[i]`` at each constant velocity."""
    q = np.asarray(q, dtype=float)
    vel = np.asarray(velocities, dtype=float)
    n, m = q.shape[0], vel.size
    rows = np.repeat(np.arange(n), m)
    out = run_tabular(q[rows], grid, np.asarray(sizes, dtype=float)[rows],
                      ConstantVelocity(np.tile(vel, n)), cfg)
    return out.reshape(n, m)


def tabular_random(q: np.ndarray, grid: TabularGrid, size: float, cfg: FQLConfig,
                   uniforms: np.ndarray, base: float = 0.1, amplitude: float = 0.1) -> np.ndarray:
    """Outcome codes ``(n, trials)`` of agents ``q (n, cells, A)`` on the random-velocity
    trials ``uniforms (trials, max_steps + 1)`` (common random numbers)."""
    q = np.asarray(q, dtype=float)
    n, m = q.shape[0], uniforms.shape[0]
    out = run_tabular(np.repeat(q, m, axis=0), grid, np.full(n * m, float(size)),
                      NoisyVelocity(base, amplitude), cfg, np.tile(uniforms, (n, 1)))
    return out.reshape(n, m)


__all__ = ["SearchPlanner", "TabularGrid", "TabularPlanner", "TabularResult", "greedy_steps",
           "run_search", "run_tabular", "search_constant", "search_random", "tabular_constant",
           "tabular_generator", "tabular_random", "train_tabular"]


# ---------------------------------------------------------------------------------------------
# tables and figure of notebook 08

def rate_row(protocol: str, size: float, planner: str, rates: np.ndarray | float) -> dict:
    """One row of the comparison: success rates (%) of one planner, one per seed (or one)."""
    x = np.atleast_1d(np.asarray(rates, dtype=float))
    s = summarize(x)
    return {"protocol": protocol, "L_obs (m)": float(size), "planner": planner, "n": s["n"],
            "mean (%)": s["mean"], "ci_low (%)": s["ci_low"] if x.size > 1 else s["mean"],
            "ci_high (%)": s["ci_high"] if x.size > 1 else s["mean"],
            "sd (points)": s["sd"] if x.size > 1 else 0.0, "min (%)": s["min"], "max (%)": s["max"]}


def wide_table(long: pd.DataFrame, protocol: str, paper: dict[float, float] | None = None) -> pd.DataFrame:
    """Sizes down, planners across: ``mean`` or ``mean [ci_low, ci_high]`` (%), and the paper."""
    g = long[long["protocol"] == protocol]
    order = list(dict.fromkeys(g["planner"]))
    rows = []
    for size in sorted(set(g["L_obs (m)"])):
        row = {"L_obs (m)": f"{size:g}"}
        for name in order:
            r = g[(g["L_obs (m)"] == size) & (g["planner"] == name)]
            if r.empty:
                row[name] = ""
                continue
            r = r.iloc[0]
            row[name] = (f"{r['mean (%)']:.1f}" if r["n"] == 1 else
                         f"{r['mean (%)']:.1f} [{r['ci_low (%)']:.1f}, {r['ci_high (%)']:.1f}]")
        if paper is not None:
            hit = [v for k, v in paper.items() if abs(k - size) < 1e-9]
            row["paper"] = f"{hit[0]:.1f}" if hit else ""
        rows.append(row)
    return pd.DataFrame(rows)


def plot_comparison(long: pd.DataFrame, paper: dict[str, dict[float, float]] | None = None):
    """Grouped bars of success (%) per size, one panel per protocol; whiskers = 95% CI over
    seeds; the paper's values as stars."""
    import matplotlib.pyplot as plt

    protocols = list(dict.fromkeys(long["protocol"]))
    fig, axes = plt.subplots(len(protocols), 1, figsize=(8.5, 3.4 * len(protocols)), squeeze=False)
    for ax, prot in zip(axes[:, 0], protocols, strict=True):
        g = long[long["protocol"] == prot]
        names = list(dict.fromkeys(g["planner"]))
        sizes = sorted(set(g["L_obs (m)"]))
        width = 0.8 / len(names)
        for j, name in enumerate(names):
            r = g[g["planner"] == name].set_index("L_obs (m)").reindex(sizes)
            x = np.arange(len(sizes)) + (j - (len(names) - 1) / 2) * width
            err = np.vstack([r["mean (%)"] - r["ci_low (%)"], r["ci_high (%)"] - r["mean (%)"]])
            ax.bar(x, r["mean (%)"], width, yerr=np.nan_to_num(err), capsize=2, label=name)
        if paper and prot in paper:
            xs = [i for i, s in enumerate(sizes) if any(abs(s - k) < 1e-9 for k in paper[prot])]
            ys = [next(v for k, v in paper[prot].items() if abs(sizes[i] - k) < 1e-9) for i in xs]
            ax.plot(xs, ys, "*", ms=13, color="#d62728", mec="k", label="paper", zorder=5)
        ax.set_xticks(np.arange(len(sizes)), [f"{s:g}" for s in sizes])
        ax.set_xlabel("obstacle size $L_{obs}$ (m)")
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(0, 132)
        ax.set_yticks(np.arange(0, 101, 20))
        ax.set_title(prot, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7, ncol=4, loc="upper center")
    fig.tight_layout()
    return fig


__all__ += ["plot_comparison", "rate_row", "wide_table"]
