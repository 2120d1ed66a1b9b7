"""The paper's figures (and ours beside them) drawn from computed tables; nothing here simulates.

Every function takes arrays or DataFrames from :mod:`fql.studies.experiments` and returns a
``matplotlib`` figure; save it with :func:`fql.storage.files.save_figure`. Units: metres, m/s, percent.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Rectangle

from fql.model.checks import same_size, size_position, value_at_size

PAPER_COLOUR = "#d62728"
OURS_COLOUR = "#1f77b4"
SIZE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")
LEFT, RIGHT = dict(marker="o", color="#1f77b4"), dict(marker="^", color="#ff7f0e")


def _size_colour(i: int) -> str:
    return SIZE_COLOURS[i % len(SIZE_COLOURS)]


def membership_functions(curves: dict[str, dict[str, np.ndarray]]) -> plt.Figure:
    """Figure 2: (a) the v_obs sets, (b) the d_obs sets (from ``membership_curves``)."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5))
    for ax, (key, label, unit, tag) in zip(axes, (("v_obs", "obstacle velocity $v_{obs}$", "m/s", "a"),
                                                 ("d_obs", "obstacle distance $d_{obs}$", "m", "b")),
                                           strict=True):
        c = curves[key]
        for k in range(c["mu"].shape[1]):
            mu = c["mu"][:, k]
            keep = np.convolve(mu > 0, np.ones(3), mode="same") > 0  # the triangle and its feet
            ax.plot(c["x"][keep], mu[keep], lw=1.5)
            ax.text(c["centres"][k], 1.04, f"{k + 1}", ha="center", va="bottom", fontsize=8)
        pad = 0.02 * (c["x"][-1] - c["x"][0])
        ax.set_xlim(c["x"][0] - pad, c["x"][-1] + pad)
        ax.set_ylim(0, 1.15)
        ax.set_xlabel(f"{label} ({unit})")
        ax.set_ylabel("membership $\\mu$")
        ax.set_title(f"({tag}) {c['mu'].shape[1]} triangular sets, strong partition", fontsize=10)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def learning_curves(summary: pd.DataFrame, paper: dict[float, float] | None = None) -> plt.Figure:
    """Greedy success rate (%) against training episodes per obstacle size: mean over seeds,
    a band of mean +/- 1 sd (clipped to [0, 100]); the paper's Table 1 value at the end."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for i, (size, g) in enumerate(summary.groupby("size", sort=True)):
        col = _size_colour(i)
        x, m, sd = g["episode"].to_numpy(), g["mean"].to_numpy(), g["sd"].fillna(0).to_numpy()
        ax.plot(x, m, color=col, lw=1.8, label=f"$L_{{obs}}$ = {size:g} m (ours, mean)")
        ax.fill_between(x, np.clip(m - sd, 0, 100), np.clip(m + sd, 0, 100), color=col, alpha=0.15)
        if paper is not None:
            v = value_at_size(paper, size)
            if np.isfinite(v):
                ax.plot([x[-1]], [v], marker="*", ms=12, color=col, mec="k", ls="none")
    if paper is not None:
        ax.plot([], [], marker="*", ms=12, color="w", mec="k", ls="none", label="paper (Table 1)")
    ax.set_xlabel("training episodes")
    ax.set_ylabel("greedy success rate (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", ncol=2)
    ax.set_title(f"Learning curves: mean over {int(summary['seeds'].max())} seeds, band = mean ± 1 sd",
                 fontsize=10)
    fig.tight_layout()
    return fig


def table1_distribution(per_seed: pd.DataFrame, table: pd.DataFrame) -> plt.Figure:
    """Table 1: every seed's success rate per size (dots), our mean and 95% CI, the paper's."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    sizes = sorted(per_seed["size"].unique())
    for i, size in enumerate(sizes):
        y = per_seed.loc[per_seed["size"] == size, "success"].to_numpy()
        jitter = (np.arange(y.size) - (y.size - 1) / 2) / max(y.size, 1) * 0.5
        ax.plot(i + jitter, y, "o", ms=3.5, color=OURS_COLOUR, alpha=0.55)
        row = table.loc[table["size"].map(lambda s, size=size: same_size(s, size))].iloc[0]
        ax.errorbar([i + 0.38], [row["mean"]], yerr=[[row["mean"] - row["ci_low"]],
                                                    [row["ci_high"] - row["mean"]]],
                    fmt="s", color="k", capsize=4, ms=5)
        if np.isfinite(row["paper"]):
            ax.plot([i], [row["paper"]], marker="*", ms=15, color=PAPER_COLOUR, mec="k", ls="none")
    ax.plot([], [], "o", color=OURS_COLOUR, label="ours, one seed")
    ax.errorbar([], [], yerr=[], fmt="s", color="k", label="ours, mean and 95% CI")
    ax.plot([], [], marker="*", ms=12, color=PAPER_COLOUR, mec="k", ls="none", label="paper")
    ax.set_xticks(range(len(sizes)), [f"{s:g}" for s in sizes])
    ax.set_xlabel("obstacle size $L_{obs}$ (m)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    ax.set_title("Table 1: success rate over 1000 test velocities, per seed", fontsize=10)
    fig.tight_layout()
    return fig


def success_vs_velocity(velocities: np.ndarray, shown: np.ndarray, shown_label: str,
                        probability: pd.DataFrame, size: float, threshold: float | None
                        ) -> plt.Figure:
    """Figure 3: (a) success (1) / failure (0) of one agent against the velocity, as the
    paper draws it; (b) the share of seeds that succeed, for ``size``; (c) for every size.
    ``threshold`` (m/s) marks the paper's 'no success above' velocity."""
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8), sharex=True)
    ax = axes[0]
    ax.step(velocities, shown, where="mid", color=OURS_COLOUR, lw=1.2)
    ax.set_ylim(-0.1, 1.1)
    ax.set_yticks([0, 1])
    ax.set_ylabel("success")
    ax.set_title(f"(a) Figure 3, $L_{{obs}}$ = {size:g} m, {shown_label}", fontsize=10)
    g = probability.loc[probability["size"].map(lambda s: same_size(s, size))]
    axes[1].plot(g["v"], g["probability"], color=OURS_COLOUR, lw=1.2)
    axes[1].set_ylabel("share of seeds")
    axes[1].set_ylim(-0.02, 1.02)
    axes[1].set_title(f"(b) success probability over {int(g['seeds'].iloc[0])} seeds, "
                      f"$L_{{obs}}$ = {size:g} m", fontsize=10)
    for i, (s, gs) in enumerate(probability.groupby("size", sort=True)):
        axes[2].plot(gs["v"], gs["probability"], color=_size_colour(i), lw=1.2,
                     label=f"$L_{{obs}}$ = {s:g} m")
    axes[2].set_ylabel("share of seeds")
    axes[2].set_ylim(-0.02, 1.02)
    axes[2].set_title("(c) success probability, every size", fontsize=10)
    axes[2].legend(fontsize=8)
    axes[2].set_xlabel("obstacle velocity $v_{obs}$ (m/s)")
    for a in axes:
        a.grid(alpha=0.3)
        if threshold is not None:
            a.axvline(threshold, color=PAPER_COLOUR, ls="--", lw=1)
    if threshold is not None:
        axes[0].text(threshold, 0.5, f" paper: no success above {threshold:g} m/s ",
                     color=PAPER_COLOUR, fontsize=8, va="center",
                     bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.85})
    fig.tight_layout()
    return fig


def _draw_footsteps(ax: plt.Axes, feet: pd.DataFrame, size: float, title: str,
                    labels: list[str] | None = None) -> None:
    n = len(feet)
    for k, row in feet.iterrows():
        y = -k
        ax.axhline(y - 0.3, color="0.85", lw=0.6, zorder=0)
        if np.isfinite(row["x_obs"]):
            ax.add_patch(Rectangle((row["x_obs"], y - 0.3), size, 0.6, facecolor="0.6",
                                   edgecolor="k", lw=0.8))
        ax.plot([row["left"]], [y], ls="none", ms=7, mec="k", **LEFT)
        ax.plot([row["right"]], [y + 0.12 if row["left"] == row["right"] else y], ls="none",
                ms=7, mec="k", **RIGHT)
        if labels is not None and k < len(labels) and labels[k]:
            ax.text(1.0, y, labels[k], transform=ax.get_yaxis_transform(), fontsize=7,
                    va="center", ha="left")
    ax.set_yticks([-k for k in range(n)], [("start" if k == 0 else f"step {k}") for k in range(n)])
    ax.set_ylim(-n + 0.4, 0.7)
    ax.set_xlabel("x (m), walking direction →")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, axis="x")


def footstep_sequences(panels: list[tuple[pd.DataFrame, str, list[str] | None]], size: float,
                       suptitle: str) -> plt.Figure:
    """Figures 4 and 5: at the start and after every step, the obstacle (rectangle, near side
    to far side) and both feet (circle: left, triangle: right), one row per step, one panel
    per sequence. ``panels`` are ``(footsteps table, title, per-row labels or None)``."""
    rows = max(len(p[0]) for p in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 0.55 * rows + 1.6),
                             squeeze=False)
    xmax = max(float(np.nanmax(np.r_[p[0]["left"], p[0]["right"], p[0]["x_obs"] + size]))
               for p in panels)
    for ax, (feet, title, labels) in zip(axes[0], panels, strict=True):
        _draw_footsteps(ax, feet, size, title, labels)
        ax.set_xlim(-0.1, xmax + 0.15)
    axes[0][0].plot([], [], ls="none", mec="k", label="left foot", **LEFT)
    axes[0][0].plot([], [], ls="none", mec="k", label="right foot", **RIGHT)
    axes[0][0].add_patch(Rectangle((0, 0), 0, 0, facecolor="0.6", edgecolor="k", label="obstacle"))
    axes[0][0].legend(fontsize=7, loc="lower left")
    fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    return fig


def seed_spread(values: np.ndarray, paper: float, xlabel: str, title: str) -> plt.Figure:
    """A histogram of one number over seeds with the paper's value and our mean marked."""
    x = np.asarray(values, dtype=float)
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    lo, hi = min(x.min(), paper), max(x.max(), paper)
    bins = np.linspace(np.floor(lo) - 1, np.ceil(hi) + 1, 25)
    ax.hist(x, bins=bins, color=OURS_COLOUR, alpha=0.7, edgecolor="k", lw=0.5,
            label=f"ours, {x.size} seeds")
    ax.axvline(x.mean(), color="k", lw=1.5, label=f"our mean {x.mean():.1f}")
    ax.axvline(paper, color=PAPER_COLOUR, ls="--", lw=1.5, label=f"paper {paper:g}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("seeds")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def joint_trajectories(panels: list[tuple[pd.DataFrame, str]], suptitle: str) -> plt.Figure:
    """The hip and knee angles (degrees) of both legs against time (s), one column per walk
    (:func:`fql.views.biped.walk`), with the joint limits dashed and the double supports
    (the end of every step) as faint vertical lines. ``panels`` are ``(walk, title)``."""
    from fql.views.biped import HIP_LIMITS, KNEE_LIMITS

    fig, axes = plt.subplots(2, len(panels), figsize=(5.2 * len(panels), 5.4), sharex=True,
                             squeeze=False)
    t_max = max(float(w["t"].max()) for w, _ in panels)
    for col, (w, title) in enumerate(panels):
        for row, (joint, limits, name) in enumerate((("hip", HIP_LIMITS, "hip angle"),
                                                     ("knee", KNEE_LIMITS, "knee flexion"))):
            ax = axes[row][col]
            for foot, style in (("left", LEFT), ("right", RIGHT)):
                ax.plot(w["t"], np.rad2deg(w[f"{joint}_{foot}"]), color=style["color"], lw=1.6,
                        label=f"{foot} leg")
            for lim in limits:
                ax.axhline(np.rad2deg(lim), color="0.4", ls="--", lw=0.8)
            for k in range(1, int(w["step"].max()) + 1):
                ax.axvline(k, color="0.85", lw=0.6, zorder=0)
            ax.set_xlim(0, t_max)
            ax.set_ylabel(f"{name} (deg)")
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(title, fontsize=9)
            else:
                ax.set_xlabel("time (s); one step per second")
    axes[0][0].legend(fontsize=7, loc="upper left")
    fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    return fig


def plot_comparison(long: pd.DataFrame, paper: dict[str, dict[float, float]] | None = None):
    """Grouped bars of success (%) per size, one panel per protocol; whiskers = 95% CI over
    seeds; the paper's values as stars."""
    protocols = list(dict.fromkeys(long["protocol"]))
    fig, axes = plt.subplots(len(protocols), 1, figsize=(8.5, 3.4 * len(protocols)), squeeze=False)
    for ax, prot in zip(axes[:, 0], protocols, strict=True):
        g = long[long["protocol"] == prot]
        names = list(dict.fromkeys(g["planner"]))
        sizes = sorted(set(g["L_obs (m)"]))
        width = 0.8 / len(names)
        for j, name in enumerate(names):
            r = g[g["planner"] == name].set_index("L_obs (m)").reindex(sizes)
            x = np.arange(len(sizes)) + (j - (len(names) - 1) / 2) * width
            err = np.vstack([r["mean (%)"] - r["ci_low (%)"], r["ci_high (%)"] - r["mean (%)"]])
            ax.bar(x, r["mean (%)"], width, yerr=np.nan_to_num(err), capsize=2, label=name)
        if paper and prot in paper:
            xs = [i for i, s in enumerate(sizes) if size_position(s, paper[prot]) is not None]
            ys = [value_at_size(paper[prot], sizes[i]) for i in xs]
            ax.plot(xs, ys, "*", ms=13, color="#d62728", mec="k", label="paper", zorder=5)
        ax.set_xticks(np.arange(len(sizes)), [f"{s:g}" for s in sizes])
        ax.set_xlabel("obstacle size $L_{obs}$ (m)")
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(0, 132)
        ax.set_yticks(np.arange(0, 101, 20))
        ax.set_title(prot, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7, ncol=4, loc="upper center")
    fig.tight_layout()
    return fig
