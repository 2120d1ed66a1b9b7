"""Figures of notebooks 09-11 (ablation, open choices, learning curves, noise robustness).

Every function takes the tables the notebooks compute (never trains or simulates) and returns a
matplotlib figure, to be saved with :func:`fql.storage.files.save_figure`. Success rates in %.
Colours (one per obstacle size, one per planner; red only for the paper): :mod:`fql.views.style`.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fql.studies import paper as pp
from fql.studies.variants import RANDOM
from fql.views.style import PAPER_COLOUR, PAPER_STAR, WIDTH, legend_below, planner_colour, size_colour

RANDOM_COLOUR = "#7f7f7f"  # the random-velocity protocol (L_obs = 0.1 m), beside the sizes' colours


def _protocol_label(p: str) -> str:
    return f"random v, $L_{{obs}}$ = {pp.TABLE3_SIZE:g} m" if p == RANDOM else f"$L_{{obs}}$ = {p} m"


def _protocols(results: pd.DataFrame) -> list[str]:
    """The protocols of ``results``: the sizes in increasing order, then the random one."""
    sizes = sorted([p for p in results["protocol"].unique() if p != RANDOM], key=float)
    return sizes + ([RANDOM] if RANDOM in set(results["protocol"]) else [])


def _protocol_colour(protocols: list[str], p: str) -> str:
    return RANDOM_COLOUR if p == RANDOM else size_colour(protocols.index(p))


def ablation(results: pd.DataFrame, targets: dict[str, float]) -> plt.Figure:
    """Mean success (95% CI bars) of each cumulative ablation row, one line per protocol;
    dotted lines: the targets (bound per size, DP policy for the random protocol)."""
    labels = results.drop_duplicates("order").sort_values("order")["label"].tolist()
    protocols = _protocols(results)
    fig, ax = plt.subplots(figsize=(WIDTH, 5.6))
    x = np.arange(len(labels))
    for p in protocols:
        g = results[results["protocol"] == p].sort_values("order")
        c = _protocol_colour(protocols, p)
        ax.errorbar(g["order"], g["mean"], yerr=[g["mean"] - g["ci_low"], g["ci_high"] - g["mean"]],
                    marker="o", ms=4, lw=1.4, capsize=3, color=c, label=_protocol_label(p))
        if p in targets:
            ax.axhline(targets[p], color=c, lw=1.0, ls=":")
    ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=9)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.set_xlabel("ablation row (each keeps the changes of the rows left of it)")
    ax.set_title("Ablation: the paper's learner with changes added one at a time (mean and 95% CI "
                 "over seeds)", fontsize=10)
    handles, names = ax.get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="k", lw=1.0, ls=":"))
    names.append("target in the line's colour: the bound (per size), the DP policy (random v)")
    legend_below(fig, handles, names, ncol=3, height=0.13, fontsize=8.5)
    return fig


def open_choices(results: pd.DataFrame) -> plt.Figure:
    """One panel per protocol (every obstacle size under Table 1's protocol, then the random
    velocity), one row per reading of the open choices: the mean success rate with its 95% CI
    over seeds, in the protocol's colour (the paper preset's row in black), and the paper's
    value as a red dashed line."""
    labels = results.drop_duplicates("order").sort_values("order")["label"].tolist()
    protocols = _protocols(results)
    fig, axes = plt.subplots(1, len(protocols), figsize=(WIDTH * 1.05, 0.36 * len(labels) + 2.4),
                             sharey=True, squeeze=False)
    y = np.arange(len(labels))
    for ax, p in zip(axes[0], protocols, strict=True):
        g = results[results["protocol"] == p].set_index("label").reindex(labels)
        colour = _protocol_colour(protocols, p)
        for k in range(len(labels)):
            c = "black" if k == 0 else colour
            ax.errorbar(g["mean"].iloc[k], y[k], xerr=[[g["mean"].iloc[k] - g["ci_low"].iloc[k]],
                                                       [g["ci_high"].iloc[k] - g["mean"].iloc[k]]],
                        fmt="o", ms=5, color=c, capsize=2.5, lw=1.2)
        target = pp.RANDOM_SUCCESS if p == RANDOM else pp.TABLE1_SUCCESS.get(float(p), np.nan)
        if np.isfinite(target):
            ax.axvline(target, color=PAPER_COLOUR, ls="--", lw=1.3)
        ax.set_xlim(0, 100)
        ax.set_xticks([0, 50, 100])
        ax.set_xticks([25, 75], minor=True)
        ax.grid(alpha=0.3, which="minor")
        ax.grid(alpha=0.3)
        ax.set_title(_protocol_label(p).replace("random v, ", "random velocity,\n"), fontsize=10)
        ax.set_xlabel("success (%)")
    axes[0, 0].set_yticks(y, labels, fontsize=9)
    axes[0, 0].invert_yaxis()
    handles = [plt.Line2D([], [], color="black", marker="o", ls="none"),
               plt.Line2D([], [], color=PAPER_COLOUR, ls="--", lw=1.3)]
    names = ["ours: mean and 95% CI over seeds (the paper preset in black)",
             f"paper (Table 1; random velocity: about {pp.RANDOM_SUCCESS:g}%)"]
    fig.suptitle("What the paper left open: each choice changed alone, the agents retrained",
                 fontsize=11)
    legend_below(fig, handles, names, ncol=2, height=0.1, fontsize=8.5)
    return fig


def learning_curves(summaries: dict[str, pd.DataFrame], targets: dict[float, float] | None = None
                    ) -> plt.Figure:
    """Success against training episodes, one panel per obstacle size, one line per preset
    (mean over seeds, 95% CI band, min-max band). ``summaries``: preset label -> the table of
    :func:`fql.studies.experiments.curve_summary`."""
    sizes = sorted(set().union(*(set(s["size"]) for s in summaries.values())))
    fig, axes = plt.subplots(2, (len(sizes) + 1) // 2, figsize=(WIDTH, 6.4), sharey=True, sharex=True,
                             squeeze=False)
    for ax in axes.ravel()[len(sizes):]:
        ax.set_visible(False)
    for ax, size in zip(axes.ravel(), sizes, strict=False):
        for label, s in summaries.items():
            g = s[s["size"] == size].sort_values("episode")
            c = planner_colour(f"FQL {label}")
            ax.fill_between(g["episode"], g["min"], g["max"], color=c, alpha=0.12, lw=0)
            ax.fill_between(g["episode"], g["ci_low"], g["ci_high"], color=c, alpha=0.35, lw=0)
            ax.plot(g["episode"], g["mean"], color=c, lw=1.5, label=label)
        if targets and size in targets:
            ax.axhline(targets[size], color="black", ls=":", lw=0.9, label="bound")
        if size in pp.TABLE1_SUCCESS:
            ax.plot([pp.TRAINING_EPISODES], [pp.TABLE1_SUCCESS[size]],
                    label=f"paper's Table 1 ({pp.TRAINING_EPISODES:,} episodes)", **PAPER_STAR)
        ax.set_title(f"$L_{{obs}}$ = {size:g} m", fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_ylim(0, 102)
    for ax in axes[-1]:
        ax.set_xlabel("training episodes")
    for ax in axes[:, 0]:
        ax.set_ylabel("greedy success rate (%)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle("Learning curves, paper preset against the improved learner: mean over seeds,\n"
                 "95% CI (dark band) and min-max (light band) over seeds", fontsize=11)
    legend_below(fig, handles, labels, ncol=2, height=0.1, fontsize=9)
    return fig


def noise_robustness(table: pd.DataFrame) -> plt.Figure:
    """Success against the noise amplitude ``a`` (``v_k = base + U[-a, a]``), one line per
    planner (its mean over seeds); planners with several seeds get a band of the 95% CI of that
    mean. ``table`` columns: ``planner``, ``amplitude``, ``mean``, ``ci_low``, ``ci_high``."""
    fig, ax = plt.subplots(figsize=(WIDTH * 0.9, 5.2))
    names = list(dict.fromkeys(table["planner"]))
    for planner, g in table.groupby("planner", sort=False):
        g = g.sort_values("amplitude")
        c = planner_colour(planner, names)
        ax.plot(g["amplitude"], g["mean"], marker="o", ms=4, color=c, label=planner)
        if g["ci_low"].notna().any() and (g["ci_high"] > g["ci_low"]).any():
            ax.fill_between(g["amplitude"], g["ci_low"], g["ci_high"], color=c, alpha=0.2, lw=0)
    ax.set_xlabel("noise amplitude a (m/s)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.set_title(f"Robustness to the velocity noise: $v_k$ = 0.1 + U[-a, a] m/s, $L_{{obs}}$ = "
                 f"{pp.TABLE3_SIZE:g} m", fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    handles.append(plt.Rectangle((0, 0), 1, 1, color="0.5", alpha=0.3, lw=0))
    labels.append("band: 95% CI of an FQL planner's mean over its seeds")
    legend_below(fig, handles, labels, ncol=2, height=0.17, fontsize=8.5)
    return fig
