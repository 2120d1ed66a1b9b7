"""The velocity threshold of the paper's Figure 3, measured (notebook ``13_which_reading``,
docs/model.md §7.25).

The paper: "there is a threshold (0.12m/s approximately when L_obs = 0.2m) where our footstep
planning never finds a solution". Its Table 1 fits a clean threshold at every size: a policy
that succeeds at every test velocity below ``v*`` and at none above succeeds on ``v* / 0.4`` of
the sweep, so Table 1 implies ``v* = 0.4 x rate`` (:func:`implied_thresholds`; 31.3 % at 0.2 m
is 0.125 m/s, next to the 0.12 m/s the text reads on Figure 3).

- :func:`step_fit`: the threshold of one agent's sweep: the cut ``v*`` that best separates its
  successes (below) from its failures (above), and the share of the test velocities that cut
  classifies right (1 for a clean threshold);
- :func:`signature`: the paper's signature in a reading, tested from the per-size fits: clean
  steps (agreement at least :data:`CLEAN`) at a threshold inside the test range at every size,
  the threshold falling as the obstacle grows;
- :data:`MECHANISMS`: the mechanisms that could make a velocity above which nothing succeeds,
  each one change from the preset, tested on its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from fql.model import checks

CLEAN = 0.95  # a sweep is a clean step when a cut classifies this share of velocities right


def implied_thresholds(rates: Mapping[float, float], v_low: float = 0.0, v_high: float = 0.4
                       ) -> dict[float, float]:
    """The threshold (m/s) a clean step at each size's success rate (%) implies: ``v_low +
    (v_high - v_low) rate / 100`` (success at every velocity below it, none above)."""
    return {float(s): v_low + (v_high - v_low) * float(r) / 100.0 for s, r in rates.items()}


def step_fit(success: np.ndarray, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The best threshold of each sweep, ``success (..., m)`` (bool) at increasing
    ``velocities (m,)`` (m/s): ``(v_star, agreement)``, both ``(...)``. The cut ``c`` (0 to
    ``m``) predicts success at the first ``c`` velocities and failure above; ``agreement`` is
    the largest share of velocities a cut predicts right, ``v_star`` that cut's velocity
    (midway between the last predicted success and the first predicted failure; the first
    velocity for ``c = 0``, the last for ``c = m``); ties go to the lowest cut."""
    s = np.asarray(success, dtype=bool)
    v = checks.array(velocities, "velocities", (None,), unit="m/s")
    if s.shape[-1:] != v.shape or np.any(np.diff(v) <= 0):
        checks.fail("velocities", checks.short(v), f"increasing velocities, one per sweep column "
                    f"({s.shape[-1] if s.ndim else 0})")
    m = v.size
    ok = np.concatenate([np.zeros(s.shape[:-1] + (1,)), np.cumsum(s, axis=-1)], axis=-1)
    fails_after = (m - np.arange(m + 1)) - (ok[..., -1:] - ok)
    right = ok + fails_after  # successes below the cut + failures above it
    c = np.argmax(right, axis=-1)
    edges = np.concatenate([[v[0]], (v[:-1] + v[1:]) / 2.0, [v[-1]]])
    return edges[c], np.take_along_axis(right, c[..., None], axis=-1)[..., 0] / m


def signature(v_star: Mapping[float, float], agreement: Mapping[float, float],
              v_range: tuple[float, float] = (0.0, 0.4), clean: float = CLEAN) -> dict[str, Any]:
    """The paper's signature in per-size fits (mean over seeds of :func:`step_fit`): ``clean``
    (every size's agreement >= ``clean``), ``inside`` (every threshold strictly inside
    ``v_range``: success does fall to zero within the test range), ``falling`` (the threshold
    strictly decreases as the size grows) and ``shown`` (all three)."""
    sizes = sorted(float(s) for s in v_star)
    vs = np.array([v_star[s] for s in sizes], dtype=float)
    ag = np.array([agreement[s] for s in sizes], dtype=float)
    out = {"clean": bool(np.all(ag >= clean)),
           "inside": bool(np.all((vs > v_range[0]) & (vs < v_range[1]))),
           "falling": bool(len(vs) > 1 and np.all(np.diff(vs) < 0))}
    out["shown"] = out["clean"] and out["inside"] and out["falling"]
    return out


@dataclass(frozen=True)
class Mechanism:
    """A mechanism that could produce a velocity above which nothing succeeds: ``group`` (what
    it acts on), ``name``, ``changes`` (FQLConfig fields, one change from the preset), ``why``."""

    group: str
    name: str
    changes: dict[str, Any] = field(default_factory=dict)
    why: str = ""


MECHANISMS: tuple[Mechanism, ...] = (
    Mechanism("observation", "velocity sets end at 0.12 m/s", {"v_range": (0.0, 0.12)},
              "above the last velocity centre every velocity is seen as the same one (the "
              "shoulder, §3.1): a policy right for 0.12 m/s meets faster obstacles it cannot "
              "tell apart"),
    Mechanism("observation", "v_obs as the change of d_obs", {"v_obs_mode": "gap"},
              "the observed velocity includes the robot's own step (§7.5)"),
    Mechanism("reward band", "eq. (8) before the step", {"band_at": "before"},
              "every running step earns 0 (§7.18): only eq. (9) teaches"),
    Mechanism("reward band", "x_rob is the rear foot", {"reward_point": "rear"},
              "eqs. (8)-(9) on the rear foot (§7.20): a success earns eq. (8) on the rear foot's "
              "gap, so the reward is highest for slow obstacles"),
    Mechanism("reward band", "x_rob is the body", {"reward_point": "body"},
              "eqs. (8)-(9) at the midpoint of the feet (§7.20)"),
    Mechanism("step bounds", "longest step 0.4 m", {"actions": (0.1, 0.2, 0.3, 0.4)},
              "a shorter longest step narrows the landing window beyond the obstacle"),
    Mechanism("step bounds", "shortest step 0.3 m", {"actions": (0.3, 0.35, 0.4, 0.45, 0.5)},
              "a longer shortest step makes the gap shrink by at least 0.3 m + v per step, and "
              "leaves no whole number of steps into the window at some velocities"),
    Mechanism("training distribution", "trained below 0.12 m/s", {"train_v_high": 0.12},
              "the agent never meets a faster obstacle in training"),
    Mechanism("training distribution", "velocity redrawn every second", {"train_velocity": "step"},
              "the observed velocity says nothing about the next second in training (§7.12), "
              "so the policy learns to ignore it"),
    Mechanism("training distribution", "one agent for all sizes", {"train_sizes": "all"},
              "the size is not observed (§7.11): one policy for every size"),
    Mechanism("exploration at test", "epsilon-greedy at test", {"test_policy": "epsilon"},
              "the random local actions of training kept at test time (§7.21)"),
    Mechanism("exploration at test", "learning during the test",
              {"test_learning": "on", "test_policy": "epsilon"},
              "the training loop goes on over the test samples in ascending order (§7.22)"),
)


def mechanism_table(fits: pd.DataFrame, sizes: Sequence[float], v_range: tuple[float, float],
                    clean: float = CLEAN) -> pd.DataFrame:
    """One row per mechanism of the long per-seed fit table ``fits`` (columns ``mechanism``,
    ``group``, ``size``, ``seed``, ``v_star``, ``agreement``, ``rate``): its group, per size the
    mean threshold, agreement and rate, then the :func:`signature` flags, in the mechanisms'
    order."""
    rows = []
    for name, g in fits.groupby("mechanism", sort=False):
        by = g.groupby("size")
        vs, ag, rt = by["v_star"].mean(), by["agreement"].mean(), by["rate"].mean()
        row: dict[str, Any] = {"mechanism": name,
                               "group": str(g["group"].iloc[0]) if "group" in g else ""}
        for s in sizes:
            hit = [x for x in vs.index if checks.same_size(float(x), float(s))]
            key = hit[0] if hit else None
            row[f"v* at {s:g} m (m/s)"] = float(vs[key]) if key is not None else np.nan
            row[f"agreement at {s:g} m"] = float(ag[key]) if key is not None else np.nan
            row[f"rate at {s:g} m (%)"] = float(rt[key]) if key is not None else np.nan
        row.update(signature(dict(vs.items()), dict(ag.items()), v_range, clean))
        rows.append(row)
    return pd.DataFrame(rows)


__all__ = ["CLEAN", "MECHANISMS", "Mechanism", "implied_thresholds", "mechanism_table",
           "signature", "step_fit"]
