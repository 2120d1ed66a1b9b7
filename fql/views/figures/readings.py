"""Figures of notebook 13 (which reading of the paper reproduces the paper): the search, the
confirmed readings' prediction intervals and the threshold study.

Each function takes the study's tables (:mod:`fql.studies.readings`; it never trains or
simulates) and returns a matplotlib figure, to be saved with
:func:`fql.storage.files.save_figure`. Success rates in %, velocities in m/s.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fql.studies.readings import NUMBER_LABELS, NUMBERS, SIZES, TARGETS
from fql.views.style import PAPER_COLOUR, WIDTH

RUN, PREDICTED, TRIAL, BEST, PAPER, LEVEL = ("#1f77b4", "#bbbbbb", "#ff7f0e", "#2ca02c",
                                             PAPER_COLOUR, "#4d4d4d")


def search(stage1: pd.DataFrame, predicted: pd.DataFrame, trials: pd.DataFrame,
           confirmed: pd.DataFrame, level: float) -> plt.Figure:
    """Three panels: (a) the stage-1 runs' best ``log10 P`` sorted, with the predicted unrun
    half; (b) stage 2's trial values and the best so far; (c) the confirmed readings' ``log10 P``
    on fresh seeds with their 5-95 % bootstrap intervals, against ``log10 level``."""
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(WIDTH, 14), gridspec_kw={"height_ratios": [1, 1, 1.3]})
    y1 = np.sort(stage1["log10 P"].to_numpy())[::-1]
    pred = predicted.groupby("row")["log10 P"].max().sort_values(ascending=False).to_numpy()
    a.plot(np.arange(1, y1.size + 1) / y1.size, y1, color=RUN, lw=2, label=f"run ({y1.size})")
    a.plot(np.arange(1, pred.size + 1) / max(pred.size, 1), pred, color=PREDICTED, lw=2, ls="--",
           label=f"predicted, not run ({pred.size})")
    a.axhline(math.log10(level), color=LEVEL, ls=":", lw=1.2, label=f"plan's level (P = {level:g})")
    a.set_xlabel("share of the combinations, best first")
    a.set_ylabel("log10 P (joint probability of the six numbers)")
    a.set_title("(a) Stage 1: the factorial, one seed", fontsize=10)
    a.grid(alpha=0.3)
    a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, frameon=False, ncol=3)

    t = trials["trial"].to_numpy() + 1
    b.scatter(t, trials["value"], s=14, color=TRIAL, label="trial (best test-time reading)")
    b.step(t, trials["best"], where="post", color=BEST, lw=2, label="best so far")
    b.axhline(math.log10(level), color=LEVEL, ls=":", lw=1.2)
    b.set_xlabel("trial")
    b.set_ylabel("log10 P")
    b.set_title("(b) Stage 2: TPE, three seeds", fontsize=10)
    b.grid(alpha=0.3)
    b.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, frameon=False, ncol=2)

    conf = confirmed.sort_values("log10 P", ascending=True)
    y = np.arange(len(conf))
    lo = conf["log10 P"] - conf["log10 P 5%"]
    hi = conf["log10 P 95%"] - conf["log10 P"]
    c.errorbar(conf["log10 P"], y, xerr=[lo.clip(lower=0), hi.clip(lower=0)], fmt="o", color=BEST,
               ecolor="#555555", capsize=3)
    c.axvline(math.log10(level), color=LEVEL, ls=":", lw=1.2, label=f"plan's level (P = {level:g})")
    c.set_yticks(y, conf["reading"], fontsize=8)
    c.set_xlabel("log10 P on fresh seeds (5-95 % bootstrap)")
    c.set_title("(c) Confirmation", fontsize=10)
    c.grid(axis="x", alpha=0.3)
    c.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False)
    fig.suptitle("Which reading reproduces the paper: the joint probability\nof its six published "
                 "numbers over the search", fontsize=11)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.06, top=0.92, hspace=0.45)
    return fig


def confirmation(intervals: pd.DataFrame, order: list[str]) -> plt.Figure:
    """Six panels, one per number: each confirmed reading's mean and 95 % prediction interval
    for one further seed (``intervals`` of :func:`fql.studies.readings.prediction_intervals`),
    readings in ``order`` (best first), and the paper's value."""
    fig, axes = plt.subplots(3, 2, figsize=(WIDTH, 11), sharey=True)
    y = np.arange(len(order))[::-1]
    for ax, n in zip(axes.ravel(), NUMBERS, strict=True):
        g = intervals[intervals["number"] == n].set_index("reading").loc[order]
        col = np.where(g["inside"], BEST, RUN)
        ax.hlines(y, g["low"], g["high"], color=col, lw=3, alpha=0.7)
        ax.scatter(g["mean"], y, color="black", s=12, zorder=3)
        ax.axvline(TARGETS[n], color=PAPER, ls="--", lw=1.5)
        ax.set_title(NUMBER_LABELS[n], fontsize=9)
        ax.set_xlim(-2, 102)
        ax.set_xlabel("success rate (%)")
        ax.grid(axis="x", alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_yticks(y, order, fontsize=8)
    handles = [plt.Line2D([], [], color=BEST, lw=3, label="95 % interval holds the paper's value"),
               plt.Line2D([], [], color=RUN, lw=3, label="does not"),
               plt.Line2D([], [], color=PAPER, ls="--", label="the paper")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("Confirmed readings on fresh seeds:\n95 % prediction intervals of one further seed",
                 fontsize=11)
    fig.subplots_adjust(left=0.16, right=0.98, bottom=0.08, top=0.9, hspace=0.45, wspace=0.1)
    return fig


GROUP_COLOURS = {"preset": "#000000", "observation": "#1f77b4", "reward band": "#ff7f0e",
                 "step bounds": "#2ca02c", "training distribution": "#9467bd",
                 "exploration at test": "#8c564b"}
STYLES = ("-", "--", ":", "-.")


def thresholds(table: pd.DataFrame, implied: dict[float, float]) -> plt.Figure:
    """The fitted threshold ``v*`` (mean over seeds) against the obstacle size for each
    mechanism of ``table`` (:func:`fql.studies.threshold.mechanism_table`), coloured by its
    group with a line style per mechanism of the group, marker area by the step's agreement,
    beside the thresholds Table 1 implies for clean steps."""
    fig, ax = plt.subplots(figsize=(WIDTH, 8.5))
    x = np.array(SIZES)
    seen: dict[str, int] = {}
    for i, (_, r) in enumerate(table.iterrows()):
        g = str(r.get("group", "")) or "preset"
        k = seen[g] = seen.get(g, -1) + 1
        colour = GROUP_COLOURS.get(g, "#7f7f7f")
        v = np.array([r[f"v* at {s:g} m (m/s)"] for s in SIZES])
        ag = np.array([r[f"agreement at {s:g} m"] for s in SIZES])
        dx = (i - len(table) / 2) * 0.002
        ax.plot(x + dx, v, STYLES[k % len(STYLES)], color=colour, lw=1.4,
                label=f"{g}: {r['mechanism']}" if g != "preset" else "preset")
        ax.scatter(x + dx, v, s=30 + 200 * np.clip(ag - 0.5, 0, 1), color=colour, zorder=3)
    ax.plot(x, [implied[s] for s in SIZES], "--", color=PAPER, lw=2.5,
            label="the paper (Table 1 as clean steps)")
    ax.set_xlabel("obstacle size L_obs (m)")
    ax.set_ylabel("fitted threshold v* (m/s)")
    ax.set_xticks(x)
    ax.set_ylim(-0.01, 0.42)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False, ncol=2)
    ax.set_title("The velocity threshold: each mechanism alone\n(marker area: the step's agreement, "
                 "0.5 to 1)", fontsize=11)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.36, top=0.92)
    return fig


__all__ = ["confirmation", "search", "thresholds"]
