"""Figures of notebooks 09-11 (ablation, open choices, learning curves, noise robustness).

Every function takes the tables the notebooks compute (never trains or simulates) and returns a
matplotlib figure, to be saved with :func:`fql.storage.files.save_figure`. Success rates in %.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fql.studies import paper as pp
from fql.studies.variants import RANDOM

COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#7f7f7f", "#9467bd", "#8c564b")


def _protocol_label(p: str) -> str:
    return "random v, $L_{obs}$ = 0.1 m" if p == RANDOM else f"$L_{{obs}}$ = {p} m"


def ablation(results: pd.DataFrame, targets: dict[str, float]) -> plt.Figure:
    """Mean success (95% CI bars) of each cumulative ablation row, one line per protocol;
    dotted lines: the targets (bound per size, DP policy for the random protocol)."""
    labels = results.drop_duplicates("order").sort_values("order")["label"].tolist()
    protocols = sorted([p for p in results["protocol"].unique() if p != RANDOM], key=float)
    if RANDOM in set(results["protocol"]):
        protocols.append(RANDOM)
    fig, ax = plt.subplots(figsize=(9, 4.8))
    x = np.arange(len(labels))
    for i, p in enumerate(protocols):
        g = results[results["protocol"] == p].sort_values("order")
        c = COLOURS[i % len(COLOURS)]
        ax.errorbar(g["order"], g["mean"], yerr=[g["mean"] - g["ci_low"], g["ci_high"] - g["mean"]],
                    marker="o", ms=4, lw=1.4, capsize=3, color=c, label=_protocol_label(p))
        if p in targets:
            ax.axhline(targets[p], color=c, lw=0.8, ls=":")
    ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.set_title("Ablation: changes added one at a time (dotted: bound / DP policy)")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def open_choices(results: pd.DataFrame) -> plt.Figure:
    """Grouped bars: the mean Table 1 rate per size under each open choice (95% CI), with the
    paper's values as black bars' outlines; a second panel for the random-velocity rate."""
    labels = results.drop_duplicates("order").sort_values("order")["label"].tolist()
    sizes = sorted([p for p in results["protocol"].unique() if p != RANDOM], key=float)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [3, 1.2]})
    n = len(labels)
    width = 0.8 / (n + 1)
    x = np.arange(len(sizes))
    for j, lab in enumerate(labels):
        g = results[(results["label"] == lab) & (results["protocol"].isin(sizes))]
        g = g.set_index("protocol").loc[sizes]
        ax.bar(x + j * width, g["mean"], width, yerr=[g["mean"] - g["ci_low"], g["ci_high"] - g["mean"]],
               color=plt.cm.tab10(j % 10), label=lab, capsize=1.5, error_kw={"lw": 0.7})
    paper = [pp.TABLE1_SUCCESS.get(float(s), np.nan) for s in sizes]
    ax.bar(x + n * width, paper, width, color="black", label="paper")
    ax.set_xticks(x + n * width / 2, [f"{s} m" for s in sizes])
    ax.set_xlabel("obstacle size")
    ax.set_ylabel("Table 1 success rate (%)")
    ax.set_ylim(0, 100)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    r = results[results["protocol"] == RANDOM].sort_values("order")
    if len(r):
        ax2.barh(np.arange(len(r)), r["mean"], xerr=[r["mean"] - r["ci_low"], r["ci_high"] - r["mean"]],
                 color=[plt.cm.tab10(j % 10) for j in range(len(r))], capsize=1.5)
        ax2.axvline(pp.RANDOM_SUCCESS, color="black", lw=1.2, label=f"paper (about {pp.RANDOM_SUCCESS:g}%)")
        ax2.set_yticks(np.arange(len(r)), r["label"], fontsize=7)
        ax2.invert_yaxis()
        ax2.set_xlim(0, 100)
        ax2.set_xlabel("random-velocity success (%)")
        ax2.legend(fontsize=7, loc="lower left")
    fig.suptitle("What the paper left open: each choice changed alone")
    fig.tight_layout()
    return fig


def learning_curves(summaries: dict[str, pd.DataFrame], targets: dict[float, float] | None = None
                    ) -> plt.Figure:
    """Success against training episodes, one panel per obstacle size, one line per preset
    (mean over seeds, 95% CI band, min-max band). ``summaries``: preset label -> the table of
    :func:`fql.studies.experiments.curve_summary`."""
    sizes = sorted(set().union(*(set(s["size"]) for s in summaries.values())))
    fig, axes = plt.subplots(1, len(sizes), figsize=(3.2 * len(sizes), 3.6), sharey=True, squeeze=False)
    for ax, size in zip(axes[0], sizes, strict=True):
        for i, (label, s) in enumerate(summaries.items()):
            g = s[s["size"] == size].sort_values("episode")
            c = COLOURS[i % len(COLOURS)]
            ax.fill_between(g["episode"], g["min"], g["max"], color=c, alpha=0.12, lw=0)
            ax.fill_between(g["episode"], g["ci_low"], g["ci_high"], color=c, alpha=0.35, lw=0)
            ax.plot(g["episode"], g["mean"], color=c, lw=1.5, label=label)
        if targets and size in targets:
            ax.axhline(targets[size], color="black", ls=":", lw=0.9, label="bound")
        if size in pp.TABLE1_SUCCESS:
            ax.plot([pp.TRAINING_EPISODES], [pp.TABLE1_SUCCESS[size]], "k*", ms=8,
                    label=f"paper ({pp.TRAINING_EPISODES:,} episodes)")
        ax.set_title(f"$L_{{obs}}$ = {size:g} m")
        ax.set_xlabel("training episodes")
        ax.grid(alpha=0.3)
        ax.set_ylim(0, 102)
    axes[0, 0].set_ylabel("success rate (%)")
    handles, labels = axes[0, -1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.suptitle("Learning curves: mean over seeds, 95% CI (dark) and min-max (light) bands")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def noise_robustness(table: pd.DataFrame) -> plt.Figure:
    """Success against the noise amplitude ``a`` (``v_k = base + U[-a, a]``), one line per
    planner; planners with several seeds get a min-max band. ``table`` columns: ``planner``,
    ``amplitude``, ``mean``, ``min``, ``max``."""
    fig, ax = plt.subplots(figsize=(7, 4.4))
    for i, (planner, g) in enumerate(table.groupby("planner", sort=False)):
        g = g.sort_values("amplitude")
        c = COLOURS[i % len(COLOURS)]
        ax.plot(g["amplitude"], g["mean"], marker="o", ms=4, color=c, label=planner)
        if (g["max"] > g["min"]).any():
            ax.fill_between(g["amplitude"], g["min"], g["max"], color=c, alpha=0.15, lw=0)
    ax.set_xlabel("noise amplitude a (m/s)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("Robustness: $v_k$ = 0.1 + U[-a, a] m/s, $L_{obs}$ = 0.1 m")
    fig.tight_layout()
    return fig
