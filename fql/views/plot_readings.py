"""Figure of notebook 13 (which reading of the paper reproduces the paper): the effects of the
open choices over the screened readings.

The function takes the effects table of :func:`fql.studies.readings.effects` (never trains or
simulates) and returns a matplotlib figure, to be saved with
:func:`fql.storage.files.save_figure`. Effects in percentage points.
"""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fql.studies.readings import FACTORS, NUMBER_LABELS, NUMBERS, largest_interactions
from fql.views.style import WIDTH

CLOSER, FARTHER = "#2ca02c", "#9467bd"  # lowers rms (closer to the paper) / raises it
RMS = ("rms: the root mean square, over the six numbers, of our mean minus the paper's value "
       "(percentage points)")


def _shown(v) -> str:
    return f"[{v[0]:g}, {v[1]:g}]" if isinstance(v, tuple) else str(v)


def _factor(letter: str):
    return next(f for f in FACTORS if f.letter == letter)


def _factor_label(letter: str) -> str:
    """``A v_obs_mode: previous → gap``: the factor, its preset reading and its second one."""
    f = _factor(letter)
    return f"{letter} {f.field}: {_shown(f.values[0])} → {_shown(f.values[1])}"


def _bars(ax: plt.Axes, values: np.ndarray, labels: list[str], title: str) -> None:
    y = np.arange(len(values))
    v = np.nan_to_num(values)
    ax.barh(y, v, color=[CLOSER if x < 0 else FARTHER for x in v])
    ax.set_yticks(y, labels, fontsize=8.5)
    ax.invert_yaxis()
    ax.axvline(0, color="black", lw=0.8)
    ax.set_xlabel("effect on rms (percentage points)")
    ax.set_title(title, fontsize=10)
    ax.grid(axis="x", alpha=0.3)


def effects(eff: pd.DataFrame, n_interactions: int = 10) -> plt.Figure:
    """Three panels: (a) the main effect of every choice on ``rms`` (the mean at its second
    reading minus the mean at the preset's; negative = closer to the paper), (b) the
    ``n_interactions`` largest two-factor interactions on ``rms``, (c) the main effects on each
    of the six numbers as an annotated heat map; every factor named with its two readings."""
    main = eff[(eff["response"] == "rms") & (eff["kind"] == "main")].set_index("term")
    letters = [f.letter for f in FACTORS]
    fig = plt.figure(figsize=(WIDTH * 1.1, 11.5))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.0, 1.15], width_ratios=[1.0, 1.0], hspace=0.5,
                            wspace=1.0)
    ax1, ax2, ax3 = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])

    _bars(ax1, main.reindex(letters)["effect"].to_numpy(dtype=float),
          [_factor_label(c) for c in letters], "(a) main effect of each choice on rms")
    top = largest_interactions(eff, "rms", n_interactions)
    _bars(ax2, top["effect"].to_numpy(dtype=float),
          [f"{t[0]} {_factor(t[0]).field} ×\n{t[1]} {_factor(t[1]).field}" for t in top["term"]],
          f"(b) largest {len(top)} interactions on rms")
    ax2.tick_params(axis="y", labelsize=8)

    m = eff[(eff["kind"] == "main") & (eff["response"].isin(NUMBERS))]
    grid_v = m.pivot(index="term", columns="response", values="effect").reindex(
        index=letters, columns=list(NUMBERS)).to_numpy(dtype=float)
    lim = max(float(np.nanmax(np.abs(grid_v))) if np.isfinite(grid_v).any() else 1.0, 1e-9)
    im = ax3.imshow(grid_v, cmap="BrBG", vmin=-lim, vmax=lim, aspect="auto")  # not (a)'s colours
    for i in range(grid_v.shape[0]):
        for j in range(grid_v.shape[1]):
            v = grid_v[i, j]
            ax3.text(j, i, "–" if not np.isfinite(v) else f"{v:+.1f}", ha="center", va="center",
                     fontsize=8.5, color="white" if np.isfinite(v) and abs(v) > 0.6 * lim else "black")
    ax3.set_yticks(np.arange(len(letters)), [_factor_label(c) for c in letters], fontsize=8.5)
    short = []
    for n in NUMBERS:
        head, _, size = NUMBER_LABELS[n].replace("success above", "above").rpartition(", L = ")
        short.append(textwrap.fill(head, 14) + f"\nL = {size}" if head else NUMBER_LABELS[n])
    ax3.set_xticks(np.arange(len(NUMBERS)), short, fontsize=8)
    ax3.xaxis.tick_top()
    ax3.set_title("(c) main effect of each choice on each of the six numbers: the success rate at the "
                  "second reading\nminus at the preset's (percentage points; teal: higher, brown: lower)",
                  fontsize=10, pad=58)
    fig.colorbar(im, ax=ax3, fraction=0.03, pad=0.02, label="effect on the success rate (percentage points)")
    fig.suptitle("Which reading reproduces the paper: effects of the open choices over the screened "
                 "readings\n(second reading minus the preset's; green: closer to the paper, purple: "
                 "farther)\n" + RMS,
                 fontsize=10.5)
    fig.subplots_adjust(left=0.3, right=0.93, bottom=0.03, top=0.87)
    return fig


__all__ = ["effects"]
