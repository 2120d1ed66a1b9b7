"""The space of readings of the paper searched by notebook ``13_which_reading``
(docs/model.md §7.24): every open choice that is a configuration field, with the paper's words,
its levels or range, and whether it acts in training or only at test time.

Three kinds of choice (:class:`Choice`):

- **two-level, training**: a field with two readings (the first the preset's) that changes the
  trained agent; these twelve span the stage-1 factorial (:data:`LETTERS`);
- **test time**: fields that change only how a trained table is tested (the greedy tie-break,
  exploration at test, learning during the test and the order of its samples); every trained
  reading is tested under every combination of them (:data:`TEST_VARIANTS`), which costs no
  training;
- **continuous** and **categorical**: the ranges of the fuzzy sets (the paper's Figure 2 draws
  them; its text does not fix them) and the third reading of ``reward_point``, searched by the
  model-based stage.

A point of the space is a dict ``{name: value}`` (:func:`params_to_changes` turns it into
:class:`fql.model.config.FQLConfig` changes; continuous values on their grid).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from fql.model import checks

TRAINING, TEST = "training", "test"


@dataclass(frozen=True)
class Choice:
    """One open choice. ``name``: the search parameter (the ``FQLConfig`` field, except the
    continuous ends of a range, which name the field and the end); ``kind``: ``"two-level"``,
    ``"categorical"`` or ``"continuous"``; ``levels``: the readings, the preset's first (two-level
    and categorical); ``bounds`` and ``step``: the continuous range and grid, ``levels[0]`` the
    preset's value; ``acts``: :data:`TRAINING` or :data:`TEST`; ``letter``: its letter in the
    factorial (two-level training choices); ``words``: the paper's words it reads; ``reading``:
    what each level means; ``section``: its paragraph of docs/model.md §7."""

    name: str
    kind: str
    levels: tuple[Any, ...]
    acts: str
    words: str
    reading: str
    section: str
    letter: str = ""
    bounds: tuple[float, float] | None = None
    step: float | None = None

    @property
    def field(self) -> str:
        """The :class:`FQLConfig` field the choice sets."""
        return self.name.split(":")[0]

    @property
    def preset(self) -> Any:
        return self.levels[0]


TWO_LEVEL = (
    Choice("v_obs_mode", "two-level", ("previous", "gap"), TRAINING,
           "v_obs is computed from the distance covered during 1s",
           "the obstacle's own displacement in the last second / the change of d_obs over the "
           "last step (the robot's step included)", "§7.5", "A"),
    Choice("d_obs_side", "two-level", ("near", "far"), TRAINING,
           "the distance between the front foot and the first side of the obstacle",
           "to the near side / to the far side", "§7.17", "B"),
    Choice("band_at", "two-level", ("after", "before"), TRAINING,
           "x_rob and x_obs are updated after each action",
           "eq. (8) on the gap after the step / before it", "§7.18", "C"),
    Choice("eps_reading", "two-level", ("greedy", "explore"), TRAINING,
           "The action with the best evaluation value has a probability P_eps to be chosen",
           "P_eps = 0.1 is the probability of the greedy choice / of exploring", "§7.7", "D"),
    Choice("terminal_bootstrap", "two-level", (False, True), TRAINING,
           "V_max(t+1) is the maximum Q-value for the activated rule at the next step time",
           "V(t+1) = 0 when an episode ends / eq. (6) on the state reached", "§7.9", "E"),
    Choice("reward_point", "two-level", ("front", "rear"), TRAINING,
           "x_rob and x_obs give the positions of the robot and of the obstacle",
           "x_rob of eqs. (8)-(9) is the front foot / the rear foot (the third reading, the "
           "body, in the model-based stage)", "§7.20", "F"),
    Choice("d_centres", "two-level", ("even", "dense"), TRAINING,
           "Figure 2(b) gives the membership functions of the distance",
           "distance centres evenly spaced / denser near the obstacle", "§7.6", "G"),
    Choice("set_ends", "two-level", ("shoulders", "triangles"), TRAINING,
           "6 and 11 triangular membership functions",
           "end sets are shoulders / triangles too", "§7.19", "H"),
    Choice("q_init", "two-level", (0.0, 2.0), TRAINING, "(silent on the initial table)",
           "q starts at 0 / at the success reward, 2", "§7.15", "J"),
    Choice("train_velocity", "two-level", ("episode", "step"), TRAINING,
           "the size of the obstacle is constant but the velocity of the obstacle may be modified",
           "drawn once per episode / redrawn from U[0, 0.4] m/s every second", "§7.12", "K"),
    Choice("v_obs_start", "two-level", ("moving", "zero"), TRAINING,
           "v_obs is computed from the distance covered during 1s",
           "one second of motion before the first step / v_obs = 0 before it", "§7.5", "L"),
    Choice("train_sizes", "two-level", ("each", "all"), TRAINING,
           "The size and velocity of the obstacle are included into [0, 0.4m] and [0, 0.4m/s] "
           "ranges respectively",
           "one agent per obstacle size / one agent trained over sizes drawn from (0, 0.4] m",
           "§7.11", "M"),
)
LETTERS = "".join(c.letter for c in TWO_LEVEL)
GENERATORS = {"M": "ABCDEFGHJKL"}
"""The stage-1 half fraction: M is the product of the other eleven columns, so the one word of
the defining relation has all twelve letters (resolution XII) and the preset (every column at
-1, an odd number of them in M's word) is a run."""

TEST_CHOICES = (
    Choice("test_ties", "two-level", ("first", "random"), TEST, "(silent on ties)",
           "the first best action at test time / one of the tied best, drawn", "§7.8"),
    Choice("test_policy", "two-level", ("greedy", "epsilon"), TEST,
           "The probability P_eps is equal to 0.1 and means that the random exploration is "
           "privileged during the learning phase",
           "greedy at test time / the epsilon-greedy choice of training kept at test time",
           "§7.21"),
    Choice("test_learning", "two-level", ("off", "on"), TEST,
           "After a full training, we test the footstep planning approach with 1000 velocity "
           "samples", "learning stops at the end of training / goes on during the test", "§7.22"),
    Choice("test_order", "two-level", ("ascending", "shuffled"), TEST,
           "1000 velocity samples covering uniformly the input range [0, 0.4]m/s",
           "the samples in ascending order / in a random order (with learning during the test)",
           "§7.22"),
)
TEST_VARIANTS: tuple[dict[str, Any], ...] = (
    {},
    {"test_ties": "random"},
    {"test_policy": "epsilon"},
    {"test_ties": "random", "test_policy": "epsilon"},
    {"test_learning": "on", "test_policy": "epsilon"},
    {"test_learning": "on", "test_policy": "epsilon", "test_order": "shuffled"},
)
"""Every meaningful combination of the test-time choices: with learning off, the tie-break and
exploration at test (four); with learning on, the training loop goes on, its own exploration and
ties included (so ``test_policy = "epsilon"``, ``test_ties`` unused), in either order (two)."""

CONTINUOUS = (
    Choice("d_range:high", "continuous", (2.5,), TRAINING,
           "Figure 2(b) gives the membership functions of the distance",
           "the centre of the last distance set, m (the first at 0)", "§7.6",
           bounds=(1.0, 3.0), step=0.05),
    Choice("v_range:low", "continuous", (0.0,), TRAINING,
           "Figure 2(a) gives the membership functions of the obstacle velocity",
           "the centre of the first velocity set, m/s", "§7.6", bounds=(0.0, 0.1), step=0.01),
    Choice("v_range:high", "continuous", (0.4,), TRAINING,
           "Figure 2(a) gives the membership functions of the obstacle velocity",
           "the centre of the last velocity set, m/s", "§7.6", bounds=(0.12, 0.9), step=0.02),
)
CATEGORICAL = (
    Choice("reward_point", "categorical", ("front", "rear", "body"), TRAINING,
           "x_rob and x_obs give the positions of the robot and of the obstacle",
           "x_rob of eqs. (8)-(9): the front foot / the rear foot / the body, midway", "§7.20"),
)
SEARCHED = tuple(c for c in TWO_LEVEL if c.name != "reward_point") + CATEGORICAL + CONTINUOUS
"""The parameters of the model-based stage: the two-level training choices, ``reward_point``
with its three readings, and the continuous ranges."""


def row_params(row: np.ndarray) -> dict[str, Any]:
    """A factorial row (±1 per letter of :data:`LETTERS`) as a point: ``{name: level}``, the
    continuous choices at their preset values."""
    row = np.asarray(row)
    if row.shape != (len(LETTERS),) or not np.all(np.isin(row, (-1, 1))):
        checks.fail("row", checks.short(row), f"{len(LETTERS)} values of -1 or +1")
    out: dict[str, Any] = {c.name: c.levels[int(s > 0)] for c, s in zip(TWO_LEVEL, row, strict=True)}
    out.update({c.name: c.preset for c in CONTINUOUS})
    return out


def on_grid(value: float, choice: Choice) -> float:
    """``value`` rounded to the nearest point of ``choice``'s grid (``bounds[0] + i step``)."""
    lo, hi = choice.bounds
    i = round((float(value) - lo) / choice.step)
    return float(min(max(round(lo + i * choice.step, 10), lo), hi))


def params_to_changes(params: Mapping[str, Any]) -> dict[str, Any]:
    """The :class:`FQLConfig` changes of a point (only the fields off the preset), continuous
    values snapped to their grid (:func:`on_grid`); ``ValueError`` for an unknown name or level."""
    known = {c.name: c for c in (*TWO_LEVEL, *CATEGORICAL, *CONTINUOUS, *TEST_CHOICES)}
    unknown = sorted(set(params) - set(known))
    if unknown:
        checks.fail("params", sorted(params), f"names among {sorted(known)}")
    out: dict[str, Any] = {}
    ranges: dict[str, list[float]] = {}
    for name, value in params.items():
        c = known[name]
        if c.kind == "continuous":
            field, end = name.split(":")
            ranges.setdefault(field, [np.nan, np.nan])[("low", "high").index(end)] = on_grid(value, c)
            continue
        checks.one_of(value, name, c.levels)
        if value != c.preset:
            out[c.field] = value
    for field, (lo, hi) in ranges.items():
        pre = {c.name.split(":")[1]: c.preset for c in CONTINUOUS if c.field == field}
        pair = (pre.get("low", 0.0) if np.isnan(lo) else lo, pre["high"] if np.isnan(hi) else hi)
        if pair != (pre.get("low", 0.0), pre["high"]):
            out[field] = pair
    return out


__all__ = ["CATEGORICAL", "CONTINUOUS", "GENERATORS", "LETTERS", "SEARCHED", "TEST", "TEST_CHOICES",
           "TEST_VARIANTS", "TRAINING", "TWO_LEVEL", "Choice", "on_grid", "params_to_changes",
           "row_params"]
