"""Named changes to the learner and to the readings of what the paper leaves open, and the
runner that trains and tests them (docs/model.md §7 and §8.1).

A :class:`Variant` is a named set of :class:`fql.model.config.FQLConfig` changes. Three registries:

- :data:`IMPROVEMENTS`, in ablation order: the changes that take fuzzy Q-learning towards the
  bound of :mod:`fql.planners.bound` (the paper's reward is kept throughout);
- :data:`NOT_KEPT`: changes that were tried and did not help (shown beside the ablation);
- :data:`OPEN_CHOICES`: the other readings of what the paper left open (docs/model.md §7).

:func:`ablation_configs` adds improvements one at a time; :func:`evaluate_variants` trains (or
loads, via :func:`fql.storage.store.load_or_train`) ``sizes x seeds`` agents per configuration and
tests them on the paper's two protocols (Table 1: constant velocities; Table 3: 1000 trials
of ``v_k = 0.1 + U[-0.1, 0.1]`` m/s), returning one row per configuration and protocol with
the mean, sd, 95% CI, min and max over the seeds (success rates in %).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from fql.model import checks
from fql.model.config import FQLConfig
from fql.model.env import SUCCESS
from fql.model.protocols import (
    TrainedAgents,
    evaluate_agents,
    random_velocity_trials,
    random_velocity_uniforms,
    success_rate,
    test_velocities,
)
from fql.planners.dp import simulate_dp, solve_dp
from fql.planners.search import search_random
from fql.storage.paths import Paths
from fql.storage.store import load_or_train, snapshot_interval
from fql.studies import paper as pp
from fql.studies.stats import summarize_rates

RANDOM_SIZE = pp.TABLE3_SIZE  # m, obstacle of the random-velocity protocol (Table 3)
RANDOM = "random"  # the protocol label of random-velocity rows
ABOVE = "above"  # the key of the success rate above a velocity (Figure 3's claim)


@dataclass(frozen=True)
class Variant:
    """A named change: ``changes`` (FQLConfig fields) and ``episodes_factor`` (the number of
    training episodes is multiplied by it, so that quick runs scale down with the preset)."""

    name: str
    label: str
    changes: dict[str, Any] = field(default_factory=dict)
    episodes_factor: int = 1
    why: str = ""

    def apply(self, config: FQLConfig) -> FQLConfig:
        """``config`` with this change (validated)."""
        changes = dict(self.changes)
        if self.episodes_factor != 1:
            changes["episodes"] = config.episodes * self.episodes_factor
        return config.replace(**changes) if changes else config

    def describe(self) -> str:
        parts = [f"{k}={_fmt(v)}" for k, v in sorted(self.changes.items())]
        if self.episodes_factor != 1:
            parts.append(f"episodes x{self.episodes_factor}")
        return ", ".join(parts) if parts else "(none)"


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:g}" for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


IMPROVEMENTS: tuple[Variant, ...] = (
    Variant("explore_schedule", "exploration schedule", {"p_greedy_final": 1.0},
            why="P_greedy rises linearly from 0.1 to 1.0 over training: random exploration first, "
                "then the greedy policy's own trajectories are learnt, which is what the test runs"),
    Variant("finer_d", "41 distance sets", {"d_sets": 41},
            why="the last two steps need the gap to within a few cm; 11 sets 0.25 m apart cannot "
                "place the step that precisely (41 sets: 6.25 cm apart)"),
    Variant("finer_v", "11 velocity sets", {"v_sets": 11},
            why="the window of good gaps before the last step moves with v; 11 sets (0.04 m/s "
                "apart) follow it more closely than 6"),
    Variant("greedier_start", "P_greedy starts at 0.7", {"p_eps": 0.7},
            why="a mostly greedy start visits the states near the obstacle that the greedy policy "
                "reaches more often than 90% random local actions do; it pays off with the longer "
                "training of the next row (alone, at the preset's episodes, it explores less)"),
    Variant("more_episodes", "5x episodes", episodes_factor=5,
            why="451 rules x 5 actions need more visits than 66 x 5"),
    Variant("noisy_training", "train on the random-velocity process",
            {"train_noise": 0.1, "train_v_low": 0.1, "train_v_high": 0.1,
             "obstacle_sizes": (RANDOM_SIZE,)},
            why="for the random-velocity protocol only (L_obs = 0.1 m agents): training episodes "
                "redraw v every second as 0.1 + U[-0.1, 0.1] m/s, the test's process, so the "
                "policy learns margins against the velocity it cannot see (it no longer learns "
                "the constant-velocity task, whose column this row leaves out)"),
)

FINAL_CONSTANT = "more_episodes"  # the last improvement of the constant-velocity task
FINAL_RANDOM = "noisy_training"  # the last improvement, for the random-velocity protocol

NOT_KEPT: tuple[Variant, ...] = (
    Variant("traces", "eligibility traces, lambda = 0.5", {"trace_lambda": 0.5},
            why="Q(lambda) over the rule-action cells (eq. 7 generalised) spreads the final "
                "reward back over the approach steps"),
    Variant("optimistic_init", "optimistic initial q = 1", {"q_init": 1.0},
            why="untried actions look better than tried ones, which drives systematic exploration"),
    Variant("beta_schedule", "learning rate 0.1 -> 0.01", {"beta_final": 0.01},
            why="a decaying learning rate averages out the noise of the late updates"),
)

OPEN_CHOICES: tuple[Variant, ...] = (
    Variant("paper", "paper preset", {}, why="the readings of docs/model.md §2-4"),
    Variant("eps_explore", "P_eps = P(explore)", {"eps_reading": "explore"},
            why="P_eps = 0.1 read as the probability of a random action (the other reading, "
                "docs/model.md §4.1)"),
    Variant("d_range_1.0", "d range [0, 1.0]", {"d_range": (0.0, 1.0)},
            why="the 11 distance sets squeezed onto the last metre (Figure 2(b) is not in the text)"),
    Variant("d_range_1.5", "d range [0, 1.5]", {"d_range": (0.0, 1.5)}, why="as above, 1.5 m"),
    Variant("d_range_2.0", "d range [0, 2.0]", {"d_range": (0.0, 2.0)}, why="as above, 2.0 m"),
    Variant("d_range_3.0", "d range [0, 3.0]", {"d_range": (0.0, 3.0)}, why="as above, 3.0 m"),
    Variant("v_obs_current", "v_obs = current velocity", {"v_obs_mode": "current"},
            why="v_obs is the velocity during the coming step instead of the previous second; "
                "identical at constant velocity, differs only in the random-velocity protocol"),
    Variant("terminal_bootstrap", "bootstrap at episode end", {"terminal_bootstrap": True},
            why="V(t+1) of eq. (6) kept at the end of an episode instead of 0"),
    Variant("bootstrap_d_3.0", "bootstrap + d range [0, 3.0]",
            {"terminal_bootstrap": True, "d_range": (0.0, 3.0)},
            why="bootstrapping at the end of an episode and the widest distance range, together"),
)


def registry() -> dict[str, Variant]:
    """Every named variant by name (improvements, changes not kept and open choices)."""
    out: dict[str, Variant] = {}
    for v in (*IMPROVEMENTS, *NOT_KEPT, *OPEN_CHOICES):
        if v.name in out:
            raise ValueError(f"variant name {v.name!r} is used twice")
        out[v.name] = v
    return out


def get(name: str) -> Variant:
    """The variant called ``name``; ``ValueError`` listing the names otherwise."""
    reg = registry()
    if name not in reg:
        raise ValueError(f"variant={name!r} is invalid: allowed one of {sorted(reg)}")
    return reg[name]


def ablation_configs(base: FQLConfig, improvements: Sequence[Variant] = IMPROVEMENTS
                     ) -> list[tuple[str, str, FQLConfig]]:
    """``(name, label, config)`` for the base and then each improvement added to the previous
    row (cumulative), in order."""
    rows = [("paper", "paper preset", base)]
    cfg = base
    for v in improvements:
        cfg = v.apply(cfg)
        rows.append((v.name, "+ " + v.label, cfg))
    return rows


def improved_config(base: FQLConfig, upto: str = FINAL_CONSTANT) -> FQLConfig:
    """The base with the improvements up to and including ``upto`` (cumulative)."""
    names = [v.name for v in IMPROVEMENTS]
    if upto not in names:
        raise ValueError(f"upto={upto!r} is invalid: allowed one of {names}")
    return ablation_configs(base, IMPROVEMENTS[:names.index(upto) + 1])[-1][2]


def choice_configs(base: FQLConfig, choices: Sequence[Variant] = OPEN_CHOICES
                   ) -> list[tuple[str, str, FQLConfig]]:
    """``(name, label, config)`` for each open choice applied alone to ``base``."""
    return [(v.name, v.label, v.apply(base)) for v in choices]


def not_kept_configs(base: FQLConfig, upto: str = "finer_v", variants: Sequence[Variant] = NOT_KEPT
                     ) -> list[tuple[str, str, FQLConfig]]:
    """The ablation row ``upto`` (cumulative improvements) and each change that was tried and
    not kept, applied alone on top of it: ``(name, label, config)``."""
    row = improved_config(base, upto)
    label = [lab for name, lab, _ in ablation_configs(base) if name == upto][0]
    return [(upto, label, row)] + [(v.name, f"{label} + {v.label}", v.apply(row)) for v in variants]


def train_or_load(config: FQLConfig, paths: Paths, snapshots: bool = True,
                  progress: bool | None = None) -> TrainedAgents:
    """``config.obstacle_sizes x range(n_seeds)`` agents, with learning-curve snapshots every
    :func:`snapshot_interval` episodes if ``snapshots`` (the paper preset's agents then are
    those of :func:`fql.storage.store.paper_agents`)."""
    every = snapshot_interval(config) if snapshots else None
    return load_or_train(config, paths, snapshot_every=every, progress=progress)


def agent_rates(agents: TrainedAgents, n_trials: int = 1000,
                random_size: float = RANDOM_SIZE,
                above: tuple[float, float] | None = None) -> dict[Any, np.ndarray]:
    """Per-seed success rates (%): ``{size: (n_seeds,)}`` at the constant test velocities of
    ``agents.config`` (not for agents trained on a noisy velocity), and ``{"random":
    (n_seeds,)}`` over ``n_trials`` random-velocity trials for the agents trained for
    ``random_size`` (left out if that size was not trained). With ``above = (size, v)`` (m,
    m/s), also ``{"above": (n_seeds,)}``: from the same sweep, the success rate at that size
    over the test velocities above ``v`` (Figure 3's claim: none above 0.12 m/s at 0.2 m);
    left out if that size was not trained or no test velocity lies above ``v``."""
    cfg = agents.config
    out: dict[Any, np.ndarray] = {}
    if cfg.train_noise == 0:  # agents trained on a noisy velocity are not tested on Table 1
        outcomes = evaluate_agents(agents.q, agents.sizes, cfg)
        rates = success_rate(outcomes)
        out = {float(s): rates[i] for i, s in enumerate(agents.sizes)}
        if above is not None:
            at = checks.size_position(float(above[0]), agents.sizes)
            fast = test_velocities(cfg) > float(above[1])
            if at is not None and fast.any():
                out[ABOVE] = success_rate(outcomes[at][:, fast])
    hit = checks.size_position(random_size, agents.sizes)
    if hit is not None and n_trials > 0:
        out[RANDOM] = success_rate(random_velocity_trials(agents.q[hit], random_size, cfg,
                                                          n_trials=n_trials))
    return out


def evaluate_variants(configs: Sequence[tuple[str, str, FQLConfig]], paths: Paths,
                      n_trials: int = 1000, snapshot_names: Sequence[str] = ("paper",),
                      progress: bool | None = None) -> pd.DataFrame:
    """Train/load and test every ``(name, label, config)``; long format, one row per
    configuration and protocol: ``variant, label, protocol`` (size in m as text, or
    "random"), ``n, mean, sd, ci_low, ci_high, min, max`` (%). The configurations named in
    ``snapshot_names`` are trained with learning-curve snapshots (shared with other notebooks)."""
    rows = []
    for order, (name, label, cfg) in enumerate(configs):
        agents = train_or_load(cfg, paths, name in snapshot_names, progress)
        rates = agent_rates(agents, n_trials)
        for key, values in rates.items():
            protocol = RANDOM if key == RANDOM else f"{key:g}"
            rows.append({"order": order, "variant": name, "label": label, "protocol": protocol,
                         **summarize_rates(values)})
    return pd.DataFrame(rows)


def wide(results: pd.DataFrame, value: str = "mean") -> pd.DataFrame:
    """One row per variant, one column per protocol (sizes, then "random"), of ``value``."""
    t = results.pivot_table(index=["order", "variant", "label"], columns="protocol",
                            values=value, sort=True)
    cols = sorted([c for c in t.columns if c != RANDOM], key=float) + \
        ([RANDOM] if RANDOM in t.columns else [])
    return t[cols].reset_index().drop(columns="order")


def display_table(results: pd.DataFrame, reference_rows: Sequence[tuple[str, dict[str, float]]] = (),
                  decimals: int = 1) -> pd.DataFrame:
    """For reading: one row per variant, one column per protocol holding ``mean [95% CI]``
    (%), after the ``reference_rows`` ``(label, {protocol: value})`` (e.g. the paper, the
    bound); a dash where a row has no value for a protocol."""
    means, lows, highs = (wide(results, v) for v in ("mean", "ci_low", "ci_high"))
    protocols = [c for c in means.columns if c not in ("variant", "label")]
    header = {p: _protocol_header(p) for p in protocols}
    rows = []
    for label, values in reference_rows:
        rows.append({"configuration": label, **{header[p]: (f"{values[p]:.{decimals}f}" if p in values
                                                            else "–") for p in protocols}})
    for i in range(len(means)):
        row = {"configuration": str(means.loc[i, "label"])}
        for p in protocols:
            m, lo, hi = means.loc[i, p], lows.loc[i, p], highs.loc[i, p]
            row[header[p]] = "–" if not np.isfinite(m) else (
                f"{m:.{decimals}f} [{lo:.{decimals}f}, {hi:.{decimals}f}]" if np.isfinite(lo)
                else f"{m:.{decimals}f}")
        rows.append(row)
    return pd.DataFrame(rows)


def _protocol_header(protocol: str) -> str:
    return "random v, L = 0.1 m" if protocol == RANDOM else f"L = {protocol} m"


def paper_distance(results: pd.DataFrame) -> pd.DataFrame:
    """Per variant: the root-mean-square and the largest gap (percentage points) between its
    mean Table 1 rates and the paper's, over the sizes the paper reports."""
    rows = []
    for (_order, name, label), g in results.groupby(["order", "variant", "label"], sort=True):
        g = g[g["protocol"] != RANDOM]
        diffs = [float(r["mean"]) - pp.TABLE1_SUCCESS[float(r["protocol"])] for _, r in g.iterrows()
                 if float(r["protocol"]) in pp.TABLE1_SUCCESS]
        d = np.asarray(diffs)
        rows.append({"variant": name, "label": label,
                     "rms gap to paper (pp)": float(np.sqrt(np.mean(d ** 2))) if d.size else np.nan,
                     "largest gap (pp)": float(np.max(np.abs(d))) if d.size else np.nan})
    return pd.DataFrame(rows)


def gaps_to_target(results: pd.DataFrame, targets: dict[str, float]) -> pd.DataFrame:
    """Per variant and protocol: ``target - mean`` (percentage points short of the target;
    negative = above it) for the protocols in ``targets`` (e.g. the bound per size, the DP
    policy for "random")."""
    out = results[results["protocol"].isin(list(targets))].copy()
    out["target"] = [float(targets[p]) for p in out["protocol"]]
    out["short by (pp)"] = out["target"] - out["mean"]
    return out[["variant", "label", "protocol", "target", "mean", "ci_low", "ci_high",
                "short by (pp)"]].reset_index(drop=True)


def noise_robustness(fql_planners: dict[str, tuple[np.ndarray, FQLConfig]], cfg: FQLConfig,
                     amplitudes: Sequence[float], n_trials: int = 1000,
                     dp_grid: tuple[int, int] = (2001, 161), size: float = RANDOM_SIZE,
                     base: float = 0.1) -> pd.DataFrame:
    """Success rate (%) against the noise amplitude ``a`` (m/s) of ``v_k = base + U[-a, a]``
    (m/s), obstacle ``size`` (m), on the same ``n_trials`` trials for every planner and
    amplitude (:func:`fql.model.protocols.random_velocity_uniforms` of ``cfg``).

    Per amplitude, in order: each FQL planner of ``fql_planners`` (``label -> (q, config)``,
    ``q (n_seeds, ...)`` the agents for ``size`` and the configuration they were trained
    with; summary over the seeds), the A* search planner (constant-velocity prediction,
    :func:`fql.planners.search.search_random`) and the DP policy solved for that amplitude on the
    grid ``dp_grid`` (gap nodes, step lengths; :func:`fql.planners.dp.solve_dp`). Long format:
    ``planner, amplitude`` and :func:`fql.studies.stats.summarize_rates`'s columns.
    """
    uniforms = random_velocity_uniforms(cfg, n_trials)
    rows = []
    for a in amplitudes:
        for planner, (q, c) in fql_planners.items():
            s = summarize_rates(success_rate(random_velocity_trials(q, size, c, base, a, n_trials)))
            rows.append({"planner": planner, "amplitude": float(a), **s})
        rate = 100.0 * float(np.mean(search_random(size, cfg, uniforms, base, a) == SUCCESS))
        rows.append({"planner": "A* search (constant-velocity prediction)", "amplitude": float(a),
                     **summarize_rates([rate])})
        dp = solve_dp(size, base, a, cfg, int(dp_grid[0]), int(dp_grid[1]))
        rate = 100.0 * float(np.mean(simulate_dp(dp, cfg, uniforms) == SUCCESS))
        rows.append({"planner": "DP policy (solved for each a)", "amplitude": float(a),
                     **summarize_rates([rate])})
    return pd.DataFrame(rows)


def goal_verdict(results: pd.DataFrame, gaps: pd.DataFrame, labels: dict[str, str], n_trials: int,
                 goal_constant: float = 1.0, goal_random: float = 2.0) -> str:
    """Notebook 09's answer to "was the goal reached?" as Markdown paragraphs.

    ``results`` is :func:`evaluate_variants`' table, ``gaps`` :func:`gaps_to_target`'s (the
    bound per size, the DP policy for "random"), ``labels`` the row labels by variant name.
    Goals, in percentage points: the :data:`FINAL_CONSTANT` row within ``goal_constant`` of
    the bound at every size, and the :data:`FINAL_RANDOM` row within ``goal_random`` of the DP
    policy on the ``n_trials`` random-velocity trials. Success rates in the text are in %.
    """
    const = gaps[(gaps["variant"] == FINAL_CONSTANT) & (gaps["protocol"] != RANDOM)]
    worst = const.loc[const["short by (pp)"].idxmax()]
    seed_min = results[(results["variant"] == FINAL_CONSTANT) & (results["protocol"] != RANDOM)]
    rand = gaps[(gaps["variant"] == FINAL_RANDOM) & (gaps["protocol"] == RANDOM)].iloc[0]
    const_ok = bool(worst["short by (pp)"] <= goal_constant)
    rand_ok = bool(rand["short by (pp)"] <= goal_random)
    lines = []
    if const_ok:
        lines.append(f"**Constant velocity: goal reached.** With every change down to "
                     f"'{labels[FINAL_CONSTANT]}', the mean success rate is within "
                     f"{goal_constant:g} point(s) of the bound at every size; the largest shortfall is "
                     f"{worst['short by (pp)']:.2f} points at L = {worst['protocol']} m "
                     f"(mean {worst['mean']:.1f}%, 95% CI [{worst['ci_low']:.1f}, {worst['ci_high']:.1f}]).")
    else:
        lines.append(f"**Constant velocity: goal not reached.** With every change down to "
                     f"'{labels[FINAL_CONSTANT]}' the largest shortfall is "
                     f"{worst['short by (pp)']:.2f} points at L = {worst['protocol']} m (goal: "
                     f"{goal_constant:g}). The remaining failures are narrow bands of velocities where "
                     f"the greedy step, a bilinear blend of the rules' discrete actions, misses the "
                     f"window of gaps from which the last step clears the obstacle (0.5 - L wide: "
                     f"0.1 m for L = 0.4 m); the shortfall column shows how far each change got.")
    lines.append("The worst single seed of that row: " + ", ".join(
        f"{r['min']:.1f}% (L = {r['protocol']} m)" for _, r in seed_min.iterrows()) + ".")
    if rand_ok:
        lines.append(f"**Random velocity: goal reached.** The agents trained on the test's velocity "
                     f"process ('{labels[FINAL_RANDOM]}') step over in {rand['mean']:.1f}% of "
                     f"the {n_trials} trials (95% CI [{rand['ci_low']:.1f}, {rand['ci_high']:.1f}]), "
                     f"{rand['short by (pp)']:.2f} points below the DP policy ({rand['target']:.1f}%).")
    else:
        lines.append(f"**Random velocity: goal not reached.** The agents trained on the test's velocity "
                     f"process step over in {rand['mean']:.1f}% of the trials, "
                     f"{rand['short by (pp)']:.2f} points below the DP policy ({rand['target']:.1f}%; "
                     f"goal {goal_random:g}).")
    const_random = gaps[(gaps["variant"] == FINAL_CONSTANT) & (gaps["protocol"] == RANDOM)]
    if len(const_random):
        r = const_random.iloc[0]
        lines.append(f"Agents trained at constant velocity only (row '{labels[FINAL_CONSTANT]}') "
                     f"reach {r['mean']:.1f}% on the random protocol: v_obs (the previous second) says "
                     f"nothing about the coming second's velocity, and a policy tuned to a constant "
                     f"velocity leaves no margin for the change.")
    return "\n\n".join(lines)


__all__ = ["ABOVE", "FINAL_CONSTANT", "FINAL_RANDOM", "IMPROVEMENTS", "NOT_KEPT", "OPEN_CHOICES", "Variant",
           "ablation_configs", "agent_rates", "choice_configs", "display_table",
           "evaluate_variants", "gaps_to_target", "get", "goal_verdict", "improved_config",
           "noise_robustness", "not_kept_configs", "paper_distance", "registry",
           "snapshot_interval", "train_or_load", "wide"]
