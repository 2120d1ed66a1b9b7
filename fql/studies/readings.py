"""Which reading of the paper reproduces the paper? The stages of the search behind notebook
``13_which_reading`` (docs/model.md §7.24), each a function of the plan (:class:`Plan`).

- :func:`evaluate`: one point of the space (:mod:`fql.studies.space`) trained through the model
  store, one seed at a time (a rerun loads every agent), and tested under every test-time
  combination: the long per-seed table of the six numbers (:data:`NUMBERS`) and the threshold
  fits (:func:`fql.studies.threshold.step_fit`) per size;
- :func:`evaluate_points`: many points, spread over the default executor;
- stage 1 (:func:`stage1_points`), the pilot (:func:`pilot_points`) and the seed model
  (:func:`fit_model`), the scores (:func:`scores`), the effect model's prediction of the unrun
  half (:func:`predicted_half`), stage 2 (:func:`run_stage2`), the readings within noise of the
  best (:func:`noise_set`) and their confirmation (:func:`confirm`);
- the threshold study (:func:`mechanism_fits`).

A *point* is a dict of search parameters (its training configuration); a *reading* is a point
under one test-time combination (:data:`fql.studies.space.TEST_VARIANTS`), named
``"<point>/t<k>"``. Success rates in %, velocities in m/s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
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
    success_rate,
    test_velocities,
)
from fql.runtime import progress as reporting
from fql.runtime.parallel import default_executor, executor_workers, run_chunks, split
from fql.runtime.seeding import generator
from fql.runtime.settings import check_settings
from fql.storage.paths import Paths
from fql.storage.store import load_or_train
from fql.studies import design, joint, search, space, threshold
from fql.studies import experiments as ex
from fql.studies import paper as pp

# ---- the target -------------------------------------------------------------------------
ABOVE = f"figure3_above_{pp.FIGURE3_THRESHOLD:g}"
TARGETS: dict[str, float] = {
    **{f"table1_{s:g}": float(v) for s, v in pp.TABLE1_SUCCESS.items()},
    ABOVE: 0.0,
    "random": float(pp.RANDOM_SUCCESS),
}
"""The six published numbers (%): Table 1 per size, Figure 3's claim as a rate (no success above
0.12 m/s at 0.2 m: 0 %, docs/model.md §7.23) and the random-velocity rate (about 85 %)."""
NUMBERS = tuple(TARGETS)
TARGET = np.array(list(TARGETS.values()))
NUMBER_LABELS: dict[str, str] = {
    **{f"table1_{s:g}": f"Table 1, L = {s:g} m" for s in pp.TABLE1_SUCCESS},
    ABOVE: f"Figure 3: success above {pp.FIGURE3_THRESHOLD:g} m/s, L = {pp.FIGURE3_SIZE:g} m",
    "random": f"random velocity, L = {pp.TABLE3_SIZE:g} m",
}
SIZES = tuple(float(s) for s in pp.TABLE1_SUCCESS)
VARIANT_LABELS = tuple(
    ", ".join(f"{k}={v}" for k, v in sorted(var.items())) or "greedy, first ties, no learning"
    for var in space.TEST_VARIANTS)


@dataclass(frozen=True)
class Plan:
    """The search's plan (fixed before any result; the notebook's first cells state it).

    ``stage1_generators``: the stage-1 fraction (default the half fraction of
    :data:`fql.studies.space.GENERATORS`); ``stage1_seeds``: seed indices of stage 1 (root
    ``root``); ``pilot_runs`` stage-1 runs drawn at random (stream ``search``) and retrained on
    ``pilot_seeds`` more seeds for the seed model; ``effect_order``: the effect model's highest
    interaction; ``enqueue_observed`` / ``enqueue_predicted``: stage-1 runs and predicted unrun
    points evaluated first in stage 2; ``trials``, ``patience``, ``min_delta`` (log10 units),
    ``stage2_seeds``, ``sampler_seed``: stage 2; ``n_boot``, ``noise_level``: the noise set;
    ``confirm_cap`` points at most, ``confirm_seeds`` seeds under ``confirm_root``:
    confirmation; ``reproduce_level``: a reading reproduces the paper when the joint
    probability of the six numbers on fresh seeds is at least this; ``threshold_seeds``: seeds
    per mechanism of the threshold study; ``n_trials``: random-velocity trials."""

    stage1_generators: tuple[tuple[str, str], ...] = tuple(space.GENERATORS.items())
    stage1_seeds: tuple[int, ...] = (0,)
    root: int = 0
    pilot_runs: int = 32
    pilot_seeds: tuple[int, ...] = (1, 2, 3, 4)
    effect_order: int = 3
    enqueue_observed: int = 8
    enqueue_predicted: int = 8
    trials: int = 100
    patience: int = 30
    min_delta: float = 0.05
    stage2_seeds: tuple[int, ...] = (0, 1, 2)
    sampler_seed: int = 0
    n_boot: int = 2000
    noise_level: float = joint.NOISE_LEVEL
    confirm_cap: int = 12
    confirm_seeds: int = 30
    confirm_root: int = 1
    reproduce_level: float = 0.05
    threshold_seeds: int = 10
    n_trials: int = 1000

    @property
    def generators(self) -> dict[str, str]:
        return dict(self.stage1_generators)


QUICK_PLAN = Plan(stage1_generators=(("H", "ABC"), ("J", "ABD"), ("K", "ACD"), ("L", "BCD"),
                                     ("M", "ABCD"), ("G", "ABE"), ("F", "ACE")),
                  pilot_runs=8, pilot_seeds=(1, 2), effect_order=1, enqueue_observed=2,
                  enqueue_predicted=2, trials=6, patience=3, stage2_seeds=(0, 1), n_boot=200,
                  confirm_cap=2, confirm_seeds=4, threshold_seeds=2, n_trials=100)
"""The quick run's plan (a smoke test in seconds): a 2^(12-7) fraction of resolution III."""


def budget(plan: Plan, base: FQLConfig) -> dict[str, int]:
    """The most agent-episodes each stage can train (a point with one agent per size trains
    ``len(obstacle_sizes)`` agents per seed, one with one agent for all sizes one), by stage:
    ``stage 1``, ``pilot``, ``stage 2``, ``confirmation``, ``threshold`` and ``total``."""
    per = len(base.obstacle_sizes) * base.episodes
    x = design.fraction(space.LETTERS, plan.generators)
    m = space.LETTERS.index("M")
    agents = np.where(x[:, m] > 0, 1, len(base.obstacle_sizes)) * base.episodes
    out = {"stage 1": int(agents.sum() * len(plan.stage1_seeds)),
           "pilot": plan.pilot_runs * len(plan.pilot_seeds) * per,
           "stage 2": plan.trials * len(plan.stage2_seeds) * per,
           "confirmation": (plan.confirm_cap + 1) * plan.confirm_seeds * per,
           "threshold": len(threshold.MECHANISMS) * plan.threshold_seeds * per}
    out["total"] = sum(out.values())
    return out


def budget_used(base: FQLConfig, plan: Plan, points: Sequence[tuple[str, Mapping[str, Any]]],
                trials: pd.DataFrame, chosen: Sequence[str]) -> dict[str, int]:
    """The agent-episodes the search trained, by stage, each (configuration, root seed, seed)
    counted once, in the stage that first trains it (the model store trains it once): stage 1,
    the pilot, stage 2 (its evaluated trials), the confirmation (``chosen`` and the preset)
    and the threshold study; and ``total``."""
    seen: set[tuple[str, int]] = set()
    out: dict[str, int] = {}

    def count(stage: str, cfgs: Sequence[FQLConfig], seeds: Sequence[int]) -> None:
        n = 0
        for cfg in cfgs:
            agents = 1 if one_agent(cfg) else len(cfg.obstacle_sizes)
            for s in seeds:
                key = (cfg.learner_hash(), int(s))
                if key not in seen:
                    seen.add(key)
                    n += agents * cfg.episodes
        out[stage] = out.get(stage, 0) + n

    count("stage 1", [point_config(p, base) for _, p in points], plan.stage1_seeds)
    count("pilot", [point_config(p, base) for _, p in pilot_points(points, plan)], plan.pilot_seeds)
    params = trial_params(trials)
    count("stage 2", [point_config(p, base) for p in params.values()], plan.stage2_seeds)
    fresh = base.replace(seed=plan.confirm_root)
    conf = [point_config(params[p], fresh) for p in chosen] + [fresh]
    count("confirmation", conf, range(plan.confirm_seeds))
    test_fields = {c.name for c in space.TEST_CHOICES}
    mech = [base] + [base.replace(**{k: v for k, v in m.changes.items() if k not in test_fields})
                     for m in threshold.MECHANISMS]
    count("threshold", mech, range(plan.threshold_seeds))
    out["total"] = sum(out.values())
    return out


# ---- evaluation --------------------------------------------------------------------------
def point_config(params: Mapping[str, Any], base: FQLConfig) -> FQLConfig:
    """The training configuration of a point (validated)."""
    return base.replace(**space.params_to_changes(params))


def point_label(params: Mapping[str, Any]) -> str:
    """The point's changes from the preset, as ``field=value`` (``"preset"`` if none)."""
    ch = space.params_to_changes(params)
    return ", ".join(f"{k}={_fmt(v)}" for k, v in sorted(ch.items())) or "preset"


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(f"{x:g}" for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


def one_agent(config: FQLConfig) -> bool:
    """Whether ``config`` trains one agent for every obstacle size (docs/model.md §7.11)."""
    return config.train_sizes == "all"


def trained(config: FQLConfig, paths: Paths, seeds: Sequence[int]) -> TrainedAgents:
    """The agents of ``config`` for ``seeds``, one model-store entry per seed (so that stages
    sharing a seed share its agents), joined along the seed axis."""
    parts = [load_or_train(config, paths, seeds=(int(s),), progress=False, executor=None)
             for s in seeds]
    q = np.concatenate([p.q for p in parts], axis=1)
    return TrainedAgents(q, parts[0].sizes, np.array([int(s) for s in seeds]), config)


def test_numbers(agents: TrainedAgents, config: FQLConfig, n_trials: int) -> dict[str, np.ndarray]:
    """Per seed under the test configuration ``config``: the six numbers (%) and, per size,
    the threshold fit of the sweep (``v_star_<L>`` m/s, ``agreement_<L>``)."""
    vel = test_velocities(config)
    out = evaluate_agents(agents.q, agents.sizes, config)
    rates = success_rate(out)
    at = {s: checks.size_position(s, agents.sizes) for s in SIZES}
    fast = vel > pp.FIGURE3_THRESHOLD
    res = {f"table1_{s:g}": rates[at[s]] for s in SIZES}
    res[ABOVE] = success_rate(out[at[pp.FIGURE3_SIZE]][:, fast])
    res["random"] = success_rate(random_velocity_trials(
        agents.q[at[pp.TABLE3_SIZE]], pp.TABLE3_SIZE, config, n_trials=n_trials))
    vs, ag = threshold.step_fit(out == SUCCESS, vel)
    for s in SIZES:
        res[f"v_star_{s:g}"] = vs[at[s]]
        res[f"agreement_{s:g}"] = ag[at[s]]
    return res


test_numbers.__test__ = False  # not a test


def evaluate(point: str, params: Mapping[str, Any], base: FQLConfig, paths: Paths,
             seeds: Sequence[int], n_trials: int,
             variants: Sequence[Mapping[str, Any]] = space.TEST_VARIANTS) -> pd.DataFrame:
    """One point trained for ``seeds`` (root ``base.seed``) and tested under every test-time
    combination ``variants``: one row per variant and seed (``reading``, ``point``,
    ``variant``, ``seed``, ``one_agent``, the six numbers, the threshold fits)."""
    cfg = point_config(params, base)
    agents = trained(cfg, paths, seeds)
    rows = []
    for k, var in enumerate(variants):
        res = test_numbers(agents, cfg.replace(**var), n_trials)
        for j, s in enumerate(agents.seeds):
            rows.append({"reading": f"{point}/t{k}", "point": point, "variant": k,
                         "seed": int(s), "one_agent": one_agent(cfg),
                         **{c: float(v[j]) for c, v in res.items()}})
    return pd.DataFrame(rows)


def _chunk(items: list[tuple[str, dict[str, Any]]], base: FQLConfig, paths: Paths,
           seeds: tuple[int, ...], n_trials: int) -> list[pd.DataFrame]:
    with reporting.silenced():  # the training runs do not report progress
        return [evaluate(p, params, base, paths, seeds, n_trials) for p, params in items]


def evaluate_points(points: Sequence[tuple[str, Mapping[str, Any]]], base: FQLConfig,
                    paths: Paths, seeds: Sequence[int], n_trials: int) -> pd.DataFrame:
    """:func:`evaluate` of every ``(name, params)``, spread over the default executor (the
    result does not depend on it); every point validated before any work."""
    items = [(str(p), dict(params)) for p, params in points]
    for _, params in items:
        point_config(params, base)
    check_settings()  # the runner's settings, before any work
    executor = default_executor() if len(items) > 1 else None
    chunks = split(len(items), executor_workers(executor))
    seeds = tuple(int(s) for s in seeds)

    def args_of(c: range) -> tuple:
        return items[c.start:c.stop], base, paths, seeds, n_trials

    parts = run_chunks(_chunk, chunks, args_of, executor, None)
    return pd.concat([df for part in parts for df in part], ignore_index=True)


# ---- stage 1, the pilot and the seed model -----------------------------------------------
def stage1_points(plan: Plan) -> tuple[np.ndarray, list[tuple[str, dict[str, Any]]]]:
    """The stage-1 design ``x`` (±1, letters :data:`fql.studies.space.LETTERS`) and its points
    ``("F<run>", params)``."""
    x = design.fraction(space.LETTERS, plan.generators)
    return x, [(f"F{r:04d}", space.row_params(row)) for r, row in enumerate(x)]


def pilot_points(points: Sequence[tuple[str, dict[str, Any]]], plan: Plan
                 ) -> list[tuple[str, dict[str, Any]]]:
    """``plan.pilot_runs`` stage-1 points drawn without replacement from the stream ``search``
    of the root seed (not by their results), in design order."""
    n = min(plan.pilot_runs, len(points))
    pick = np.sort(generator(plan.root, "search", 0).choice(len(points), n, replace=False))
    return [points[i] for i in pick]


def counts(base: FQLConfig, n_trials: int) -> dict[str, int]:
    """The test episodes each number is a rate over (the clip of the seed model)."""
    vel = test_velocities(base)
    return {**{f"table1_{s:g}": base.n_test_velocities for s in SIZES},
            ABOVE: int(np.sum(vel > pp.FIGURE3_THRESHOLD)), "random": int(n_trials)}


def one_agent_map(table: pd.DataFrame) -> dict[str, bool]:
    return dict(zip(table["reading"], table["one_agent"].astype(bool), strict=False))


def fit_model(table: pd.DataFrame, base: FQLConfig, n_trials: int) -> joint.SeedModel:
    """The seed model (:func:`fql.studies.joint.fit_seed_model`) of the replicated readings of
    the long table ``table``."""
    return joint.fit_seed_model(table, NUMBERS, counts(base, n_trials), one_agent_map(table))


def scores(model: joint.SeedModel, table: pd.DataFrame) -> pd.DataFrame:
    """One row per reading of the long table: ``reading``, ``point``, ``variant``, ``n``,
    ``one_agent``, the six means, ``log10 P`` and ``d2`` of the joint criterion,
    ``table1 rms`` (pp) and the mean threshold fits per size."""
    r = joint.summarise(model, table, one_agent_map(table))
    s, d2 = joint.score(model, r, TARGET)
    g = table.groupby("reading", sort=False)
    first = g[["point", "variant"]].first().loc[r.names]
    fits = g[[c for c in table.columns if c.startswith(("v_star_", "agreement_"))]].mean().loc[r.names]
    out = pd.DataFrame({"reading": r.names, "point": first["point"].to_numpy(),
                        "variant": first["variant"].to_numpy(), "n": r.n,
                        "one_agent": r.one_agent})
    for j, n in enumerate(NUMBERS):
        out[n] = r.mean[:, j]
    out["log10 P"] = s
    out["d2"] = d2
    out["table1 rms"] = joint.table1_rms(r.mean, TARGET)
    for c in fits.columns:
        out[c] = fits[c].to_numpy()
    return out


def predicted_half(x: np.ndarray, table: pd.DataFrame, model: joint.SeedModel, plan: Plan
                   ) -> pd.DataFrame:
    """The unrun combinations of the twelve training choices predicted by the effect model
    (:func:`fql.studies.design.fit_effects` of order ``plan.effect_order`` on the stage-1 runs,
    per number and test-time combination): one row per unrun combination and variant with the
    predicted six means (clipped to [0, 100] %) and their joint criterion as for one seed,
    sorted by it. Columns: ``row`` (the combination's index in :func:`fql.studies.design.
    full_factorial` order), ``variant``, the six numbers, ``log10 P``."""
    full = design.full_factorial(len(space.LETTERS))
    run = {tuple(r) for r in x}
    unrun = np.array([i for i, r in enumerate(full) if tuple(r) not in run], dtype=int)
    means = table.groupby(["point", "variant"], sort=False)[list(NUMBERS)].mean()
    m = space.LETTERS.index("M")
    rows = []
    for k in sorted(table["variant"].unique()):
        y = means.xs(k, level="variant").loc[[f"F{r:04d}" for r in range(len(x))]]
        pred = np.column_stack([np.clip(design.predict(design.fit_effects(
            x, y[n].to_numpy(), space.LETTERS, plan.effect_order), full[unrun], space.LETTERS),
            0.0, 100.0) for n in NUMBERS])
        one = full[unrun, m] > 0
        s, _ = joint.joint_probability(model, pred, np.ones(len(unrun)), one, TARGET)
        rows.append(pd.DataFrame({"row": unrun, "variant": k, **{n: pred[:, j] for j, n in
                                                                  enumerate(NUMBERS)},
                                  "log10 P": s}))
    out = pd.concat(rows, ignore_index=True)
    return out.sort_values(["log10 P", "row", "variant"], ascending=[False, True, True],
                           kind="stable").reset_index(drop=True)


def best_per_point(sc: pd.DataFrame) -> pd.DataFrame:
    """The best reading (highest ``log10 P``) of each point, sorted best first."""
    idx = sc.groupby("point", sort=False)["log10 P"].idxmax()
    return sc.loc[idx].sort_values(["log10 P", "point"], ascending=[False, True],
                                   kind="stable").reset_index(drop=True)


# ---- stage 2 -----------------------------------------------------------------------------
def run_stage2(stage1: pd.DataFrame, predicted: pd.DataFrame, points: Mapping[str, dict[str, Any]],
               model: joint.SeedModel, base: FQLConfig, paths: Paths, plan: Plan
               ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The model-based stage: a seeded TPE study (:mod:`fql.studies.search`) told every
    stage-1 point's best score, then ``plan.enqueue_observed`` best stage-1 points and
    ``plan.enqueue_predicted`` best predicted unrun combinations, then its own proposals, each
    trial evaluated on ``plan.stage2_seeds`` under every test-time combination. Returns the
    trials (one row each) and the long per-seed table of every trial."""
    best1 = best_per_point(stage1)
    study = search.make_study(plan.sampler_seed)
    search.tell_prior(study, [(points[p], v) for p, v in zip(best1["point"], best1["log10 P"],
                                                            strict=True)])
    full = design.full_factorial(len(space.LETTERS))
    enq = [points[p] for p in best1["point"].head(plan.enqueue_observed)]
    seen_rows: list[int] = []
    for r in predicted["row"]:
        if len(seen_rows) == plan.enqueue_predicted:
            break
        if int(r) not in seen_rows:
            seen_rows.append(int(r))
    enq += [space.row_params(full[r]) for r in seen_rows]
    tables: list[pd.DataFrame] = []

    def objective(params: dict[str, Any]) -> tuple[float, dict[str, Any]]:
        name = f"T{len(tables):03d}"
        t = evaluate(name, params, base, paths, plan.stage2_seeds, plan.n_trials)
        tables.append(t)
        sc = scores(model, t)
        b = sc.loc[sc["log10 P"].idxmax()]
        return float(b["log10 P"]), {"point": name, "best variant": int(b["variant"])}

    trials = search.run_search(study, objective, plan.trials, plan.patience, plan.min_delta,
                               enqueue=enq)
    return trials, pd.concat(tables, ignore_index=True)


# ---- the noise set and confirmation -------------------------------------------------------
def noise_set(model: joint.SeedModel, table: pd.DataFrame, plan: Plan) -> pd.DataFrame:
    """The readings of ``table`` with their bootstrap uncertainty (stream ``search``, key 1):
    ``log10 P`` with its 5-95 % interval, the rank interval, the share of replicates reaching
    the best reading, and ``within`` (that share at least ``plan.noise_level``); sorted by
    ``log10 P``."""
    r = joint.summarise(model, table, one_agent_map(table))
    boot = joint.bootstrap_scores(model, r, TARGET, plan.n_boot, generator(plan.root, "search", 1))
    s, _ = joint.score(model, r, TARGET)
    best = int(np.argmax(s))
    share, within = joint.within_noise(boot, best, plan.noise_level)
    ranks = joint.rank_intervals(boot)
    lo, hi = np.percentile(boot, [5.0, 95.0], axis=1)
    out = pd.DataFrame({"reading": r.names, "log10 P": s, "log10 P 5%": lo, "log10 P 95%": hi,
                        "rank 5%": ranks[:, 0], "rank 95%": ranks[:, 1], "share": share,
                        "within": within})
    return out.sort_values(["log10 P", "reading"], ascending=[False, True],
                           kind="stable").reset_index(drop=True)


def chosen_points(noise: pd.DataFrame, plan: Plan) -> list[str]:
    """The points of the readings within noise, best first, at most ``plan.confirm_cap``."""
    out: list[str] = []
    for name in noise.loc[noise["within"], "reading"]:
        p = name.split("/")[0]
        if p not in out:
            out.append(p)
    return out[:plan.confirm_cap]


def confirm(chosen: Sequence[tuple[str, Mapping[str, Any]]], base: FQLConfig, paths: Paths,
            plan: Plan) -> pd.DataFrame:
    """Every chosen point (and the preset, ``"preset"``) retrained on ``plan.confirm_seeds``
    fresh seeds under root ``plan.confirm_root`` and tested under every test-time
    combination: the long per-seed table."""
    fresh = base.replace(seed=plan.confirm_root)
    pts = [(str(p), dict(params)) for p, params in chosen]
    if not any(space.params_to_changes(params) == {} for _, params in pts):
        pts.append(("preset", space.row_params(-np.ones(len(space.LETTERS), dtype=int))))
    return evaluate_points(pts, fresh, paths, range(plan.confirm_seeds), plan.n_trials)


def prediction_intervals(model: joint.SeedModel, table: pd.DataFrame, level: float = 0.95
                         ) -> pd.DataFrame:
    """Per reading and number, the marginal ``level`` prediction interval of one further seed
    (a t with :meth:`fql.studies.joint.SeedModel.nu` df around the mean, scale ``(1 + 1/n)``
    times the moderated variance), clipped to [0, 100] %, and whether the paper's value lies in
    it: long format ``reading``, ``number``, ``mean``, ``low``, ``high``, ``paper``, ``inside``."""
    from scipy import stats

    r = joint.summarise(model, table, one_agent_map(table))
    sd = np.sqrt(model.variance(r.mean, r.phi) * (1.0 + 1.0 / r.n)[:, None])
    nu = model.nu(r.n)
    finite = np.where(np.isinf(nu), 1.0, nu)
    t = np.where(np.isinf(nu), stats.norm.ppf(0.5 + level / 2), stats.t.ppf(0.5 + level / 2, finite))
    lo = np.clip(r.mean - t[:, None] * sd, 0.0, 100.0)
    hi = np.clip(r.mean + t[:, None] * sd, 0.0, 100.0)
    rows = [{"reading": name, "number": n, "mean": r.mean[i, j], "low": lo[i, j], "high": hi[i, j],
             "paper": TARGET[j], "inside": bool(lo[i, j] <= TARGET[j] <= hi[i, j])}
            for i, name in enumerate(r.names) for j, n in enumerate(NUMBERS)]
    return pd.DataFrame(rows)


def empirical(model: joint.SeedModel, table: pd.DataFrame) -> pd.DataFrame:
    """Per reading with 3 seeds or more: the model-light joint probability
    (:func:`fql.studies.joint.empirical_joint`)."""
    rows = []
    for name, g in table.groupby("reading", sort=False):
        if len(g) >= 3:
            rows.append({"reading": name, "empirical P": joint.empirical_joint(
                model, g[list(NUMBERS)].to_numpy(float), TARGET, bool(g["one_agent"].iloc[0]))})
    return pd.DataFrame(rows)


# ---- the threshold study -----------------------------------------------------------------
def mechanism_fits(base: FQLConfig, paths: Paths, plan: Plan) -> pd.DataFrame:
    """Every mechanism of :data:`fql.studies.threshold.MECHANISMS` (and the preset) trained on
    ``plan.threshold_seeds`` seeds (root ``base.seed``) and tested: the long per-seed fit
    table (``mechanism``, ``group``, ``size``, ``seed``, ``v_star``, ``agreement``, ``rate``).
    Test-time mechanisms test the preset's agents."""
    rows = []
    mechs = [threshold.Mechanism("preset", "preset", {}, "the readings of docs/model.md §2-4"),
             *threshold.MECHANISMS]
    test_fields = {c.name for c in space.TEST_CHOICES}
    for m in mechs:
        train = {k: v for k, v in m.changes.items() if k not in test_fields}
        test = {k: v for k, v in m.changes.items() if k in test_fields}
        cfg = base.replace(**train) if train else base
        agents = trained(cfg, paths, range(plan.threshold_seeds))
        tcfg = cfg.replace(**test) if test else cfg
        vel = test_velocities(tcfg)
        out = evaluate_agents(agents.q, agents.sizes, tcfg)
        vs, ag = threshold.step_fit(out == SUCCESS, vel)
        rates = success_rate(out)
        for i, s in enumerate(agents.sizes):
            for j, seed in enumerate(agents.seeds):
                rows.append({"mechanism": m.name, "group": m.group, "size": float(s),
                             "seed": int(seed), "v_star": float(vs[i, j]),
                             "agreement": float(ag[i, j]), "rate": float(rates[i, j])})
    return pd.DataFrame(rows)


def threshold_study(base: FQLConfig, paths: Paths, plan: Plan, searched: Sequence[pd.DataFrame]
                    ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, dict[float, float]]:
    """The threshold study: the mechanisms' per-seed fits (:func:`mechanism_fits`), their table
    with the signature flags (:func:`fql.studies.threshold.mechanism_table`), the signature of
    every reading of the score tables ``searched``, and the thresholds Table 1 implies."""
    v_range = (base.test_v_low, base.test_v_high)
    fits = mechanism_fits(base, paths, plan)
    table = threshold.mechanism_table(fits, SIZES, v_range)
    sig = signature_count(pd.concat(list(searched), ignore_index=True), v_range)
    return fits, table, sig, threshold.implied_thresholds(pp.TABLE1_SUCCESS, *v_range)


def signature_count(sc: pd.DataFrame, v_range: tuple[float, float]) -> pd.DataFrame:
    """Per reading of a score table: the :func:`fql.studies.threshold.signature` flags of its
    mean threshold fits."""
    rows = []
    for _, r in sc.iterrows():
        sig = threshold.signature({s: r[f"v_star_{s:g}"] for s in SIZES},
                                  {s: r[f"agreement_{s:g}"] for s in SIZES}, v_range)
        rows.append({"reading": r["reading"], **sig})
    return pd.DataFrame(rows)


# ---- the stages as the notebook runs them -------------------------------------------------
@dataclass
class Stage1:
    """Stage 1's results: the long per-seed tables of the runs (``runs``) and of the pilot
    (``pilot``), the seed model, the runs' scores (``scores``, one row per reading), each
    run's best reading (``best``), the predicted unrun half (``predicted``) and the effect
    model of the best ``log10 P`` per run (``effects``, order 2)."""

    runs: pd.DataFrame
    pilot: pd.DataFrame
    model: joint.SeedModel
    scores: pd.DataFrame
    best: pd.DataFrame
    predicted: pd.DataFrame
    effects: dict[str, float]


def run_stage1(x: np.ndarray, points: Sequence[tuple[str, dict[str, Any]]], base: FQLConfig,
               paths: Paths, plan: Plan) -> Stage1:
    """Stage 1 (the runs, the pilot, the seed model fitted on the pilot's readings with their
    stage-1 seed, the scores, the predicted half and the effects)."""
    runs = evaluate_points(points, base, paths, plan.stage1_seeds, plan.n_trials)
    pilot = evaluate_points(pilot_points(points, plan), base, paths, plan.pilot_seeds, plan.n_trials)
    replicated = pd.concat([runs[runs["point"].isin(pilot["point"])], pilot], ignore_index=True)
    model = fit_model(replicated, base, plan.n_trials)
    sc = scores(model, runs)
    best = best_per_point(sc)
    order = min(2, design.clear_order(plan.generators, len(space.LETTERS)))
    y = best.set_index("point").loc[[p for p, _ in points], "log10 P"].to_numpy()
    return Stage1(runs, pilot, model, sc, best, predicted_half(x, runs, model, plan),
                  design.fit_effects(x, y, space.LETTERS, order))


def trial_params(trials: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """The parameters of every evaluated stage-2 trial, by its point name."""
    ev = trials[trials["evaluated"]]
    return {r["point"]: {c.name: r[c.name] for c in space.SEARCHED} for _, r in ev.iterrows()}


@dataclass
class Confirmation:
    """The noise set of stage 2 (``noise``), the points retrained (``chosen``), their long
    per-seed table on fresh seeds (``seeds``, every test-time reading), the scores of every
    reading retrained (``all``), the confirmed readings (those within noise, and the preset's
    greedy reading) with their bootstrap and empirical probabilities (``confirmed``), the
    confirmed readings' per-seed rows (``confirmed_seeds``), their 95 % prediction intervals
    (``intervals``) and the seed model's check on the held-out fresh seeds (``check``)."""

    noise: pd.DataFrame
    chosen: list[str]
    seeds: pd.DataFrame
    all: pd.DataFrame
    confirmed: pd.DataFrame
    confirmed_seeds: pd.DataFrame
    intervals: pd.DataFrame
    check: pd.DataFrame


def run_confirmation(model: joint.SeedModel, stage2: pd.DataFrame, trials: pd.DataFrame,
                     base: FQLConfig, paths: Paths, plan: Plan) -> Confirmation:
    """The noise set of stage 2, its points retrained on fresh seeds (:func:`confirm`), and the
    confirmed readings scored with their uncertainty."""
    noise = noise_set(model, stage2, plan)
    chosen = chosen_points(noise, plan)
    params = trial_params(trials)
    seeds = confirm([(p, params[p]) for p in chosen], base, paths, plan)
    every = scores(model, seeds)
    within = set(noise.loc[noise["within"], "reading"])
    keep = every["reading"].isin(within) | (every["reading"] == "preset/t0")
    conf_seeds = seeds[seeds["reading"].isin(every.loc[keep, "reading"])]
    boot = noise_set(model, conf_seeds, plan).drop(columns=["within", "share"])
    confirmed = every[keep].merge(boot, on=["reading", "log10 P"]).merge(
        empirical(model, conf_seeds), on="reading", how="left")
    confirmed = confirmed.sort_values(["log10 P", "reading"], ascending=[False, True],
                                      kind="stable").reset_index(drop=True)
    return Confirmation(noise, chosen, seeds, every, confirmed, conf_seeds,
                        prediction_intervals(model, conf_seeds),
                        joint.loo_check(model, seeds, one_agent_map(seeds)))


def reached_numbers(model: joint.SeedModel, tables: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Per number: how many readings of ``tables`` (those with three seeds or more) there are,
    and how many hold the paper's value inside their 95 % prediction interval."""
    t = pd.concat(tables, ignore_index=True)
    n = t.groupby("reading")["seed"].transform("size")
    iv = prediction_intervals(model, t[n >= 3])
    g = iv.groupby("number", sort=False)
    return pd.DataFrame({"number": list(g.groups), "readings": g.size().to_numpy(),
                         "inside": g["inside"].sum().to_numpy().astype(int)})


# ---- Tables 2 and 3: the shape of the sequences (reported, not in the criterion) ---------
def has_paper_shape(steps: Sequence[float], success: bool, long_step: float = 0.45) -> bool:
    """Tables 2 and 3's shape: a successful episode whose last step is the longest action
    (>= ``long_step`` m) and is preceded by a step shorter than the one before it."""
    s = [float(v) for v in steps]
    return bool(success and len(s) >= 3 and s[-1] >= long_step and s[-2] < s[-3])


def shape_shares(agents: TrainedAgents, n_trials: int, trial: int = 0) -> dict[str, float]:
    """Share of seeds (%) whose greedy episode has :func:`has_paper_shape`: at Table 2's
    conditions (0.2 m, 0.1 m/s constant, as notebook 05) and Table 3's (0.1 m, random velocity,
    the draws of trial ``trial``, as notebook 06); NaN where that size was not trained."""
    out = {}
    for key, size in (("table2_shape", pp.TABLE2_SIZE), ("table3_shape", pp.TABLE3_SIZE)):
        if checks.size_position(size, agents.sizes) is None:
            out[key] = math.nan
            continue
        hits = []
        for seed in agents.seeds:
            if key == "table2_shape":
                t = ex.trace_constant(agents, size, int(seed), pp.TABLE2_V)
            else:
                t = ex.trace_random(agents, size, int(seed), trial, n_trials)
            hits.append(has_paper_shape(t["step_length"], str(t["outcome"].iloc[-1]) == "success"))
        out[key] = 100.0 * float(np.mean(hits))
    return out


__all__ = ["ABOVE", "Confirmation", "budget_used", "NUMBERS", "Stage1", "reached_numbers", "run_confirmation",
           "run_stage1", "trial_params", "NUMBER_LABELS", "Plan", "QUICK_PLAN", "SIZES", "TARGET",
           "TARGETS", "VARIANT_LABELS", "best_per_point", "budget", "chosen_points", "confirm",
           "counts", "empirical", "evaluate", "evaluate_points", "fit_model", "has_paper_shape",
           "mechanism_fits", "noise_set", "one_agent", "one_agent_map", "pilot_points",
           "point_config", "point_label", "predicted_half", "prediction_intervals", "run_stage2",
           "scores", "shape_shares", "signature_count", "stage1_points", "test_numbers",
           "threshold_study", "trained"]
