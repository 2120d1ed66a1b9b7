"""Notebook 12's figures (docs/model.md §5.6): what choosing the duration buys, step sequences
on a time axis and the learned policy's map ``d_obs -> (s, T)`` (its rerun recordings are
:func:`fql.views.recording.record_episode`'s, traces with step durations)."""

from __future__ import annotations

import re
import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fql.views.recording import COLORS, LEFT, RIGHT, swing_foot
from fql.views.style import WIDTH, legend_below, planner_colour, size_colour


def _base_and_variant(name: str) -> tuple[str, str]:
    for tail in (", joint, band v T", ", joint", ", independent"):
        if name.endswith(tail):
            return name[: -len(tail)], tail[2:]
    return name, ""


MARKERS = {"": "o", "joint": "o", "independent": "s", "joint, band v T": "^"}
VARIANT_TEXT = {"": "filled: T chosen", "joint": "filled: T chosen (FQL: s and T read jointly)",
                "independent": "T chosen (FQL: s and T read independently)",
                "joint, band v T": "T chosen (FQL: jointly, the band in units of v T)"}


def gains(long: pd.DataFrame, protocols: dict[str, str], fixed: str, chosen: str) -> plt.Figure:
    """One panel per protocol: for every planner and size, the success rate with T = 1 s
    (hollow circle) and with T chosen (filled; FQL: circle joint, square independent, triangle
    joint with the band in units of v T, side by side), joined by a line (the gain); colour:
    the obstacle size."""
    fig, axes = plt.subplots(len(protocols), 1, figsize=(WIDTH * 1.1, 4.4 * len(protocols) + 0.8),
                             squeeze=False)
    variants: set[str] = set()
    for k, (ax, (key, title)) in enumerate(zip(axes[:, 0], protocols.items(), strict=True)):
        g = long[long["protocol"] == key].copy()
        parts = [_base_and_variant(n) for n in g["planner"]]
        g["base"], g["variant"] = [p[0] for p in parts], [p[1] for p in parts]
        names = list(dict.fromkeys(g["base"]))
        sizes = sorted(set(g["L_obs (m)"]))
        slot = 0.8 / len(sizes)  # of a planner's unit of x, per size
        for j, size in enumerate(sizes):
            c = size_colour(j)
            for i, name in enumerate(names):
                x = i + (j - (len(sizes) - 1) / 2) * slot
                r = g[(g["base"] == name) & np.isclose(g["L_obs (m)"], size)]
                a = r.loc[r["duration"] == fixed, "mean (%)"]
                rows = r[r["duration"] == chosen]
                spread = np.linspace(-0.3, 0.3, len(rows)) * slot if len(rows) > 1 else [0.0]
                for dx, (_, b) in zip(spread, rows.iterrows(), strict=True):
                    variants.add(b["variant"])
                    if len(a):
                        ax.plot([x, x + dx], [a.iloc[0], b["mean (%)"]], color=c, lw=1.0)
                    ax.plot(x + dx, b["mean (%)"], MARKERS.get(b["variant"], "o"), color=c, ms=5.5,
                            mec="k", mew=0.4, zorder=6)
                if len(a):  # a ring, larger: a filled marker on the same value shows inside it
                    ax.plot(x, a.iloc[0], "o", mfc="white", mec=c, mew=1.5, ms=10, zorder=5)
        for i in range(1, len(names)):
            ax.axvline(i - 0.5, color="0.85", lw=0.8)
        ax.set_xlim(-0.5, len(names) - 0.5)
        ax.set_xticks(range(len(names)), [textwrap.fill(n, 15) for n in names], fontsize=8.5)
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3, axis="y")
        ax.set_title(f"({'abcdefgh'[k]}) {title}", fontsize=10)
    sizes = sorted(set(long["L_obs (m)"]))
    handles = [plt.Line2D([], [], color=size_colour(j), lw=6) for j in range(len(sizes))]
    labels = [f"$L_{{obs}}$ = {s:g} m" for s in sizes]
    handles.append(plt.Line2D([], [], marker="o", mfc="white", mec="k", ls="none", ms=10))
    labels.append(f"ring: {fixed}")
    for v in [v for v in MARKERS if v in variants and not (v == "" and "joint" in variants)]:
        handles.append(plt.Line2D([], [], marker=MARKERS[v], color="0.4", mec="k", mew=0.4, ls="none", ms=6))
        labels.append(VARIANT_TEXT.get(v, v))
    fig.suptitle("What choosing the step duration gains: success with T = 1 s and with T chosen, "
                 "every planner and obstacle size", fontsize=11)
    legend_below(fig, handles, labels, ncol=4, height=0.09, fontsize=8.5)
    return fig


def step_sequences(panels: list[tuple[pd.DataFrame, str]], size: float, initial_distance: float
                   ) -> plt.Figure:
    """Position (m) against time (s) for traced episodes (one panel each): the two feet (step
    lines, a dot where each lands, labelled with the step's length and duration) and the
    obstacle (shaded between its near and far sides)."""
    fig, axes = plt.subplots(len(panels), 1, figsize=(WIDTH, 3.9 * len(panels) + 0.6), squeeze=False)
    for ax, (trace, title) in zip(axes[:, 0], panels, strict=True):
        t = np.concatenate([[0.0], trace["t_end"].to_numpy()])
        near = np.concatenate([[initial_distance], trace["x_obs"].to_numpy()])
        ax.fill_between(t, near, near + size, color="0.6", alpha=0.5, lw=0,
                        label=f"obstacle, near to far side ({size:g} m)")
        ax.plot(t, near, color="0.35", lw=1)
        feet = {LEFT: [(0.0, 0.0)], RIGHT: [(0.0, 0.0)]}
        for r in trace.itertuples(index=False):
            foot = swing_foot(int(r.step))
            feet[foot].append((r.t_end, r.x_rob))
            ax.annotate(f"{r.step_length:.2f} m\n{r.duration:.2f} s", (r.t_end, r.x_rob),
                        textcoords="offset points", xytext=(-4, 6), fontsize=8, ha="right",
                        va="bottom", linespacing=1.0)
        for foot, pts in feet.items():
            tt = [p[0] for p in pts] + [t[-1]]
            xx = [p[1] for p in pts] + [pts[-1][1]]
            ax.step(tt, xx, where="post", color=np.array(COLORS[foot]) / 255, lw=1.5,
                    label=f"{foot} foot")
            ax.plot([p[0] for p in pts[1:]], [p[1] for p in pts[1:]], "o",
                    color=np.array(COLORS[foot]) / 255, ms=4)
        for x in t[1:]:
            ax.axvline(x, color="0.85", lw=0.6, zorder=0)
        last = trace.iloc[-1]
        ax.set_title(textwrap.fill(f"{title}: {last['outcome']} after {len(trace)} steps, {t[-1]:.2f} s",
                                   95), fontsize=10)
        ax.set_xlabel("time (s); grey lines: double supports (a foot lands)")
        ax.set_ylabel("position x (m)")
        ax.set_ylim(-0.15, float(np.max(near)) + size + 0.35)
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    handles.append(plt.Line2D([], [], ls="none"))
    labels.append("at each landing: the step's length (m) and duration (s)")
    fig.suptitle("Step sequences with the step duration chosen: the feet and the obstacle against time",
                 fontsize=11)
    legend_below(fig, handles, labels, ncol=4, height=0.06, fontsize=8.5)
    return fig


SIZE_IN_LABEL = re.compile(r",?\s*L = ([0-9.]+) m")  # "FQL, L = 0.1 m (seed 0, ...)"


def policy_map(curves: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]], title: str) -> plt.Figure:
    """``d_obs -> s`` (left column) and ``d_obs -> T`` (right column), one row per obstacle size;
    ``curves``: ``(label, d, s, T)`` in pairs per size, the learner's then its reference's (each
    label naming the size as ``L = <size> m``), drawn solid and dashed in their planners' colours."""
    pairs = [curves[i:i + 2] for i in range(0, len(curves), 2)]
    fig, axes = plt.subplots(len(pairs), 2, figsize=(WIDTH, 1.9 * len(pairs) + 1.5), sharex=True,
                             squeeze=False)
    legend: dict[str, plt.Line2D] = {}
    for row, pair in enumerate(pairs):
        for k, (label, d, s, t) in enumerate(pair):
            name = SIZE_IN_LABEL.sub("", label).strip().rstrip(",")
            style = dict(color=planner_colour(name), lw=1.5, ls="-" if k == 0 else "--")
            axes[row, 0].plot(d, s, **style)
            line, = axes[row, 1].plot(d, t, **style)
            legend.setdefault(name, line)
        m = SIZE_IN_LABEL.search(pair[0][0])
        axes[row, 0].set_ylabel((f"$L_{{obs}}$ = {m.group(1)} m\n" if m else "") + "s (m)")
        axes[row, 1].set_ylabel("T (s)")
    for a in axes.ravel():
        a.grid(alpha=0.3)
    axes[0, 0].set_title("step length s", fontsize=10)
    axes[0, 1].set_title("step duration T", fontsize=10)
    for a in axes[-1]:
        a.set_xlabel("gap to the obstacle $d_{obs}$ (m)")
    fig.suptitle(textwrap.fill(title, 90), fontsize=11)
    legend_below(fig, list(legend.values()), list(legend), ncol=2, height=0.07, fontsize=9)
    return fig


def learning_curve(curve: pd.DataFrame, targets: dict[float, float], learner: str = "FQL with T chosen"
                   ) -> plt.Figure:
    """Random-velocity success (%) of the snapshots of ``learner`` against training episodes,
    per size (mean, 95% CI band over seeds), with the DP policy's rate (dotted) as target."""
    fig, ax = plt.subplots(figsize=(WIDTH * 0.9, 5.0))
    for j, (size, g) in enumerate(curve.groupby("L_obs (m)", sort=True)):
        c = size_colour(j)
        ax.plot(g["episode"], g["mean (%)"], "o-", color=c, ms=3.5, label=f"$L_{{obs}}$ = {size:g} m")
        ax.fill_between(g["episode"], g["ci_low (%)"], g["ci_high (%)"], color=c, alpha=0.2, lw=0)
        if size in targets:
            ax.axhline(targets[size], color=c, ls=":", lw=1.2)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("success on the random-velocity trials (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.set_title(textwrap.fill(f"Learning curve of {learner}: success against the random velocity "
                               "(mean and 95% CI over seeds)", 80), fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="k", ls=":", lw=1.2))
    labels.append("the DP policy with T chosen, in the size's colour (the target)")
    legend_below(fig, handles, labels, ncol=3, height=0.13, fontsize=8.5)
    return fig


__all__ = ["gains", "learning_curve", "policy_map", "step_sequences"]
