"""Notebook 08's comparison: the bound, the DP policy, the paper-preset FQL agents, the A*
search planner and tabular Q-learning on the paper's two protocols (SPEC 5).

Each function returns rows for :func:`rate_row` tables (success rates in %;
obstacle sizes in m, velocities in m/s): one row per protocol, obstacle size and planner, so
the notebook only concatenates them, writes the tables and plots. Protocol 1 is Table 1's
constant test velocities, protocol 2 Table 3's ``v_k = base + U[-a, a]`` on trials shared by
every planner (common random numbers, :func:`fql.model.protocols.random_velocity_uniforms`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.config import FQLConfig
from fql.model.env import SUCCESS
from fql.model.protocols import TrainedAgents, evaluate_agents, random_velocity_trials, success_rate
from fql.model.stats import summarize_rates
from fql.planners.bound import feasible_continuous, feasible_discrete
from fql.planners.dp import DPPolicy
from fql.planners.search import search_constant, search_random
from fql.planners.tabular import TabularGrid, tabular_constant, tabular_random, train_tabular


def protocol_labels(n_velocities: int, base: float, amplitude: float, n_trials: int) -> tuple[str, str]:
    """The two protocols' names in the tables: constant velocity (``n_velocities`` test
    velocities) and random velocity ``v_k = base + U[-amplitude, amplitude]`` (m/s) over
    ``n_trials`` trials."""
    return (f"constant velocity ({n_velocities} test velocities)",
            f"random velocity v_k = {base:g} + U[-{amplitude:g}, {amplitude:g}] ({n_trials} trials)")


def planner_rows(agents: TrainedAgents, cfg: FQLConfig, velocities: np.ndarray, uniforms: np.ndarray,
                 dp_best: Mapping[float, tuple[DPPolicy, Mapping[str, Any]]], labels: tuple[str, str],
                 base: float = 0.1, amplitude: float = 0.1, clearance_weight: float = 0.5
                 ) -> tuple[list[dict], dict[float, bool]]:
    """Rows of the bound (discrete and continuous steps), the FQL ``agents`` and the A* search
    at the constant test ``velocities`` (m/s), then of the DP optimum (predicted), the DP
    policy, the FQL agents and the A* search on the random-velocity trials ``uniforms``
    ``(n_trials, max_steps + 1)``, per size of ``agents.sizes`` (m).

    ``dp_best[size]`` is ``(policy, convergence row)`` of the finest DP grid (notebook 08's
    :func:`fql.planners.dp.dp_convergence`; its ``"<n_trials> trials (%)"`` column is the policy's rate
    on the same trials). ``labels`` is :func:`protocol_labels`. Also returns, per size, whether
    the search planner succeeds at exactly the velocities the discrete bound allows.
    """
    const_label, random_label = labels
    n_trials = int(uniforms.shape[0])
    fql_name = f"FQL (paper preset, {agents.seeds.size} seeds)"
    fql_const = success_rate(evaluate_agents(agents.q, agents.sizes, cfg))  # (sizes, seeds)
    rows, search_exact = [], {}
    for i, size in enumerate(agents.sizes):
        discrete = feasible_discrete(velocities, size, cfg)
        rows.append(rate_row(const_label, size, "bound, discrete steps", 100 * discrete.mean()))
        rows.append(rate_row(const_label, size, "bound, continuous steps",
                             100 * feasible_continuous(velocities, size, cfg).mean()))
        rows.append(rate_row(const_label, size, fql_name, fql_const[i]))
        out = search_constant(size, velocities, cfg, clearance_weight=clearance_weight)
        search_exact[size] = bool(np.array_equal(out == SUCCESS, discrete))
        rows.append(rate_row(const_label, size, "A* search", success_rate(out)))
        p, r = dp_best[size]
        rows.append(rate_row(random_label, size, "DP optimum (predicted)", 100 * p.success_probability))
        rows.append(rate_row(random_label, size, "DP policy", r[f"{n_trials} trials (%)"]))
        fql_rand = success_rate(random_velocity_trials(agents.q[i], size, cfg, base, amplitude, n_trials))
        rows.append(rate_row(random_label, size, fql_name, fql_rand))
        rows.append(rate_row(random_label, size, "A* search",
                             success_rate(search_random(size, cfg, uniforms, base, amplitude,
                                                        clearance_weight=clearance_weight))))
    return rows, search_exact


def tabular_rows(cfg: FQLConfig, grids: Sequence[TabularGrid], n_seeds: int, velocities: np.ndarray,
                 uniforms: np.ndarray, labels: tuple[str, str], base: float = 0.1,
                 amplitude: float = 0.1) -> list[dict]:
    """Train tabular Q-learning (:func:`fql.planners.tabular.train_tabular`, seed indices
    ``0..n_seeds-1`` per size of ``cfg.obstacle_sizes``) on each grid and test it on both
    protocols: per grid and size, a constant-velocity row (``velocities``, m/s) and a
    random-velocity row (trials ``uniforms``, ``v_k = base + U[-amplitude, amplitude]`` m/s),
    success rates (%) over the seeds. ``labels`` is :func:`protocol_labels`."""
    const_label, random_label = labels
    sizes = cfg.obstacle_sizes
    seeds = np.arange(n_seeds)
    rows = []
    for grid in grids:
        res = train_tabular(cfg, np.repeat(sizes, seeds.size), np.tile(seeds, len(sizes)), grid)
        q = res.q.reshape(len(sizes), seeds.size, grid.n_cells, -1)
        for i, size in enumerate(sizes):
            const = success_rate(tabular_constant(q[i], grid, np.full(seeds.size, size), velocities, cfg))
            rand = success_rate(tabular_random(q[i], grid, size, cfg, uniforms, base, amplitude))
            name = f"tabular Q {grid.label} ({seeds.size} seeds)"
            rows.append(rate_row(const_label, size, name, const))
            rows.append(rate_row(random_label, size, name, rand))
    return rows


def rate_row(protocol: str, size: float, planner: str, rates: np.ndarray | float) -> dict:
    """One row of the comparison: success rates (%) of one planner, one per seed (or one)."""
    x = np.atleast_1d(np.asarray(rates, dtype=float))
    s = summarize_rates(x)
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
            hit = checks.value_at_size(paper, size)
            row["paper"] = f"{hit:.1f}" if np.isfinite(hit) else ""
        rows.append(row)
    return pd.DataFrame(rows)


__all__ = ["planner_rows", "protocol_labels", "rate_row", "tabular_rows", "wide_table"]
