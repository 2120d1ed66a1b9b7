"""The text of notebook ``13_which_reading`` and of the report's section "Which reading
reproduces the paper": the plan (written before any result), the tables shown, the verdict and
the threshold account, each computed from the study's tables (:mod:`fql.studies.readings`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from fql.model.config import FQLConfig
from fql.studies import design, joint, space, threshold
from fql.studies import paper as pp
from fql.studies.readings import (
    NUMBER_LABELS,
    NUMBERS,
    SIZES,
    TARGETS,
    VARIANT_LABELS,
    Plan,
    budget,
)

REPORT_TITLE = "Which reading reproduces the paper"


def _m(x: float) -> str:
    return f"{x / 1e6:.1f} M"


def plan_blocks(plan: Plan, base: FQLConfig) -> list[str]:
    """The plan as Markdown blocks: the question, the target and the criterion, the space, the
    stages with their seeds, the stopping rule, the confirmation, the verdict's rule, the
    threshold study and the budget (the values are the run's plan)."""
    b = budget(plan, base)
    gens = ", ".join(f"{g} = {w}" for g, w in plan.generators.items())
    res = design.resolution(plan.generators, len(space.LETTERS))
    runs = 2 ** (len(space.LETTERS) - len(plan.generators))
    two = "; ".join(f"{c.letter} `{c.name}` ({_lv(c.levels[0])} / {_lv(c.levels[1])})"
                    for c in space.TWO_LEVEL)
    cont = "; ".join(f"`{c.name}` in [{c.bounds[0]:g}, {c.bounds[1]:g}] on a grid of {c.step:g} "
                     f"(the preset {c.preset:g})" for c in space.CONTINUOUS)
    return [
        "**Question.** Under which reading of the paper's open choices (docs/model.md §7) are "
        "its six published numbers most probable together, and is that reading's probability "
        "high enough to say it reproduces the paper? And which mechanism, if any, makes the "
        "paper's velocity threshold?",
        "**Target.** Table 1's success rates " + " / ".join(
            f"{v:g}" for v in pp.TABLE1_SUCCESS.values()) + " % at L_obs = " + " / ".join(
            f"{s:g}" for s in pp.TABLE1_SUCCESS) + " m (the constant-velocity sweep of "
        f"{base.n_test_velocities} velocities); Figure 3's claim that nothing succeeds above "
        f"{pp.FIGURE3_THRESHOLD:g} m/s at {pp.FIGURE3_SIZE:g} m, as the success rate over the "
        "sweep's velocities above it (0 % in the paper, docs/model.md §7.23); the random-"
        f"velocity rate ({pp.TABLE3_BASE:g} + U[-{pp.TABLE3_AMPLITUDE:g}, "
        f"{pp.TABLE3_AMPLITUDE:g}] m/s, {pp.TABLE3_SIZE:g} m, {plan.n_trials} trials), about "
        f"{pp.RANDOM_SUCCESS:g} %.",
        "**Criterion (the objective).** The joint probability of the six published numbers "
        "under a reading's distribution over seeds (`fql.studies.joint`): per number a "
        "quasi-binomial seed variance `phi p (1 - p)` at the reading's mean `p`, the dispersion "
        "`phi` of each reading moderated towards an empirical-Bayes prior fitted over readings; "
        "correlations by construction (the four sizes are independent agents; Table 1 at "
        "0.2 m and Figure 3's number share an agent, and so do Table 1 at 0.1 m and the random-"
        "velocity rate; one agent for all sizes: a pooled full correlation); one further seed "
        "predicted as a multivariate t. `log10 P`: the log10 probability that one run of the "
        "reading lies at least as far from the reading's mean as the paper's six numbers (0: "
        "the paper's vector is the mean). Checked on held-out seeds of the confirmation (the "
        "coverage of the 50, 90 and 99 % prediction regions) and by a model-light empirical "
        "probability (the share of a reading's own held-out seeds at least as far out). Beside "
        "it, never mixed into it: the Table-1-only distance, the rms of the four Table 1 "
        "differences (pp).",
        f"**Space.** Twelve two-level training choices: {two}. The test-time choices, every "
        "trained reading tested under each of their six meaningful combinations: "
        + "; ".join(f"t{k} {lab}" for k, lab in enumerate(VARIANT_LABELS)) + ". In the model-"
        f"based stage also: `reward_point` = \"body\", and {cont}.",
        f"**Stage 1 (factorial).** The 2^({len(space.LETTERS)}-{len(plan.generators)}) fraction "
        f"({runs} runs; {gens}; resolution {design.roman(res)}) of the twelve training choices, "
        f"seed {', '.join(map(str, plan.stage1_seeds))} per size under root seed {plan.root}, "
        f"{base.episodes:,} episodes, every run under the six test-time combinations. Pilot: "
        f"{plan.pilot_runs} runs drawn at random (stream `search` of the root seed, not by "
        f"result) retrained on seeds {', '.join(map(str, plan.pilot_seeds))}; the seed model is "
        f"fitted on them. An effect model of order {plan.effect_order} (main effects up to "
        f"{plan.effect_order}-factor interactions, per number and test-time combination) "
        "predicts every unrun combination of the twelve choices.",
        f"**Stage 2 (model-based).** Optuna's TPE sampler (multivariate, seed "
        f"{plan.sampler_seed}) over the searched choices, told every stage-1 run's best "
        f"reading first; then the {plan.enqueue_observed} best stage-1 runs and the "
        f"{plan.enqueue_predicted} best predicted unrun combinations, then its own proposals; "
        f"each trial on seeds {', '.join(map(str, plan.stage2_seeds))}. Stopping rule: "
        f"{plan.trials} trials, or earlier once {plan.patience} trials in a row have not "
        f"raised the best `log10 P` by {plan.min_delta:g}.",
        f"**Confirmation.** Every stage-2 reading within noise of the best (the reading whose "
        f"parametric-bootstrap score, {plan.n_boot} replicates, reaches the best's in at least "
        f"{100 * plan.noise_level:g} % of them), at most {plan.confirm_cap} training points "
        f"(the best first), and the preset, retrained on {plan.confirm_seeds} fresh seeds under "
        f"root seed {plan.confirm_root}; their scores with 5-95 % bootstrap intervals of "
        "`log10 P` and of the rank.",
        f"**Verdict (rule fixed here).** A confirmed reading reproduces the paper if its joint "
        f"probability on the fresh seeds is at least {plan.reproduce_level:g} (the paper's six "
        f"numbers inside its {100 * (1 - plan.reproduce_level):g} % prediction region); else "
        "the closest confirmed reading, its probability, the numbers outside its 95 % marginal "
        "prediction intervals, and the numbers that no reading evaluated on three seeds or more "
        "holds inside its interval.",
        f"**Threshold.** Each mechanism of docs/model.md §7.25, one change from the preset, on "
        f"{plan.threshold_seeds} seeds; per size the step fit of the sweep (the threshold "
        f"`v*` that best separates successes below from failures above, and the share of "
        f"velocities it classifies right); the paper's signature: a clean step (at least "
        f"{threshold.CLEAN:g}) at every size, inside the test range, falling as L_obs grows. The "
        "same fits for every reading of the search.",
        "**Budget** (agent-episodes at most; a rerun loads every agent from the model store): "
        + ", ".join(f"{k} {_m(v)}" for k, v in b.items() if k != "total")
        + f"; total {_m(b['total'])}, against the {_m(51.2e6)} of the earlier screening (256 "
        "readings x 4 sizes x 5 seeds). Planned wall time: a few minutes of the CI's two cores "
        "from nothing.",
    ]


def _lv(v) -> str:
    return f'"{v}"' if isinstance(v, str) else f"{v:g}" if isinstance(v, float) else str(v)


def space_table() -> pd.DataFrame:
    """Every choice of the space with its kind, levels or range, the paper's words and where
    docs/model.md discusses it."""
    rows = []
    for c in (*space.TWO_LEVEL, *space.TEST_CHOICES, *space.CATEGORICAL, *space.CONTINUOUS):
        what = (f"[{c.bounds[0]:g}, {c.bounds[1]:g}] step {c.step:g}, preset {c.preset:g}"
                if c.kind == "continuous" else " / ".join(_lv(v) for v in c.levels))
        rows.append({"choice": c.name, "letter": c.letter, "kind": c.kind, "acts": c.acts,
                     "levels (preset first)": what, "reading": c.reading,
                     "the paper's words": c.words, "docs/model.md": c.section})
    return pd.DataFrame(rows)


def shown(sc: pd.DataFrame, labels: dict[str, str], noise: pd.DataFrame | None = None,
          n: int | None = None, decimals: int = 1) -> pd.DataFrame:
    """A score table for reading: the reading, its changes, the test-time combination, seeds,
    the six means, ``log10 P`` (with its bootstrap interval and rank interval when the table,
    or ``noise`` merged into it, has them; the empirical probability when it has it), the
    Table-1 rms and the threshold at 0.2 m."""
    t = sc if n is None else sc.head(n)
    if noise is not None:
        t = t.merge(noise, on=["reading", "log10 P"], how="left")
    with_boot = "log10 P 5%" in t.columns
    rows = []
    for _, r in t.iterrows():
        row = {"reading": r["reading"], "changes": labels.get(r["point"], ""),
               "test": VARIANT_LABELS[int(r["variant"])], "seeds": int(r["n"])}
        row.update({NUMBER_LABELS[k]: round(float(r[k]), decimals) for k in NUMBERS})
        row["log10 P"] = round(float(r["log10 P"]), 2)
        if with_boot:
            row["log10 P 5-95 %"] = f"[{r['log10 P 5%']:.2f}, {r['log10 P 95%']:.2f}]"
            row["rank 5-95 %"] = f"[{r['rank 5%']:.0f}, {r['rank 95%']:.0f}]"
        if "empirical P" in t.columns:
            row["empirical P"] = round(float(r["empirical P"]), 3)
        row["Table 1 rms (pp)"] = round(float(r["table1 rms"]), decimals)
        row["v* at 0.2 m (m/s)"] = round(float(r["v_star_0.2"]), 3)
        rows.append(row)
    return pd.DataFrame(rows)


def verdict(confirmed: pd.DataFrame, intervals: pd.DataFrame, reached: pd.DataFrame,
            labels: dict[str, str], plan: Plan) -> str:
    """The answer, as Markdown, from the confirmed readings (``confirmed``: scores, bootstrap
    intervals, empirical probabilities), their 95 % marginal prediction intervals
    (``intervals``), the numbers reached by any reading on three seeds or more (``reached``:
    ``number``, ``readings``, ``inside``) and the plan's rule."""
    best = confirmed.sort_values(["log10 P", "reading"], ascending=[False, True]).iloc[0]
    nb = best
    e = float(best.get("empirical P", math.nan))
    p = 10.0 ** float(best["log10 P"])
    iv = intervals[intervals["reading"] == best["reading"]].set_index("number")
    name = f"**{best['reading']}** ({labels.get(best['point'], '')}; test: " \
           f"{VARIANT_LABELS[int(best['variant'])]})"
    where = "; ".join(f"{NUMBER_LABELS[n]}: {iv.loc[n, 'mean']:.1f} [{iv.loc[n, 'low']:.1f}, "
                      f"{iv.loc[n, 'high']:.1f}] against {TARGETS[n]:g}" for n in NUMBERS)
    lines = []
    if p >= plan.reproduce_level:
        lines.append(f"**A reading reproduces the paper.** On {int(best['n'])} fresh seeds, "
                     f"{name} gives the paper's six numbers a joint probability of {p:.3g} "
                     f"(log10 {best['log10 P']:.2f}, 5-95 % bootstrap [{nb['log10 P 5%']:.2f}, "
                     f"{nb['log10 P 95%']:.2f}]; empirical {e:.3g}), at least the "
                     f"{plan.reproduce_level:g} the plan asks. Its 95 % prediction intervals: "
                     f"{where}.")
    else:
        out = [n for n in NUMBERS if not iv.loc[n, "inside"]]
        lines.append(f"**No reading of the family reproduces the paper.** The closest, on "
                     f"{int(best['n'])} fresh seeds: {name}, joint probability {p:.2g} (log10 "
                     f"{best['log10 P']:.2f}, 5-95 % bootstrap [{nb['log10 P 5%']:.2f}, "
                     f"{nb['log10 P 95%']:.2f}]; empirical {e:.2g}), below the "
                     f"{plan.reproduce_level:g} the plan asks. Its 95 % prediction intervals: "
                     f"{where}. Outside them: "
                     + (", ".join(NUMBER_LABELS[n] for n in out) if out else "none (the six "
                        "together are what is improbable)") + ".")
    none = reached[reached["inside"] == 0]
    if len(none):
        lines.append("Published numbers that no reading evaluated on three seeds or more holds "
                     "inside its 95 % prediction interval: " + "; ".join(
                         f"{NUMBER_LABELS[r['number']]} ({TARGETS[r['number']]:g}; 0 of "
                         f"{int(r['readings'])} readings)" for _, r in none.iterrows()) + ".")
    some = reached[reached["inside"] > 0]
    if len(some):
        lines.append("Held inside by at least one such reading: " + "; ".join(
            f"{NUMBER_LABELS[r['number']]}: {int(r['inside'])} of {int(r['readings'])}"
            for _, r in some.iterrows()) + ".")
    pre = confirmed[confirmed["point"] == "preset"]
    if len(pre):
        q = pre.sort_values("variant").iloc[0]
        lines.append(f"The preset (greedy test), confirmed the same way: log10 P "
                     f"{q['log10 P']:.1f}, Table 1 rms {q['table1 rms']:.1f} points.")
    t1 = confirmed.sort_values(["table1 rms", "reading"]).iloc[0]
    lines.append(f"Closest by the Table-1-only distance: {t1['reading']} "
                 f"({labels.get(t1['point'], '')}; test: {VARIANT_LABELS[int(t1['variant'])]}), "
                 f"rms {t1['table1 rms']:.1f} points, log10 P {t1['log10 P']:.1f}.")
    return "\n\n".join(lines)


def model_check_text(check: pd.DataFrame, model: joint.SeedModel) -> str:
    """The seed model's check on held-out confirmation seeds, as a sentence."""
    c = check.set_index("check")
    cov = "; ".join(f"{k}: {c.loc[k, 'observed'] * 100:.0f} %" for k in c.index if k != "ks")
    ks = c.loc["ks"] if "ks" in c.index else None
    return (f"**The seed model, checked** on the {int(c['seeds'].iloc[0])} held-out confirmation "
            f"seeds (each predicted from the other seeds of its reading): share inside the "
            f"nominal prediction regions {cov}"
            + (f"; Kolmogorov-Smirnov distance of the held-out tail probabilities from uniform "
               f"{ks['nominal']:.3f}" if ks is not None else "")
            + ". Prior dispersion per number " + ", ".join(
                f"{n} {phi:.3f} ({d0:.1f} df)" for n, phi, d0 in zip(
                    model.numbers, model.phi, model.d0, strict=True)) + ".")


def threshold_text(table: pd.DataFrame, signatures: pd.DataFrame, implied: dict[float, float]
                   ) -> str:
    """The threshold account: which mechanisms show the paper's signature, with their
    thresholds beside the paper's implied ones, and how many readings of the search do."""
    shown_m = table[table["shown"]]
    falling = table[table["falling"] & table["inside"]]
    imp = ", ".join(f"{implied[s]:.3f}" for s in SIZES)
    lines = [f"**The threshold.** Table 1 read as clean steps implies v* = {imp} m/s at L_obs = "
             + " / ".join(f"{s:g}" for s in SIZES) + " m."]
    if len(shown_m):
        lines.append("Mechanisms whose sweeps show the paper's signature (clean steps inside the "
                     "range, falling with L_obs): " + "; ".join(
                         f"{r['mechanism']} (v* " + ", ".join(
                             f"{r[f'v* at {s:g} m (m/s)']:.3f}" for s in SIZES) + " m/s)"
                         for _, r in shown_m.iterrows()) + ".")
    else:
        lines.append("No mechanism, alone, shows the full signature.")
    if len(falling):
        lines.append("Thresholds inside the range that fall with L_obs: " + "; ".join(
            f"{r['mechanism']} (v* " + ", ".join(f"{r[f'v* at {s:g} m (m/s)']:.3f}" for s in SIZES)
            + " m/s; agreement " + ", ".join(f"{r[f'agreement at {s:g} m']:.2f}" for s in SIZES)
            + ")" for _, r in falling.iterrows()) + ".")
    vs = table[[f"v* at {s:g} m (m/s)" for s in SIZES]].to_numpy(dtype=float)
    rms = np.sqrt(np.mean((vs - np.array([implied[s] for s in SIZES])) ** 2, axis=1))
    best = table.iloc[int(np.argmin(rms))]
    lines.append(f"Closest to the thresholds Table 1 implies: {best['mechanism']} (rms "
                 f"{rms.min():.3f} m/s; v* " + ", ".join(
                     f"{best[f'v* at {s:g} m (m/s)']:.3f}" for s in SIZES) + " m/s, agreement "
                 + ", ".join(f"{best[f'agreement at {s:g} m']:.2f}" for s in SIZES)
                 + f"); the preset: rms {rms[0]:.3f} m/s.")
    n_sig, n_all = int(signatures["shown"].sum()), len(signatures)
    lines.append(f"Readings of the search with the signature: {n_sig} of {n_all}"
                 + (" (" + ", ".join(signatures.loc[signatures["shown"], "reading"].head(8))
                    + (", ..." if n_sig > 8 else "") + ")" if n_sig else "") + ".")
    return " ".join(lines)


def budget_text(used: dict[str, int], planned: dict[str, int]) -> str:
    """The agent-episodes trained, by stage, beside the plan's ceiling."""
    return ("**Budget used** (agent-episodes trained, each agent once whatever the stages that "
            "test it): " + ", ".join(f"{k} {_m(v)}" for k, v in used.items() if k != "total")
            + f"; total {_m(used['total'])} of the {_m(planned['total'])} planned at most.")


def report_blocks(plan: Sequence[str], space_md: str, stage1_md: str, effects_md: str,
                  stage2_md: str, check_md: str, confirmation_md: str, verdict_md: str,
                  threshold_md: str, threshold_table_md: str, budget_md: str,
                  figures: Sequence[str], tables: Sequence[str]) -> list[str]:
    """The report section's blocks, in order."""
    return [*plan, "**The space** (docs/model.md §7):", space_md,
            "**Stage 1: the ten best runs** (one seed; their best test-time combination):",
            stage1_md, effects_md, "**Stage 2: the ten best trials** (three seeds):", stage2_md,
            check_md, "**Confirmation** (fresh seeds; `log10 P` with its 5-95 % bootstrap "
            "interval and rank interval):", confirmation_md, verdict_md, threshold_md,
            threshold_table_md, budget_md, *figures,
            "Tables: " + ", ".join(f"`tables/{t}.csv`" for t in tables) + "."]


def effects_text(eff: dict[str, float], n: int = 4) -> str:
    """The largest main effects on ``log10 P`` of stage 1 (its best test-time combination per
    run), as a sentence; an effect is the second level minus the first (``2 b``)."""
    main = {t: 2 * b for t, b in eff.items() if len(t) == 1}
    top = sorted(main.items(), key=lambda kv: (-abs(kv[1]), kv[0]))[:n]
    by = {c.letter: c for c in space.TWO_LEVEL}
    return ("**Stage 1's largest main effects on log10 P** (second reading minus the first): "
            + "; ".join(f"{t} `{by[t].name} = {_lv(by[t].levels[1])}` {e:+.2f}" for t, e in top)
            + ".")


def figure_captions() -> dict[str, str]:
    return {
        "13_search": "The search: (a) every stage-1 run's best log10 P (one seed) and the effect "
                     "model's prediction of the unrun half; (b) stage 2's trials and the best so "
                     "far; (c) the confirmed readings on fresh seeds with 5-95 % bootstrap "
                     "intervals, against the plan's level.",
        "13_confirmation": "The confirmed readings' 95 % prediction intervals for one further "
                           "seed, number by number, against the paper's value.",
        "13_threshold": "The threshold: per mechanism, the fitted threshold v* of the sweep "
                        "(mean over seeds) against L_obs, beside the thresholds Table 1 implies "
                        "for clean steps; marker size: the step's agreement.",
    }


def model_numbers_table(model: joint.SeedModel) -> pd.DataFrame:
    return pd.DataFrame({"number": list(model.numbers), "prior dispersion": model.phi,
                         "prior df": model.d0, "test episodes": list(model.counts)})


__all__ = ["REPORT_TITLE", "budget_text", "effects_text", "figure_captions", "model_check_text",
           "model_numbers_table", "plan_blocks", "report_blocks", "shown",
           "space_table", "threshold_text", "verdict"]
