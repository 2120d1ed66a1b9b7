"""Figure of notebook 13 (which reading of the paper reproduces the paper): the effects of the
open choices over the screened readings.

The function takes the effects table of :func:`fql.studies.readings.effects` (never trains or
simulates) and returns a matplotlib figure, to be saved with
:func:`fql.storage.files.save_figure`. Effects in percentage points.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fql.studies.readings import FACTORS, NUMBER_LABELS, NUMBERS, largest_interactions

CLOSER, FARTHER = "#2ca02c", "#d62728"  # lowers rms (closer to the paper) / raises it


def _factor_label(letter: str) -> str:
    f = next(f for f in FACTORS if f.letter == letter)
    v = f.values[1]
    shown = f"[{v[0]:g}, {v[1]:g}]" if isinstance(v, tuple) else str(v)
    return f"{letter} {f.field} = {shown}"


def effects(eff: pd.DataFrame, n_interactions: int = 10) -> plt.Figure:
    """Three panels: the main effect of every choice on ``rms`` (second reading minus today's;
    negative = closer to the paper), the ``n_interactions`` largest two-factor interactions on
    ``rms``, and the main effects on each of the six numbers as an annotated heat map."""
    main = eff[(eff["response"] == "rms") & (eff["kind"] == "main")].set_index("term")
    letters = [f.letter for f in FACTORS]
    fig = plt.figure(figsize=(16, 6.2))
    grid = fig.add_gridspec(1, 3, width_ratios=[1.25, 1.0, 1.55], wspace=0.55)
    ax1, ax2, ax3 = (fig.add_subplot(grid[0, i]) for i in range(3))

    y = np.arange(len(letters))
    vals = main.reindex(letters)["effect"].to_numpy(dtype=float)
    ax1.barh(y, np.nan_to_num(vals), color=[CLOSER if v < 0 else FARTHER for v in np.nan_to_num(vals)])
    ax1.set_yticks(y, [_factor_label(c) for c in letters], fontsize=8)
    ax1.invert_yaxis()
    ax1.axvline(0, color="black", lw=0.8)
    ax1.set_xlabel("effect on rms (pp; green: closer to the paper)")
    ax1.set_title("Main effects on rms", fontsize=10)
    ax1.grid(axis="x", alpha=0.3)

    top = largest_interactions(eff, "rms", n_interactions)
    y2 = np.arange(len(top))
    ax2.barh(y2, top["effect"], color=[CLOSER if v < 0 else FARTHER for v in top["effect"]])
    ax2.set_yticks(y2, [f"{t[0]} x {t[1]}" for t in top["term"]], fontsize=8)
    ax2.invert_yaxis()
    ax2.axvline(0, color="black", lw=0.8)
    ax2.set_xlabel("effect on rms (pp)")
    ax2.set_title(f"Largest {len(top)} two-factor interactions on rms", fontsize=10)
    ax2.grid(axis="x", alpha=0.3)

    m = eff[(eff["kind"] == "main") & (eff["response"].isin(NUMBERS))]
    grid_v = m.pivot(index="term", columns="response", values="effect").reindex(
        index=letters, columns=list(NUMBERS)).to_numpy(dtype=float)
    lim = max(float(np.nanmax(np.abs(grid_v))) if np.isfinite(grid_v).any() else 1.0, 1e-9)
    im = ax3.imshow(grid_v, cmap="coolwarm", vmin=-lim, vmax=lim, aspect="auto")
    for i in range(grid_v.shape[0]):
        for j in range(grid_v.shape[1]):
            v = grid_v[i, j]
            ax3.text(j, i, "–" if not np.isfinite(v) else f"{v:+.1f}", ha="center", va="center",
                     fontsize=7, color="black")
    ax3.set_yticks(np.arange(len(letters)), letters, fontsize=8)
    short = [NUMBER_LABELS[n].replace("Figure 3: success ", "Fig. 3: ").replace("random velocity",
                                                                                "random v")
             for n in NUMBERS]
    ax3.set_xticks(np.arange(len(NUMBERS)), short, rotation=30, ha="right", fontsize=8)
    ax3.set_title("Main effects on each number (pp)", fontsize=10)
    fig.colorbar(im, ax=ax3, fraction=0.04, pad=0.02, label="effect (pp)")
    fig.suptitle("Which reading reproduces the paper: effects of the open choices over the "
                 "screened readings (second reading minus today's)", fontsize=11)
    fig.subplots_adjust(left=0.13, right=0.95, bottom=0.2, top=0.88)
    return fig


__all__ = ["effects"]
