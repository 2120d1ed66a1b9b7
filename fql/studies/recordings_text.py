"""Notebook 07's report section: the table of the rerun recordings and the text around it.

The notebook records the episodes (``fql.views.recording``) and passes what it recorded here;
these functions only build the table of recordings and the Markdown of the section, so the
text is tested without writing a recording.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from fql.storage.files import markdown_table

HEADING = "## Rerun recordings (step-by-step playback)"
FINAL_COLUMNS = {"obstacle_size": "L_obs (m)", "episodes": "after episodes",
                 "success_rate": "success rate (%)", "success_rate_sd": "sd over seeds",
                 "td_error": "mean abs TD error"}


def recordings_table(episodes: Sequence[Mapping[str, Any]], snapshot_every: int, n_seeds: int
                     ) -> pd.DataFrame:
    """One row per recorded episode and one for the training recording, each named by its file
    (as code, not a link: the recordings are written by ``make reproduce``, not committed).

    ``episodes``: dicts with ``name`` (file stem), ``what``, ``size`` (L_obs, m), ``velocity``
    (text, m/s) and ``trace`` (the episode's steps, column ``outcome``); ``snapshot_every``:
    training episodes per block of the training recording; ``n_seeds``: seeds it averages."""
    rows = [{"recording": f"`{e['name']}.rrd`", "what": e["what"],
             "L_obs (m)": e["size"], "v (m/s)": e["velocity"], "steps": len(e["trace"]),
             "outcome": e["trace"]["outcome"].iloc[-1]} for e in episodes]
    rows.append({"recording": "`training.rrd`",
                 "what": f"success rate and mean abs TD error per {snapshot_every} episodes",
                 "L_obs (m)": "all", "v (m/s)": "U[0, 0.4] (training)", "steps": "",
                 "outcome": f"mean of {n_seeds} seeds"})
    return pd.DataFrame(rows)


def final_training(curves: pd.DataFrame) -> pd.DataFrame:
    """The last block of the training curves (``fql.views.recording.training_curves``: columns
    ``obstacle_size`` (m), ``episodes``, ``success_rate`` (%), ``success_rate_sd``,
    ``td_error``), one row per obstacle size in increasing order, with the report's names."""
    final = curves[curves["episodes"] == curves["episodes"].max()].sort_values("obstacle_size")
    return final.rename(columns=FINAL_COLUMNS).reset_index(drop=True)


def recordings_text(table_md: str, curves: pd.DataFrame, missing: pd.DataFrame, *, example_seed: int,
                    n_test_velocities: int, snapshot_every: int, folder: str, hip_height: float,
                    thigh: float, shank: float, sample_dt: float) -> str:
    """Notebook 07's report section.

    ``table_md``: the Markdown of :func:`recordings_table`; ``curves``: the training curves
    (the section shows :func:`final_training`); ``missing``: the sweep examples that do not
    exist (columns ``obstacle_size`` (m), ``kind``); ``folder``: where the recordings are, as
    the reader should type it; ``hip_height``, ``thigh``, ``shank``: the drawn biped (m);
    ``sample_dt``: the recordings' motion sampling step (s)."""
    final_md = markdown_table(final_training(curves), "%.4g")
    none = "".join(f"- L_obs = {r.obstacle_size} m: the seed-{example_seed} agent has no {r.kind} in the "
                   "sweep, so there is no recording of it.\n" for r in missing.itertuples())
    return f"""{HEADING}

Every episode the paper shows, and for each obstacle size the first success and the first failure
of the seed-{example_seed} agent in the constant-velocity test sweep (the
{n_test_velocities} test velocities in increasing order), is a [rerun](https://rerun.io)
recording in `{folder}/` (written by `make reproduce`; not committed), with one recording of the
training. Each file is at most 5 MB.

{table_md}

{none}
**Play them back** (the viewer is part of the pinned `rerun-sdk`; nothing else to install):

- all recordings in the native viewer: `make view`, or `.venv/bin/rerun {folder}/*.rrd`;
- one recording: `.venv/bin/rerun {folder}/table2_figure4.rrd`;
- in a web browser instead: `.venv/bin/rerun --web-viewer {folder}/table2_figure4.rrd`
  (then open the printed `http://localhost:9090` address).

Each recording is named after what it shows (the title in the table above). Pick one in the left
panel, press play (space bar) or drag the time cursor. The default layout shows the world from the
side, up being up (ground, obstacle, a planar biped: hip at {hip_height:g} m, legs of
{thigh:g} m + {shank:g} m in two colours, blue left and orange right, the swing foot's
path over the obstacle and the footprints), the planner's time series (step length and d_obs,
v_obs, reward and Q) with the joint angles (hip from the vertical, knee flexion, both legs, by
inverse kinematics at every sample), and the 6 x 11 rule strengths with the local action of every
firing rule, side by side; the events
panel lists each step's reward and the outcome (`success`, `crash_stance` or `crash_landing`). Two
timelines: `time` (seconds; the motion is sampled every {sample_dt} s) and `step` (one tick per
step: the state after it and the decision that made it). The biped is a drawing (the
model moves feet only); a step its legs could not reach would be drawn as feet only, with a
warning among the events. The training recording has one timeline, `episode`, and opens on the
whole of training.

Training, mean over seeds (greedy success rate of the snapshot after each block of
{snapshot_every} episodes on the test velocities; table `tables/07_training_curves.csv`),
at the end of training:

{final_md}

The recordings carry no wall-clock time and fixed ids, so two runs compare identical with
`.venv/bin/rerun rrd compare a.rrd b.rrd` (the files' bytes differ, because rerun stamps every row
and chunk with a time-based id).
"""


__all__ = ["FINAL_COLUMNS", "HEADING", "final_training", "recordings_table", "recordings_text"]
