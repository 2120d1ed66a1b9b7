"""Notebook 08's comparison: the bound, the DP policy, the paper-preset FQL agents, the A*
search planner and tabular Q-learning on the paper's two protocols (docs/model.md §5).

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
from fql.planners.bound import feasible_continuous, feasible_discrete
from fql.planners.dp import DPPolicy
from fql.planners.search import search_constant, search_random
from fql.planners.tabular import TabularGrid, tabular_constant, tabular_random, train_tabular
from fql.studies.stats import summarize_rates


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


# ---- notebook 08's report section -------------------------------------------------------------
HEADING = "## Beyond the paper: the bound and the baselines"


def bound_text(cfg: FQLConfig, velocities: np.ndarray, bound_md: str,
               paper: Mapping[float, float]) -> str:
    """The report's paragraphs on the exact bound at constant velocity (docs/model.md §8.2):
    the method, ``bound_md`` (the bound's Markdown table) and which sizes lose velocities with
    the discrete step lengths. ``paper`` is the paper's Table 1 (success % per size, m)."""
    sizes = cfg.obstacle_sizes
    paper_text = " / ".join(f"{paper[s]:.1f}" for s in sorted(paper))
    lost = [f"{s:g}" for s in sizes if not feasible_discrete(velocities, s, cfg).all()]
    lost_text = (f"With the discrete lengths only L_obs = {', '.join(lost)} m "
                 f"{'loses' if len(lost) == 1 else 'lose'} velocities" if lost
                 else "The discrete lengths lose no velocity")
    return f"""**The bound at constant velocity.** Whether any step sequence from d_obs = \
{cfg.initial_distance:g} m
steps over the obstacle, decided exactly (`fql.planners.bound`): with `X = 2.5 - n v` the near side after
step `n`, a success at step `n` needs a sum `S` of the first `n - 1` steps with
`X + L - 0.5 < S < X`; continuous steps reach every `S` in `[0.1 (n-1), 0.5 (n-1)]`, discrete steps
the exact sums of `n - 1` lengths in {{0.1, ..., 0.5}}. Success rate on the {velocities.size} test velocities
(the best any planner can do; the paper's FQL beside it in the last table):

{bound_md}

The paper's Table 1 ({paper_text} % for L_obs = 0.1 / 0.2 / 0.3 / 0.4 m) is far below what the model
permits. {lost_text}; with steps in tenths of a metre a size below 0.4 m never loses one, and
0.4 m only at exact ties (the last gap would have to lie strictly inside an interval of width
0.1 m whose ends sit on the 0.1 m lattice of reachable gaps, e.g. v = 0 or v = 0.4 m/s).
"""


def dp_text(convergence: pd.DataFrame, dp_best: Mapping[float, tuple[DPPolicy, Mapping[str, Any]]],
            conv_md: str, check_md: str, n_trials: int, check_trials: int, base: float,
            amplitude: float, paper_random: float) -> str:
    """The report's paragraphs on the DP optimum against ``v_k = base + U[-amplitude,
    amplitude]`` m/s (docs/model.md §8.3): the grid convergence (``convergence`` and its
    Markdown ``conv_md``), the check on ``check_trials`` more trials (``check_md``) and the
    optimum for the smallest obstacle beside the paper's ``paper_random`` (%)."""
    finest = convergence.groupby("L_obs (m)").tail(2)
    last_change = finest.groupby("L_obs (m)")["change of predicted (points)"].max().max()
    p01, r01 = dp_best[min(dp_best, key=lambda s: abs(s - 0.1))]
    table3_model = abs(base - 0.1) < 1e-12 and abs(amplitude - 0.1) < 1e-12
    why01 = (" from a gap in [0.2, 0.4] m a 0.5 m step succeeds for every velocity in (0, 0.2) m/s, "
             "and such a gap can always be prepared, so an optimal planner never fails."
             if table3_model else "")
    return f"""**The best planner against the random velocity** `v_k = {base:g} + U[-{amplitude:g}, \
{amplitude:g}]` m/s,
by value iteration over the gap (the observed `v_obs` is independent of the coming velocity, so it
carries no information: the optimal policy depends on the gap only, `fql.planners.dp`). Predicted success
probability and the policy's success on the same {n_trials} trials every planner is tested on
(common random numbers), for each grid of gaps x step lengths; between the two finest grids the
prediction moves by at most {last_change:.3f} points:

{conv_md}

On the {n_trials} trials a success rate has a binomial standard error of up to \
{50 / np.sqrt(n_trials):.1f} points, so the
trial column scatters around the prediction; the finest grid's policy against {check_trials} more
trials (its own stream) reproduces the prediction:

{check_md}

![DP value](figures/08_dp_value.png)

For `L_obs = 0.1 m` the optimum is {100 * p01.success_probability:.2f} % (predicted;
{r01[f"{n_trials} trials (%)"]:.1f} % on the trials; the paper's FQL: about {paper_random:g} %):{why01}
"""


def baselines_text(cfg: FQLConfig, grids: Sequence[TabularGrid], tabular_seeds: int,
                   clearance_weight: float, search_exact: Mapping[float, bool], const_md: str,
                   rand_md: str, n_trials: int) -> str:
    """The report's paragraphs on the A* search (docs/model.md §8.4) and tabular Q-learning
    (§8.5) beside the FQL agents: the settings, both protocols' Markdown tables ``const_md`` and
    ``rand_md``, and whether the search matches the discrete bound (``search_exact`` per size,
    from :func:`planner_rows`)."""
    grid_text = ", ".join(f"{g.label}" for g in grids)
    exact_text = ("it succeeds at exactly the velocities the discrete bound allows, at every size"
                  if all(search_exact.values()) else
                  "it differs from the discrete bound at L_obs = "
                  + ", ".join(f"{s:g}" for s, ok in search_exact.items() if not ok) + " m")
    return f"""**Baselines, same protocols.** A* footstep search over the 5 step lengths with the obstacle's
future predicted from `v_obs` at constant velocity, replanned at every double support (fewest
steps, then the widest margin of the last step; clearance weight {clearance_weight:g}); tabular
Watkins Q-learning on grids of {grid_text} cells over (d_obs, v_obs) with the paper's reward,
{cfg.episodes} episodes, training velocities U[{cfg.train_v_low:g}, {cfg.train_v_high:g}] m/s, beta \
= {cfg.beta:g},
gamma = {cfg.gamma:g}, P(greedy) = {cfg.p_greedy:g}, {tabular_seeds} seeds per size; the FQL agents \
are the shared
paper-preset agents. Learned planners: mean over seeds [95% CI]. Constant velocity, success rate (%):

{const_md}

Random velocity, success rate (%) on the {n_trials} common trials (the paper reports only `L_obs = 0.1 m`):

{rand_md}

![baselines](figures/08_baselines.png)

Every row with its seed statistics (sd, min, max): `tables/08_baselines_long.csv`. At constant
velocity the search planner's prediction is exact and {exact_text} (a last step must clear both
crashes by more than 1e-9 m, so it never rests on floating-point rounding at a tie); against the
random velocity its constant-velocity prediction is wrong at every step. Per-decision times:
`make bench` (`bench/bench_baselines.py`).
"""


def report_section(*paragraphs: str) -> str:
    """Notebook 08's report section: :data:`HEADING` and the paragraphs, blank-line separated."""
    return "\n".join([HEADING + "\n", *paragraphs])


__all__ = ["HEADING", "baselines_text", "bound_text", "dp_text", "planner_rows", "protocol_labels",
           "rate_row", "report_section", "tabular_rows", "wide_table"]


# ---- the deep-RL example (examples/sb3_baselines.py) beside these planners -------------------
DEEP_RL_BEST = "best possible (the bound; the DP policy)"


def _rate_text(x: Any) -> str:
    """A success rate (%) with one decimal, a whole number without it; text cells as they are."""
    return f"{float(x):.1f}".removesuffix(".0") if isinstance(x, (int, float, np.number)) else str(x)


def _spread(rates: pd.Series) -> str:
    """Success rates (%) over seeds as ``mean (min-max)``, or the one rate of one seed."""
    if len(rates) == 1:
        return _rate_text(rates.iloc[0])
    return f"{_rate_text(rates.mean())} ({_rate_text(rates.min())}-{_rate_text(rates.max())})"


def deep_rl_table(rows: pd.DataFrame, constant: pd.DataFrame, random: pd.DataFrame) -> pd.DataFrame:
    """Per protocol and obstacle size, each learner of the deep-RL example's ``rows`` (columns
    ``learner``, ``L_obs (m)``, ``seed``, ``steps``, ``constant velocity (%)`` and ``random
    velocity (%)``) as mean (range) over its seeds, beside the FQL and tabular Q columns of
    notebook 08's tables ``constant`` and ``random`` (:func:`wide_table`) and the best possible
    rate: the discrete bound at constant velocity, the DP policy at random velocity."""
    protocols = (("constant (Table 1's velocities)", "constant velocity (%)", constant,
                  "bound, discrete steps"),
                 ("random (Table 3's trials)", "random velocity (%)", random, "DP policy"))
    out = []
    for label, rate, suite, best in protocols:
        suite = suite.set_index(suite["L_obs (m)"].round(6))
        fixed = [(c, c) for c in suite.columns if c.startswith(("FQL", "tabular Q"))]
        for size in sorted(rows["L_obs (m)"].unique()):
            row = {"protocol": label, "L_obs (m)": f"{size:g}"}
            for learner, agents in rows[np.isclose(rows["L_obs (m)"], size)].groupby("learner"):
                steps = " / ".join(f"{s:,}" for s in sorted(agents["steps"].unique()))
                n = agents["seed"].nunique()
                row[f"{learner} ({n} seed{'s' * (n > 1)}, {steps} steps)"] = _spread(agents[rate])
            for col, name in [*fixed, (best, DEEP_RL_BEST)]:
                row[name] = _rate_text(suite[col].get(round(float(size), 6), "–"))
            out.append(row)
    return pd.DataFrame(out).fillna("–")
