"""The figures' shared look: one colour per obstacle size and one per planner, the same in every
panel and every figure; red for the paper's values only (stars, dashed lines); text sizes that
stay readable at the size a figure is shown (JupyterLab and a repository browser show a PNG at
most about 1000 pixels wide: :data:`WIDTH` inches at the 120 dpi of
:func:`fql.storage.files.save_figure`); legends beside or below the data, never on it.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import matplotlib.pyplot as plt

WIDTH = 8.3  # in: the width of a full-width figure (996 px at 120 dpi)
PAPER_COLOUR = "#d62728"  # the paper's values, and nothing else
PAPER_STAR = dict(marker="*", ms=14, color=PAPER_COLOUR, mec="k", mew=0.8, ls="none")
SIZE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")  # by size order
LEFT_COLOUR, RIGHT_COLOUR = "#1f77b4", "#ff7f0e"  # the feet and legs, as in the recordings
# planners by family: a planner keeps its colour in every panel (none is red, the paper's)
PLANNER_COLOURS = (
    (r"^bound, continuous", "#4d4d4d"),
    (r"^bound", "#a6a6a6"),
    (r"^DP optimum", "#8c564b"),
    (r"^DP policy", "#c49c94"),
    (r"^A\*", "#17becf"),
    (r"^tabular Q 11x6", "#2ca02c"),
    (r"^tabular Q", "#98df8a"),
    (r"^exact reference", "#4d4d4d"),
    (r"^footstep search", "#17becf"),
    (r"^local \+ global", "#ff7f0e"),
    (r"^FQL, lateral", "#2ca02c"),
    (r"^FQL.*(random|noisy)", "#e377c2"),
    (r"^FQL.*improved", "#9467bd"),
    (r"^FQL", "#1f77b4"),
)
OTHER_COLOURS = ("#bcbd22", "#ff7f0e", "#7f7f7f", "#aec7e8", "#ffbb78")


def rgb(colour: str) -> tuple[int, int, int]:
    """``"#1f77b4"`` as ``(31, 119, 180)`` (the recordings' colours)."""
    return tuple(int(colour[k:k + 2], 16) for k in (1, 3, 5))


def size_colour(i: int) -> str:
    """The colour of the ``i``-th obstacle size in increasing order (0.1 m blue, 0.2 m orange,
    0.3 m green, 0.4 m purple for the paper's four)."""
    return SIZE_COLOURS[i % len(SIZE_COLOURS)]


def planner_colour(name: str, others: list[str] | None = None) -> str:
    """The colour of the planner ``name`` (by its family, :data:`PLANNER_COLOURS`); a name of no
    family takes the next of :data:`OTHER_COLOURS` in the order of ``others``."""
    for pattern, colour in PLANNER_COLOURS:
        if re.search(pattern, name):
            return colour
    order = [n for n in (others or [name]) if not any(re.search(p, n) for p, _ in PLANNER_COLOURS)]
    return OTHER_COLOURS[(order.index(name) if name in order else 0) % len(OTHER_COLOURS)]


def legend_below(fig: plt.Figure, handles: list, labels: list[str], ncol: int, height: float = 0.08,
                 fontsize: float = 9) -> None:
    """One legend for the whole figure in a band ``height`` (share of the figure) under the
    panels, and the panels laid out above it."""
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=fontsize, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    fig.tight_layout(rect=(0, height, 1, 1))
