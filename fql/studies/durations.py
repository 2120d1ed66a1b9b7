"""Notebook 12's computations: what choosing each step's duration buys (the duration axis of
docs/model.md §1.2 and §4.2).

Every planner is run on the paper's two protocols (docs/model.md §5: the constant test
velocities; the random velocity ``v_k = base + U[-a, a]`` m/s on the trials shared by every
planner), once with every step lasting 1 s (the paper's model, bit for bit) and once choosing
the duration among the candidates. The functions return long tables, one row per protocol,
obstacle size (m), planner and duration setting, with success rates (%) summarised over seeds
(:func:`fql.studies.stats.summarize`); the notebook concatenates, writes and plots them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.config import FQLConfig
from fql.model.env import DURATIONS, T_MAX, T_MIN
from fql.model.policy import GreedyPlanner
from fql.model.protocols import (
    TrainedAgents,
    evaluate_agents,
    random_velocity_trials,
    success_rate,
    trace_episode,
    train_agents,
)
from fql.model.velocity import NoisyVelocity
from fql.planners.bound import feasible_continuous, feasible_discrete
from fql.planners.dp import DPPolicy, dp_check, simulate_dp, solve_dp
from fql.planners.search import search_constant, search_random
from fql.planners.tabular import TabularGrid, tabular_constant, tabular_random, train_tabular
from fql.runtime.seeding import generator
from fql.storage.paths import Paths
from fql.storage.store import load_or_train
from fql.studies.experiments import check_dp_grid
from fql.studies.stats import summarize
from fql.studies.variants import FINAL_CONSTANT, improved_config

CONSTANT, RANDOM = "constant", "random"  # protocol keys of the long tables
NO, YES = "T = 1 s", "T chosen"  # the duration column's two values
ONE_SECOND, CANDIDATES = "T = 1 s", "5 candidates"  # the DP's duration sets compared


@dataclass(frozen=True)
class Plan:
    """Notebook 12's budget and protocols (its parameters, checked; :func:`plan`): the
    random-velocity trials and the DP check's fresh trials, the random velocity ``base +
    U[-amplitude, amplitude]`` m/s, the DP grid ``(gap nodes, lengths)`` and the number of
    evenly spread durations it is also solved with, the training episodes of each learner,
    the goal (points below the DP policy) and the candidate durations (s)."""

    n_trials: int = 1000
    check_trials: int = 10_000
    base: float = 0.1
    amplitude: float = 0.1
    dp_grid: tuple[int, int] = (2001, 161)
    dp_fine_durations: int = 17
    episodes_paper: int = 10_000
    episodes_improved: int = 50_000
    episodes_random: int = 100_000
    tabular_episodes: int = 2000
    goal: float = 2.0
    durations: tuple[float, ...] = DURATIONS

    @property
    def fine_durations(self) -> tuple[float, ...]:
        """The DP's finer duration set: ``dp_fine_durations`` durations evenly over [T_MIN,
        T_MAX] s (rounded to 1e-6 s)."""
        return tuple(float(t) for t in np.round(np.linspace(T_MIN, T_MAX, self.dp_fine_durations), 6))

    @property
    def duration_sets(self) -> dict[str, tuple[float, ...]]:
        """The DP's duration sets by name: 1 s, the candidates, the finer set."""
        fine = self.fine_durations
        return {ONE_SECOND: (1.0,), CANDIDATES: self.durations, f"{len(fine)} durations": fine}


QUICK_PLAN = {"episodes_paper": 100, "episodes_improved": 100, "episodes_random": 150,
              "tabular_episodes": 100, "n_trials": 100, "check_trials": 500,
              "dp_grid": (251, 41), "dp_fine_durations": 5}  # a smoke test in seconds


def plan(quick: bool = False, **params) -> Plan:
    """The notebook's parameters as a :class:`Plan`, each checked (``ValueError`` naming it);
    in quick mode :data:`QUICK_PLAN` replaces the budget."""
    for name in ("n_trials", "check_trials", "dp_fine_durations", "episodes_paper",
                 "episodes_improved", "episodes_random", "tabular_episodes"):
        if name in params:
            params[name] = checks.positive_int(params[name], name)
    if "dp_grid" in params:
        params["dp_grid"] = tuple(check_dp_grid(params["dp_grid"], "dp_grid"))
    if "goal" in params:
        params["goal"] = checks.number(params["goal"], "goal", low=0.0, unit="percentage points")
    out = Plan(**{**params, **(QUICK_PLAN if quick else {})})
    NoisyVelocity(out.base, out.amplitude)  # validates the velocity model
    return out


def durations_text(durations: Sequence[float]) -> str:
    return "{" + ", ".join(f"{t:g}" for t in durations) + "} s"


def _row(protocol: str, size: float, planner: str, control: str, rates, detail: str = "") -> dict:
    x = np.atleast_1d(np.asarray(rates, dtype=float))
    s = summarize(x)
    one = x.size == 1
    return {"protocol": protocol, "L_obs (m)": float(size), "planner": planner, "duration": control,
            "detail": detail, "n": s["n"], "mean (%)": s["mean"],
            "ci_low (%)": s["mean"] if one else s["ci_low"],
            "ci_high (%)": s["mean"] if one else s["ci_high"],
            "sd (points)": 0.0 if one else s["sd"], "min (%)": s["min"], "max (%)": s["max"]}


# ---- the exact bound -------------------------------------------------------------------------
def bound_rows(cfg: FQLConfig, velocities: np.ndarray, durations: tuple[float, ...] = DURATIONS
               ) -> list[dict]:
    """The constant-velocity bound per size: continuous (s, T) and the discrete candidates,
    with T = 1 s and with T chosen (continuous in [min, max] of ``durations``, or from them)."""
    rows = []
    lo, hi = min(durations), max(durations)
    for size in cfg.obstacle_sizes:
        for name, fixed, chosen in (
                ("bound, continuous steps",
                 feasible_continuous(velocities, size, cfg, duration_range=(1.0, 1.0)),
                 feasible_continuous(velocities, size, cfg, duration_range=(lo, hi))),
                ("bound, discrete steps",
                 feasible_discrete(velocities, size, cfg, durations=(1.0,)),
                 feasible_discrete(velocities, size, cfg, durations=durations))):
            rows.append(_row(CONSTANT, size, name, NO, 100 * fixed.mean()))
            detail = f"T in [{lo:g}, {hi:g}] s" if "continuous" in name else durations_text(durations)
            rows.append(_row(CONSTANT, size, name, YES, 100 * chosen.mean(), detail))
    return rows


# ---- dynamic programming ---------------------------------------------------------------------
def dp_study(cfg: FQLConfig, pl: Plan, uniforms: np.ndarray
             ) -> tuple[dict[tuple[str, float], DPPolicy], list[dict], pd.DataFrame,
                        pd.DataFrame]:
    """The DP optimum with each duration set of ``pl``: the policies by (set, size), their
    rows on the trials ``uniforms`` (:func:`dp_rows`), the gain table (:func:`dp_gain`) and the
    check of the predictions against ``pl.check_trials`` fresh trials (their own stream)."""
    dps = solve_dps(cfg, pl.dp_grid, pl.duration_sets, pl.base, pl.amplitude)
    rows = dp_rows(cfg, dps, uniforms, ONE_SECOND, CANDIDATES)
    names = [n for n in pl.duration_sets if n != ONE_SECOND]
    gain = dp_gain(dps, cfg.obstacle_sizes, ONE_SECOND, names, pd.DataFrame(rows))
    fresh = generator(cfg.seed, "dp", 12).random((pl.check_trials, cfg.max_steps + 1))
    check = pd.DataFrame([dp_check(dps[(k, s)], cfg, fresh, True) for k in (ONE_SECOND, CANDIDATES)
                          for s in cfg.obstacle_sizes])
    return dps, rows, gain, check


def solve_dps(cfg: FQLConfig, grid: tuple[int, int], duration_sets: dict[str, tuple[float, ...]],
              base: float, amplitude: float) -> dict[tuple[str, float], DPPolicy]:
    """The DP policy per (duration-set name, size) on the grid ``(gap nodes, lengths)``."""
    return {(name, size): solve_dp(size, base, amplitude, cfg, grid[0], grid[1], durations=t)
            for name, t in duration_sets.items() for size in cfg.obstacle_sizes}


def dp_rows(cfg: FQLConfig, dps: dict[tuple[str, float], DPPolicy], uniforms: np.ndarray,
            fixed: str, chosen: str) -> list[dict]:
    """Rows of the DP optimum (predicted) and of the DP policy on the trials ``uniforms``."""
    rows = []
    for size in cfg.obstacle_sizes:
        for key, control in ((fixed, NO), (chosen, YES)):
            p = dps[(key, size)]
            detail = durations_text(p.durations)
            rows.append(_row(RANDOM, size, "DP optimum (predicted)", control,
                             100 * p.success_probability, detail))
            rows.append(_row(RANDOM, size, "DP policy", control,
                             success_rate(simulate_dp(p, cfg, uniforms)), detail))
    return rows


def dp_gain(dps: dict[tuple[str, float], DPPolicy], sizes: Sequence[float], fixed: str,
            names: Sequence[str], sim: pd.DataFrame) -> pd.DataFrame:
    """Per size: the predicted DP optimum with T = 1 s and with each duration set of ``names``
    (%), the gain over T = 1 s (points), and the DP policies' rates on the common trials
    (``sim``: rows of :func:`dp_rows`)."""
    rows = []
    for size in sizes:
        base = 100 * dps[(fixed, size)].success_probability
        row = {"L_obs (m)": float(size), "DP, T = 1 s (%)": base}
        for name in names:
            p = 100 * dps[(name, size)].success_probability
            row[f"DP, T in {durations_text(dps[(name, size)].durations)} (%)"] = p
            row[f"gain, {name} (points)"] = p - base
        pol = sim[(sim["planner"] == "DP policy") & np.isclose(sim["L_obs (m)"], size)]
        for control in (NO, YES):
            row[f"DP policy on the trials, {control} (%)"] = float(
                pol.loc[pol["duration"] == control, "mean (%)"].iloc[0])
        rows.append(row)
    return pd.DataFrame(rows)


# ---- A* search and tabular Q -----------------------------------------------------------------
def search_rows(cfg: FQLConfig, velocities: np.ndarray, uniforms: np.ndarray, base: float,
                amplitude: float, durations: tuple[float, ...] = DURATIONS) -> list[dict]:
    rows = []
    for size in cfg.obstacle_sizes:
        for control, t in ((NO, (1.0,)), (YES, durations)):
            rows.append(_row(CONSTANT, size, "A* search", control,
                             success_rate(search_constant(size, velocities, cfg, durations=t)),
                             durations_text(t)))
            rows.append(_row(RANDOM, size, "A* search", control,
                             success_rate(search_random(size, cfg, uniforms, base, amplitude, durations=t)),
                             durations_text(t)))
    return rows


def tabular_rows(cfg: FQLConfig, grid: TabularGrid, n_seeds: int, velocities: np.ndarray,
                 uniforms: np.ndarray, base: float, amplitude: float,
                 durations: tuple[float, ...] = DURATIONS) -> list[dict]:
    """Tabular Q over (length, duration) pairs, ``n_seeds`` agents per size, both protocols."""
    sizes = np.asarray(cfg.obstacle_sizes, dtype=float)
    seeds = np.arange(n_seeds)
    rows = []
    name = f"tabular Q {grid.label} ({n_seeds} seeds, {cfg.episodes} episodes)"
    for control, t in ((NO, (1.0,)), (YES, durations)):
        tab = train_tabular(cfg, np.repeat(sizes, n_seeds), np.tile(seeds, sizes.size), grid, durations=t)
        for i, size in enumerate(sizes):
            own = slice(i * n_seeds, (i + 1) * n_seeds)
            q = tab.q[own]
            rows.append(_row(CONSTANT, size, name, control,
                             success_rate(tabular_constant(q, grid, tab.sizes[own], velocities, cfg, t)),
                             durations_text(t)))
            rows.append(_row(RANDOM, size, name, control,
                             success_rate(tabular_random(q, grid, size, cfg, uniforms, base, amplitude, t)),
                             durations_text(t)))
    return rows


# ---- fuzzy Q-learning ------------------------------------------------------------------------
@dataclass(frozen=True)
class FQLRun:
    """One trained population: ``learner`` key, its label, its configuration (with or without
    durations, ``FQLConfig.durations``), and whether it is tested on the constant-velocity
    protocol (not when trained on the random-velocity process)."""

    learner: str
    label: str
    config: FQLConfig
    constant: bool = True

    @property
    def control(self) -> str:
        return YES if self.config.with_durations else NO

    @property
    def name(self) -> str:
        c = self.config
        if not c.with_durations:
            return f"FQL {self.label}"
        return f"FQL {self.label}, {c.duration_choice}" + (", band v T" if c.band_unit == "step" else "")


def learners(cfg: FQLConfig, pl: Plan) -> dict[str, tuple[str, FQLConfig, bool]]:
    """The three learners: ``key -> (label, config, tested at constant velocity)``: the paper
    preset; the improved learner of notebook 09 (its changes up to the longer training, whose
    episodes are set here); the same trained on the random-velocity process."""
    improved = improved_config(cfg, FINAL_CONSTANT).replace(episodes=int(pl.episodes_improved))
    return {
        "paper": ("paper preset", cfg.replace(episodes=int(pl.episodes_paper)), True),
        "improved": ("improved", improved, True),
        "improved_random": ("improved, trained on the random process",
                            improved.replace(train_noise=pl.amplitude, train_v_low=pl.base,
                                             train_v_high=pl.base, episodes=int(pl.episodes_random)),
                            False),
    }


def fql_runs(cfg: FQLConfig, pl: Plan) -> list[FQLRun]:
    """Every FQL population of notebook 12, in table order: the paper preset and the improved
    learner with T = 1 s and with both ways of choosing the duration; the learner trained on
    the random process with T = 1 s, both ways with eq. (8)'s band in units of ``v * 1 s``, and
    the joint way with the band in units of ``v T``."""
    runs = []
    for key, (label, c, const) in learners(cfg, pl).items():
        chosen = c.replace(durations=pl.durations)
        configs = [c, chosen, chosen.replace(duration_choice="independent")]
        if key == "improved_random":
            configs.append(chosen.replace(band_unit="step"))
        runs += [FQLRun(key, label, x, const) for x in configs]
    return runs


def find_run(runs: Sequence[FQLRun], learner: str, choice: str = "joint",
             band_unit: str = "nominal") -> int:
    """The index of the run of ``learner`` choosing the duration ``choice``-wise with eq. (8)'s
    band in ``band_unit``, or ``ValueError``."""
    for i, r in enumerate(runs):
        c = r.config
        if r.learner == learner and c.with_durations and c.duration_choice == choice \
                and c.band_unit == band_unit:
            return i
    raise ValueError(f"learner={learner!r} is invalid: allowed one of the runs' learners "
                     f"{sorted({r.learner for r in runs})} with durations chosen {choice!r}")


def goal_run(runs: Sequence[FQLRun]) -> int:
    """The run the goal is set for: the learner trained on the random process, joint, eq. (8)'s
    band in units of ``v * 1 s``."""
    return find_run(runs, "improved_random")


def train_runs(runs: Sequence[FQLRun], snapshot_every: dict[int, int] | None = None,
               progress: bool | None = None, paths: Paths | None = None) -> list[TrainedAgents]:
    """Train every run (``snapshot_every[i]``: snapshots of run ``i``); with ``paths``, through
    the model store (:func:`fql.storage.store.load_or_train`: trained once, then loaded)."""
    snapshot_every = snapshot_every or {}
    if paths is None:
        return [train_agents(r.config, snapshot_every=snapshot_every.get(i), progress=progress)
                for i, r in enumerate(runs)]
    return [load_or_train(r.config, paths, snapshot_every=snapshot_every.get(i), progress=progress)
            for i, r in enumerate(runs)]


def _random_rates(q: np.ndarray, size: float, config: FQLConfig, uniforms: np.ndarray,
                  base: float, amplitude: float) -> np.ndarray:
    """Random-velocity success (%) per seed of the agents ``q (n_seeds, rules, q_width)`` on
    the trials ``uniforms``."""
    return success_rate(random_velocity_trials(q, size, config, base, amplitude,
                                               uniforms.shape[0], uniforms))


def fql_rows(runs: Sequence[FQLRun], agents: Sequence[TrainedAgents], velocities: np.ndarray,
             uniforms: np.ndarray, base: float, amplitude: float) -> tuple[list[dict], dict]:
    """Rows of every FQL run on both protocols (the constant one only where the run is tested
    on it); also the per-seed random-velocity rates ``{(run index, size): (n_seeds,)}``."""
    rows, per_seed = [], {}
    for i, (run, ag) in enumerate(zip(runs, agents, strict=True)):
        detail = f"{run.config.episodes} episodes, " + durations_text(run.config.durations)
        if run.constant:
            rates = success_rate(evaluate_agents(ag.q, ag.sizes, run.config, velocities))
            for j, size in enumerate(ag.sizes):
                rows.append(_row(CONSTANT, size, run.name, run.control, rates[j], detail))
        for j, size in enumerate(ag.sizes):
            r = _random_rates(ag.q[j], float(size), run.config, uniforms, base, amplitude)
            per_seed[(i, float(size))] = r
            rows.append(_row(RANDOM, size, run.name, run.control, r, detail))
    return rows, per_seed


def learning_curve(run: FQLRun, agents: TrainedAgents, uniforms: np.ndarray, base: float,
                   amplitude: float) -> pd.DataFrame:
    """Random-velocity success (%) of the snapshots of one run, per size: mean and 95% CI."""
    rows = []
    for k, snap in enumerate([] if agents.snapshots is None else agents.snapshots):
        for j, size in enumerate(agents.sizes):
            s = summarize(_random_rates(snap[j], float(size), run.config, uniforms, base, amplitude))
            rows.append({"episode": (k + 1) * agents.snapshot_every, "L_obs (m)": float(size),
                         "mean (%)": s["mean"], "ci_low (%)": s["ci_low"], "ci_high (%)": s["ci_high"]})
    return pd.DataFrame(rows)


# ---- the tables ------------------------------------------------------------------------------
def closing_table(long: pd.DataFrame) -> pd.DataFrame:
    """Planners down (each with T = 1 s and with T chosen), protocol x size across: mean (%)."""
    out = long.copy()
    out["column"] = [f"{'const' if p == CONSTANT else 'random'} L={s:g}"
                     for p, s in zip(out["protocol"], out["L_obs (m)"], strict=True)]
    order = list(dict.fromkeys(out["planner"]))
    t = out.pivot_table(index=["planner", "duration"], columns="column", values="mean (%)", sort=False)
    cols = [c for p in ("const", "random") for c in sorted(t.columns) if c.startswith(p)]
    t = t[cols].reset_index()
    t["planner"] = pd.Categorical(t["planner"], order, ordered=True)
    return t.sort_values(["planner", "duration"]).reset_index(drop=True).astype({"planner": str})


def shortfall(long: pd.DataFrame, target: str = "DP policy") -> pd.DataFrame:
    """Per FQL row with T chosen (random protocol) and size: the ``target`` rate with T chosen
    on the same trials, minus the FQL mean (points), with the 95% CI of that shortfall."""
    g = long[(long["protocol"] == RANDOM)]
    rows = []
    for _, r in g[g["planner"].str.startswith("FQL") & (g["duration"] == YES)].iterrows():
        t = g[(g["planner"] == target) & (g["duration"] == YES) & np.isclose(g["L_obs (m)"], r["L_obs (m)"])]
        goal = float(t["mean (%)"].iloc[0])
        rows.append({"planner": r["planner"], "L_obs (m)": r["L_obs (m)"], "DP policy (%)": goal,
                     "FQL mean (%)": r["mean (%)"], "shortfall (points)": goal - r["mean (%)"],
                     "shortfall ci_low": goal - r["ci_high (%)"],
                     "shortfall ci_high": goal - r["ci_low (%)"]})
    return pd.DataFrame(rows)


def band_difference(runs: Sequence[FQLRun], per_seed: dict, sizes: Sequence[float]) -> pd.DataFrame:
    """Eq. (8)'s two bands: per size, the random-velocity success of the joint learner trained
    on the random process with the band in units of ``v * 1 s`` and of ``v T``, and the
    per-seed difference (step - nominal; mean and 95% CI, points)."""
    try:
        i_nom, i_step = find_run(runs, "improved_random"), find_run(runs, "improved_random",
                                                                    band_unit="step")
    except ValueError:
        return pd.DataFrame()
    rows = []
    for size in sizes:
        a, b = per_seed[(i_nom, float(size))], per_seed[(i_step, float(size))]
        d = summarize(b - a)
        rows.append({"L_obs (m)": float(size), "band v * 1 s (%)": float(a.mean()),
                     "band v T (%)": float(b.mean()), "difference (points)": d["mean"],
                     "ci_low": d["ci_low"], "ci_high": d["ci_high"]})
    return pd.DataFrame(rows)


EXAMPLE_COLUMNS = ["step", "v", "step_length", "v_obs", "duration", "t_start", "t_end", "d_obs",
                   "x_rob", "x_obs", "d_after", "reward", "outcome"]  # of the table, d_after as d_obs


def examples(runs: Sequence[FQLRun], agents: Sequence[TrainedAgents], cfg: FQLConfig, pl: Plan,
             uniforms: np.ndarray, size: float = 0.2, velocity: float = 0.1
             ) -> tuple[float, list[tuple[pd.DataFrame, str]], list[FQLConfig]]:
    """The two example episodes of seed 0 at ``size`` (m; the first size if it is not one of
    ``cfg``'s): the improved learner choosing its durations jointly at the constant
    ``velocity`` (m/s), and the goal run (:func:`goal_run`) on random-velocity trial 0. Returns
    the size shown, ``(trace, title)`` per episode (:func:`fql.model.protocols.trace_episode`,
    with step durations) and the configuration of each episode's learner."""
    sizes = list(cfg.obstacle_sizes)
    i = sizes.index(size) if size in sizes else 0
    c, g = find_run(runs, "improved"), goal_run(runs)
    traces = [(trace_episode(agents[c].q[i, 0], sizes[i], runs[c].config, velocity),
               f"{runs[c].name}, seed 0, v = {velocity:g} m/s"),
              (trace_episode(agents[g].q[i, 0], sizes[i], runs[g].config,
                             NoisyVelocity(pl.base, pl.amplitude), uniforms[0]),
               f"{runs[g].name}, seed 0, random-velocity trial 0")]
    return float(sizes[i]), traces, [runs[c].config, runs[g].config]


def example_steps(traces: Sequence[tuple[pd.DataFrame, str]]) -> pd.DataFrame:
    """The steps of the two example episodes (:func:`examples`), one row per step: ``step``,
    ``v`` (m/s), ``step_length`` (m), ``v_obs`` (m/s), ``duration``, ``t_start``/``t_end`` (s),
    ``d_obs`` (m, before the step), ``x_rob``/``x_obs``/``d_obs`` (m, after it), ``reward``,
    ``outcome``, ``episode`` ("constant", "random")."""
    return pd.concat([tr[EXAMPLE_COLUMNS].rename(columns={"d_after": "d_obs"}).assign(episode=kind)
                      for (tr, _), kind in zip(traces, ("constant", "random"), strict=True)])


def policy_curves(run: FQLRun, agents: TrainedAgents, dps: Mapping[tuple[str, float], DPPolicy],
                  pl: Plan, n_points: int = 501) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """The greedy ``(s, T)`` against ``d_obs`` (m, over [0, initial_distance]) of seed 0 of
    ``run`` at ``v_obs = pl.base`` and of the DP policy with the candidates, per size: ``(label,
    d, s, T)``."""
    d = np.linspace(0.0, run.config.initial_distance, n_points)
    curves = []
    for j, size in enumerate(agents.sizes):
        s, t = GreedyPlanner(agents.q[j, 0], run.config).decide_batch(d, np.full(d.size, pl.base))
        curves.append((f"FQL, L = {size:g} m (seed 0, v_obs = {pl.base:g} m/s)", d, s, t))
        s, t = dps[(CANDIDATES, float(size))].action_for(d)
        curves.append((f"DP policy, L = {size:g} m", d, s, t))
    return curves


def curve_targets(run: FQLRun, short: pd.DataFrame) -> dict[float, float]:
    """The DP policy's rate (%) per size that ``run``'s learning curve is drawn against."""
    return {float(r["L_obs (m)"]): float(r["DP policy (%)"]) for _, r in short.iterrows()
            if r["planner"] == run.name}


# ---- notebook 12's report section ------------------------------------------------------------
REPORT_TITLE = "Step duration: choosing the length and the duration of each step"
REPORT_TABLES = ("closing", "gain", "check", "shortfall", "band")  # keys of report_blocks' tables
FIGURES = (  # (figure name, caption) in the report's order
    ("12_gains", "Success with T = 1 s (hollow) and with T chosen (filled), every planner and size."),
    ("12_step_sequences", "Step sequences on a time axis: each dot a landing, labelled with the "
                          "step's length and duration; shaded: the obstacle."),
    ("12_policy_map", "Greedy (s, T) against d_obs: the FQL agent trained on the random process "
                      "(solid) and the DP policy (dashed), per obstacle size. Far from the "
                      "obstacle many actions are equally good and the DP takes the first of them "
                      "(shortest, quickest)."),
    ("12_learning_curve", "Random-velocity success of the FQL agents during training; dotted: "
                          "the DP policy."),
)


def protocol_texts(n_velocities: int, base: float, amplitude: float, n_trials: int) -> dict[str, str]:
    """The two protocols in words, ``{CONSTANT: ..., RANDOM: ...}``: ``n_velocities`` test
    velocities; ``v = base + U[-amplitude, amplitude]`` m/s per step on ``n_trials`` trials."""
    return {CONSTANT: f"constant velocity ({n_velocities} test velocities)",
            RANDOM: f"random velocity v = {base:g} + U[-{amplitude:g}, {amplitude:g}] m/s per step "
                    f"({n_trials} trials)"}


def _curve_end(curve: pd.DataFrame) -> pd.DataFrame:
    """Per size, the learning curve's last step: episodes between its last two points, the change
    of the mean over them (points) and the 95% CI half-width of the last point (points)."""
    points = sorted(curve["episode"].unique())
    last = curve[curve["episode"] == points[-1]].set_index("L_obs (m)")
    prev = curve[curve["episode"] == points[-2 if len(points) > 1 else -1]].set_index("L_obs (m)")
    return pd.DataFrame({"episodes": points[-1] - points[-2 if len(points) > 1 else -1],
                         "change": last["mean (%)"] - prev["mean (%)"],
                         "half": (last["ci_high (%)"] - last["ci_low (%)"]) / 2})


def _fixed_gap(run: FQLRun, long: pd.DataFrame) -> list[tuple[float, float, float]]:
    """Per size, ``(L, FQL mean, DP policy)`` (%) of the same learner with T = 1 s (random
    velocity), from the long table."""
    g = long[long["protocol"] == RANDOM]
    fql = g[(g["planner"] == f"FQL {run.label}") & (g["duration"] == NO)]
    dp = g[(g["planner"] == "DP policy") & (g["duration"] == NO)]
    out = []
    for _, r in fql.iterrows():
        d = dp[np.isclose(dp["L_obs (m)"], r["L_obs (m)"])]
        if len(d):
            out.append((float(r["L_obs (m)"]), float(r["mean (%)"]), float(d["mean (%)"].iloc[0])))
    return out


def goal_verdict(cfg: FQLConfig, run: FQLRun, short: pd.DataFrame, curve: pd.DataFrame, goal: float,
                 durations: Sequence[float] = DURATIONS, long: pd.DataFrame | None = None) -> str:
    """Whether ``run`` (the learner trained on the random process) comes within ``goal``
    percentage points of the DP policy with T chosen at every size (``short``:
    :func:`shortfall`); if not, what stops it, measured: its learning curve (``curve``:
    :func:`learning_curve`; still rising or flat at its last step, against the 95% CI of the
    last point) and, with the long table ``long``, the same learner with T = 1 s against its
    own DP policy with T = 1 s."""
    g = short[short["planner"] == run.name]
    worst = g.loc[g["shortfall (points)"].idxmax()]
    met = bool((g["shortfall (points)"] <= goal).all())
    last = curve[curve["episode"] == curve["episode"].max()]
    first = curve[curve["episode"] == curve["episode"].min()]
    trend = ", ".join(f"L = {s:g} m: {a:.1f} -> {b:.1f} %" for s, a, b in zip(
        first["L_obs (m)"], first["mean (%)"], last["mean (%)"], strict=True))
    within = [f"{r['L_obs (m)']:g}" for _, r in g.iterrows() if r["shortfall (points)"] <= goal]
    verdict = (f"**Goal (within {goal:g} points of the DP policy with T chosen, every size): "
               + ("reached.**" if met else "not reached.**")
               + f" The largest shortfall of '{run.name}' ({run.config.episodes} episodes) "
               f"is {worst['shortfall (points)']:.1f} points at L = {worst['L_obs (m)']:g} m "
               f"(95% CI [{worst['shortfall ci_low']:.1f}, {worst['shortfall ci_high']:.1f}])")
    if met:
        return verdict + "."
    verdict += (f"; within {goal:g} points at " + (f"L = {', '.join(within)} m" if within else "no size")
                + ".")
    end = _curve_end(curve)
    rising = [f"{s:g}" for s, r in end.iterrows() if r["change"] > r["half"]]
    flat = [f"{s:g}" for s, r in end.iterrows() if r["change"] <= r["half"]]
    changes = ", ".join(f"{r['change']:+.1f} at L = {s:g} m" for s, r in end.iterrows())
    verdict += (f" What stops it, measured. Training: from episode {int(first['episode'].iloc[0])} "
                f"to {int(last['episode'].iloc[0])} the success on the trials moves {trend}; over the "
                f"last {int(end['episodes'].iloc[0])} episodes it changes by {changes} points, "
                + (f"more than the last point's 95% CI half-width at L = {', '.join(rising)} m "
                   "(still rising: more episodes narrow the gap there)" if rising else "")
                + ("; " if rising and flat else "")
                + (f"within it at L = {', '.join(flat)} m (slow, which does not show a plateau: "
                   "small gains can add up over more intervals)" if flat else "")
                + f". The learner has {run.config.n_rules} rules x {len(cfg.actions) * len(durations)} "
                f"(length, duration) pairs, {len(durations)} times the {len(cfg.actions)} actions per rule "
                "of the one-output learner.")
    others = short[short["planner"].str.startswith(f"FQL {run.label},") & (short["planner"] != run.name)]
    for name, o in others.groupby("planner", sort=False):
        w = o.loc[o["shortfall (points)"].idxmax()]
        ok = [f"{x:g}" for x, y in zip(o["L_obs (m)"], o["shortfall (points)"], strict=True) if y <= goal]
        verdict += (f" '{name}': largest shortfall {w['shortfall (points)']:.1f} points at "
                    f"L = {w['L_obs (m)']:g} m, within {goal:g} points at "
                    + (f"L = {', '.join(ok)} m." if ok else "no size."))
    gaps = _fixed_gap(run, long) if long is not None else []
    chosen = {round(float(r["L_obs (m)"]), 6): r for _, r in g.iterrows()}
    gaps = [x for x in gaps if round(x[0], 6) in chosen]
    if gaps:
        sizes_text = " / ".join(f"{s:g}" for s, _, _ in gaps)
        below = ", ".join(f"{dp - m:.1f}" for _, m, dp in gaps)
        fql_gain = ", ".join(f"{chosen[round(s, 6)]['FQL mean (%)'] - m:+.1f}" for s, m, _ in gaps)
        dp_gain_ = ", ".join(f"{chosen[round(s, 6)]['DP policy (%)'] - dp:+.1f}" for s, _, dp in gaps)
        verdict += (f" The same learner with T = 1 s (same episodes, seeds and streams) ends {below} "
                    f"points below its own DP policy with T = 1 s at L = {sizes_text} m; choosing T "
                    f"moves the FQL mean by {fql_gain} points where it moves the DP policy by "
                    f"{dp_gain_} (L = {sizes_text} m).")
    return verdict


def report_blocks(cfg: FQLConfig, pl: Plan, run: FQLRun, short: pd.DataFrame,
                  curve: pd.DataFrame, gain: pd.DataFrame, tables: Mapping[str, str],
                  figures: Sequence[str], long: pd.DataFrame | None = None) -> list[str]:
    """The blocks of notebook 12's report section, in order (the notebook joins them under
    :data:`REPORT_TITLE`).

    ``pl``: the budget and protocols (:func:`plan`); ``run``: the learner trained on the
    random process with T chosen; ``short``, ``curve``, ``gain``: :func:`shortfall`,
    :func:`learning_curve`, :func:`dp_gain`; ``tables``: the Markdown of the tables shown,
    keyed by :data:`REPORT_TABLES`; ``figures``: the Markdown of :data:`FIGURES`; ``long``:
    the long table (every row), for the verdict's comparison with the learner's T = 1 s
    version."""
    missing = [k for k in REPORT_TABLES if k not in tables]
    if missing:
        raise ValueError(f"tables={sorted(tables)} is invalid: allowed a mapping with the keys "
                         f"{list(REPORT_TABLES)} (missing {missing})")
    protocols = protocol_texts(cfg.n_test_velocities, pl.base, pl.amplitude, pl.n_trials)
    dp_text = " / ".join(f"{r['DP, T = 1 s (%)']:.1f} -> {r['DP, T in {0.6, 0.8, 1, 1.2, 1.4} s (%)']:.1f}"
                         for _, r in gain.iterrows())
    return [
        "The paper's first future work: every step has a length `s` in [0.1, 0.5] m and a duration `T` in "
        "[0.6, 1.4] s; during a step the obstacle moves `v T`, `v_obs` is the previous step's displacement "
        "over its duration, the collision rules are unchanged and eq. (8)'s band stays in units of `v * 1 s` "
        "(docs/model.md §1.2, §1.4, §2.2). With every `T = 1 s` the world, bound, DP and learners are the "
        "paper's model, bit for bit (tests). Every planner below is run with `T = 1 s` and choosing `T` "
        f"(candidates {durations_text(pl.durations)}) on the same protocols and trials: "
        f"{protocols[CONSTANT]}; {protocols[RANDOM]}; learned planners: mean over {cfg.n_seeds} seeds.",
        f"Training budget (the compiled two-output trainer, bit-identical to the numpy one, over every "
        f"core): FQL paper preset {pl.episodes_paper} episodes, improved {pl.episodes_improved}, improved "
        f"trained on the random process {pl.episodes_random}, tabular Q {pl.tabular_episodes} (the paper "
        f"trains {FQLConfig().episodes} episodes, notebook 09 its improved learner "
        f"{improved_config(FQLConfig(), FINAL_CONSTANT).episodes}); with and without durations use the "
        "same episodes, seeds and streams.",
        "**Success rate (%), with and without duration control** (constant velocity: bound, A*, tabular Q "
        "and the learners trained at constant velocity; random velocity: every planner):",
        tables["closing"],
        "**DP gain.** Choosing the duration raises the random-velocity optimum at L = 0.1 / 0.2 / 0.3 / "
        f"0.4 m from {dp_text} % (predicted; the last columns: the policies on the {pl.n_trials} trials). "
        "A short last step shrinks the obstacle's uncertain displacement (`v T`, uniform on [0, 0.2 T] m) "
        "that the landing window `s - L` must cover; long steps are for the approach.",
        tables["gain"],
        f"The DP predictions against {pl.check_trials} fresh trials (own stream):",
        tables["check"],
        "**FQL with durations against its own DP optimum** (random velocity; the DP policy with the 5 "
        "candidates on the same trials; shortfall in points with its 95% CI over seeds):",
        tables["shortfall"],
        goal_verdict(cfg, run, short, curve, pl.goal, pl.durations, long),
        "**Eq. (8)'s band, two readings** (learner trained on the random process, joint reading; per-seed "
        "difference band `v T` minus band `v * 1 s`, points, 95% CI):",
        tables["band"],
        *figures,
        "Rerun recordings of the two example episodes on the `time` timeline with the real durations: "
        "`rerun/12_constant_velocity.rrd`, `rerun/12_random_velocity.rrd`. Tables: `tables/12_long.csv` "
        "(every row with its seed statistics), `12_closing`, `12_dp_gain`, `12_dp_check`, `12_shortfall`, "
        "`12_band`, `12_learning_curve`, `12_example_steps`.",
    ]


__all__ = ["CANDIDATES", "CONSTANT", "FIGURES", "NO", "ONE_SECOND", "QUICK_PLAN", "RANDOM",
           "REPORT_TABLES", "REPORT_TITLE", "YES", "FQLRun", "Plan", "band_difference",
           "bound_rows", "closing_table", "curve_targets", "dp_gain", "dp_rows", "dp_study",
           "durations_text", "example_steps", "examples", "find_run", "fql_rows", "fql_runs",
           "goal_run", "goal_verdict", "learners", "learning_curve", "plan", "policy_curves",
           "protocol_texts", "report_blocks", "search_rows", "shortfall", "solve_dps",
           "tabular_rows", "train_runs"]
