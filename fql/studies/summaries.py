"""What the results say, in a few sentences and one table, read from the tables the notebooks
wrote: the paper's headline numbers beside ours (:func:`glance_table`, the report's "At a glance"
and the README's), where the paper preset and the closest reading stand (:func:`open_choices_text`,
notebooks 03, 06, 10) and what goes beyond the paper (:func:`beyond_text`, notebooks 08-09).
Nothing here is typed by hand: a changed table changes the text (tests/test_readme.py)."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from fql.storage.paths import Paths
from fql.studies.variants import FINAL_CONSTANT, FINAL_RANDOM, RANDOM, get

DASH = "–"


def ci(low: float, high: float, decimals: int = 1) -> str:
    """A confidence interval as ``[low, high]``."""
    if not (np.isfinite(low) and np.isfinite(high)):
        return DASH
    return f"[{low:.{decimals}f}, {high:.{decimals}f}]"


def _csv(paths: Paths, name: str) -> pd.DataFrame | None:
    """Table ``name`` of ``paths``, or None if it is not written."""
    f = paths.table(name)
    return pd.read_csv(f) if f.exists() else None


def glance_table(paths: Paths) -> pd.DataFrame | None:
    """The paper's headline numbers beside ours, read from the tables the paper notebooks
    wrote (rows whose table is missing are left out; ``None`` if all are missing)."""
    rows = []
    t1 = _csv(paths, "03_table1")
    if t1 is not None:
        for r in t1.itertuples():
            rows.append((f"Table 1: success rate, L_obs = {r.size:g} m (%)", f"{r.paper:.1f}",
                         f"{r.mean:.1f} {ci(r.ci_low, r.ci_high)}", f"{r.seeds}"))
    f3 = _csv(paths, "04_figure3_threshold")
    if f3 is not None:
        for r in f3[np.isfinite(f3["paper"])].itertuples():
            rows.append((f"Figure 3, L_obs = {r.size:g} m: success above {r.paper:g} m/s (%)",
                         "0 (no success above it)",
                         f"{r.success_above_paper_threshold:.1f} (mean over seeds)", f"{r.seeds}"))
    t2, s2 = _csv(paths, "05_table2"), _csv(paths, "05_table2_seeds")
    if t2 is not None and s2 is not None:
        replay = t2["replay_outcome"].fillna("").astype(str)
        replay = replay[replay != ""]
        ok = int(s2.loc[s2["outcome"] == "success", "seeds"].sum())
        rows.append(("Table 2 (v = 0.1 m/s, L_obs = 0.2 m): episode",
                     f"{replay.iloc[-1]} at step {len(replay)} (replayed in our model)",
                     f"{ok} of {int(s2['seeds'].sum())} seeds step over", f"{int(s2['seeds'].sum())}"))
    t3 = _csv(paths, "06_table3_random_velocity")
    if t3 is not None:
        for r in t3.itertuples():
            rows.append((f"Table 3: {r.what}", f"{r.paper:g} (about)",
                         f"{r.mean:.1f} {ci(r.ci_low, r.ci_high)}", f"{r.seeds}"))
    if not rows:
        return None
    return pd.DataFrame(rows, columns=["what", "paper", "ours (mean [95% CI] over seeds)", "seeds"])



def table_of(paths: Paths, name: str) -> pd.DataFrame:
    """Table ``name`` of ``paths``; a missing one is named with what to run."""
    df = _csv(paths, name)
    if df is None:
        raise FileNotFoundError(f"table {name!r} is missing from {paths.tables}: run make reproduce")
    return df


def _pct(x: float) -> str:
    """A success rate (%) with one decimal, a whole number without it (100, not 100.0)."""
    return f"{float(x):.1f}".removesuffix(".0")


def _slashed(values) -> str:
    return " / ".join(_pct(v) for v in values)


def _lead(cell: str) -> float:
    """The mean of a ``"mean [low, high]"`` cell."""
    return float(str(cell).split()[0])


def _column(df: pd.DataFrame, prefix: str) -> str:
    hits = [c for c in df.columns if c.startswith(prefix)]
    if not hits:
        raise ValueError(f"no column starting with {prefix!r} in {list(df.columns)}")
    return hits[0]


def open_choices_text(paths: Paths) -> str:
    """Where the paper preset stands against the paper, and which
    reading of the open choices (notebook 10) comes closest to the paper's Table 1."""
    t1, t3 = table_of(paths, "03_table1"), table_of(paths, "06_table3_random_velocity")
    dist = table_of(paths, "10_distance_to_paper")
    above = int((t1["mean"] > t1["paper"]).sum())
    r3 = t3.iloc[0]
    rand = "more" if r3["mean"] > r3["paper"] else "less"
    best = dist.loc[dist["rms gap to paper (pp)"].idxmin()]
    preset = dist[dist["variant"] == "paper"].iloc[0]
    n_changes = len(get(str(best["variant"])).changes)
    combined = (f" That row combines {n_changes} readings and was added after the single-choice "
                "rows were seen: a reading the data suggested, not a test." if n_changes > 1 else "")
    return (f"At constant velocity the paper preset's agents succeed more often than the paper's "
            f"at {above} of the {len(t1)} sizes; against the random velocity {rand} often "
            f"({_pct(r3['mean'])}% against about {r3['paper']:g}%). Notebook `10_open_choices` "
            f"retrains the agents under each other reading of what the paper leaves open "
            f"(docs/model.md §7): closest to the paper's Table 1 is **{best['label']}**, "
            f"{best['rms gap to paper (pp)']:.1f} points from it (root-mean-square over the sizes), "
            f"against {preset['rms gap to paper (pp)']:.1f} for the paper preset.{combined}\n")


def beyond_text(paths: Paths) -> str:
    """The bound, the DP optimum, the baselines and the
    improved FQL (notebooks 08 and 09), in one bullet each."""
    bound, check = table_of(paths, "08_bound"), table_of(paths, "08_dp_check")
    const, rand = table_of(paths, "08_baselines_constant"), table_of(paths, "08_baselines_random")
    abl, short = table_of(paths, "09_ablation"), table_of(paths, "09_ablation_shortfall")
    kept = table_of(paths, "09_not_kept")
    sizes = " / ".join(f"{s:g}" for s in bound["L_obs (m)"])
    cont = bound[_column(bound, "continuous")]
    disc = bound[_column(bound, "discrete")]
    dp_pred, dp_pol = rand["DP optimum (predicted)"], rand["DP policy"]
    diff = check["difference (standard errors)"].abs().max()
    trials = int(check["trials"].iloc[0])
    search, fql_col = const["A* search"], const[_column(const, "FQL")]
    tab_name = _column(const, "tabular Q")
    tab = const[tab_name].map(_lead)
    grid = tab_name.split()[2]
    search_text = ("reaches the discrete bound exactly" if (search == const["bound, discrete steps"]).all()
                   else f"succeeds {_slashed(search)}%")
    fql_mean = fql_col.map(_lead)
    beats = ("beats the paper preset's FQL at every size" if (tab > fql_mean).all()
             else "does not beat the paper preset's FQL at every size")
    final = abl[(abl["variant"] == FINAL_CONSTANT) & (abl["protocol"] != RANDOM)]
    final_short = short.loc[short["variant"] == FINAL_CONSTANT, [f"{s:g}" for s in bound["L_obs (m)"]]]
    noisy = abl[(abl["variant"] == FINAL_RANDOM) & (abl["protocol"] == RANDOM)].iloc[0]
    noisy_short = float(short.loc[short["variant"] == FINAL_RANDOM, RANDOM].iloc[0])
    changes = [c.removeprefix("+ ") for c in short["change"].iloc[1:]
               if short.loc[short["change"] == c, "variant"].iloc[0] != FINAL_RANDOM]
    base = kept[kept["order"] == 0]
    base_mean = base.set_index("protocol")["mean"]
    others = kept[kept["order"] > 0]
    delta = others["mean"].to_numpy() - base_mean.loc[others["protocol"]].to_numpy()
    largest = max(others["protocol"][others["protocol"] != RANDOM], key=float)
    at_largest = delta[(others["protocol"] == largest).to_numpy()]
    tried = [lab.removeprefix(str(base["label"].iloc[0])).removeprefix(" + ")
             for lab in others.drop_duplicates("variant")["label"]]
    n_trials = int(re.search(r"(\d+) trials", " ".join(table_of(paths, "08_dp_convergence").columns))[1])
    worst = float(final_short.max(axis=1).iloc[0])
    bullets = [
        f"**The bound** (docs/model.md §8.2). At constant velocity some step sequence steps over "
        f"the obstacle at {_slashed(cont)}% of the test velocities with continuous steps and "
        f"{_slashed(disc)}% with the 5 discrete steps, for L_obs = {sizes} m (exact reachability, "
        f"no sampling). Against the random velocity the best policy on (d_obs, v_obs) (value "
        f"iteration, grid-converged; §8.3) succeeds in {_slashed(dp_pol)}% of the {n_trials} trials "
        f"(its predicted success probability: {_slashed(dp_pred)}%; {trials:,} further trials agree "
        f"with the prediction within {diff:.1f} standard errors).",
        f"**Baselines.** A* over the discrete steps with a constant-velocity prediction, replanning "
        f"each step (§8.4), {search_text}; tabular Watkins Q on the FIS's own {grid} grid (§8.5) "
        f"{beats} ({_slashed(tab)}%).",
        f"**An FQL that reaches the bound** (§8.1). Adding one change at a time "
        f"({'; '.join(changes)}) gives {_slashed(final['mean'])}%, at most {worst:.1f} "
        f"points below the bound at any size; trained on the test's velocity process it reaches "
        f"{_pct(noisy['mean'])}% at random velocity, {noisy_short:.1f} points below the DP policy. "
        f"Tried and not kept, each added alone to the row '{base['label'].iloc[0]}' "
        f"({'; '.join(tried)}): at most {max(delta.max(), 0.0):.1f} points gained anywhere, "
        f"{at_largest.min():+.1f} to {at_largest.max():+.1f} points at L_obs = {float(largest):g} m.",
    ]
    return "".join(f"- {b}\n" for b in bullets)
