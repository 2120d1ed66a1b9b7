"""Notebook 07's report section (fql.studies.recordings_text): built from tables, and the committed
report's section rebuilt from the committed tables."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from fql.pipeline.report import with_notebook_link
from fql.storage.files import markdown_table
from fql.storage.paths import Paths
from fql.storage.store import experiment_config
from fql.studies.recordings_text import HEADING, final_training, recordings_table, recordings_text
from fql.views import biped
from fql.views import recording as rec

DRAWING = {"hip_height": 0.72, "thigh": 0.4, "shank": 0.4, "sample_dt": 0.05}


def curves(last_rate: float = 81.17) -> pd.DataFrame:
    return pd.DataFrame({"obstacle_size": [0.2, 0.1, 0.2, 0.1], "episodes": [500, 500, 1000, 1000],
                         "success_rate": [10.0, 20.0, 64.55, last_rate],
                         "success_rate_sd": [1.0, 2.0, 10.78, 5.234],
                         "td_error": [0.5, 0.6, 0.3879, 0.4344]})


def episode(name: str, size: float, outcomes: list[str]) -> dict:
    return {"name": name, "what": f"what {name}", "size": size, "velocity": "0.100 constant",
            "trace": pd.DataFrame({"outcome": outcomes})}


def test_recordings_table_has_one_row_per_episode_and_the_training():
    t = recordings_table([episode("a", 0.2, ["", "", "success"]), episode("b", 0.1, ["crash_stance"])],
                         500, 30)
    assert list(t["recording"]) == ["`a.rrd`", "`b.rrd`", "`training.rrd`"]
    assert list(t["steps"]) == [3, 1, ""] and list(t["outcome"])[:2] == ["success", "crash_stance"]
    assert t["what"].iloc[2] == "success rate and mean abs TD error per 500 episodes"
    assert t["outcome"].iloc[2] == "mean of 30 seeds"


def test_final_training_is_the_last_block_by_size():
    final = final_training(curves())
    assert list(final["L_obs (m)"]) == [0.1, 0.2] and set(final["after episodes"]) == {1000}
    assert list(final.columns) == ["L_obs (m)", "after episodes", "success rate (%)", "sd over seeds",
                                   "mean abs TD error"]


def test_recordings_text_carries_the_numbers():
    none = pd.DataFrame({"obstacle_size": [0.4], "kind": ["success"]})
    text = recordings_text("TABLE", curves(), none, example_seed=3, n_test_velocities=1000,
                           snapshot_every=500, folder="out/rerun", **DRAWING)
    assert text.startswith(HEADING + "\n\n") and text.endswith("time-based id).\n")
    assert "of the seed-3 agent" in text and "(the\n1000 test velocities" in text
    assert "\n\nTABLE\n\n- L_obs = 0.4 m: the seed-3 agent has no success in the sweep" in text
    assert "`.venv/bin/rerun out/rerun/*.rrd`" in text and "hip at 0.72 m, legs of\n0.4 m + 0.4 m" in text
    assert "sampled every 0.05 s" in text and "each block of\n500 episodes" in text
    assert "| 0.1 | 1000 | 81.17 | 5.234 | 0.4344 |\n| 0.2 | 1000 | 64.55 |" in text
    # a wrong number in the curves changes the text
    wrong = recordings_text("TABLE", curves(81.18), none, example_seed=3, n_test_velocities=1000,
                            snapshot_every=500, folder="out/rerun", **DRAWING)
    assert "| 0.1 | 1000 | 81.17 |" not in wrong and "| 0.1 | 1000 | 81.18 |" in wrong
    # every sweep example present: no list of missing ones
    full = recordings_text("TABLE", curves(), none.iloc[:0], example_seed=3, n_test_velocities=1000,
                           snapshot_every=500, folder="out/rerun", **DRAWING)
    assert "\n\nTABLE\n\n\n**Play them back**" in full


def test_the_committed_section_is_rebuilt_from_the_committed_tables():
    """results/README.md's section of notebook 07, byte for byte, from results/tables."""
    paths = Paths()
    report = paths.report.read_text(encoding="utf-8")
    if HEADING not in report:
        pytest.skip("no notebook 07 section in the committed report")
    cfg = experiment_config(False)
    rows = pd.read_csv(paths.table("07_recordings"), dtype=str, keep_default_na=False)
    shown, training = rows.iloc[:-1], rows.iloc[-1]
    episodes = [{"name": re.fullmatch(r"`(.+)\.rrd`", r["recording"]).group(1), "what": r["what"],
                 "size": float(r["L_obs (m)"]), "velocity": r["v (m/s)"],
                 "trace": pd.DataFrame({"outcome": [""] * (int(r["steps"]) - 1) + [r["outcome"]]})}
                for _, r in shown.iterrows()]
    tc = pd.read_csv(paths.table("07_training_curves"))
    snapshot_every = int(tc["episodes"].min())
    table = recordings_table(episodes, snapshot_every, cfg.n_seeds)
    assert table.iloc[-1].tolist() == training.tolist()
    table_md = markdown_table(table, "%.2f")
    assert table_md + "\n" == paths.table("07_recordings", "md").read_text(encoding="utf-8")
    sweep = [(e["size"], e["what"].split()[1]) for e in episodes if e["what"].startswith("first ")]
    missing = pd.DataFrame([{"obstacle_size": float(s), "kind": k} for s in cfg.obstacle_sizes
                            for k in ("success", "failure") if (float(s), k) not in sweep],
                           columns=["obstacle_size", "kind"])
    text = recordings_text(table_md, tc, missing, example_seed=0, n_test_velocities=cfg.n_test_velocities,
                           snapshot_every=snapshot_every, folder="results/rerun",
                           hip_height=biped.HIP_HEIGHT, thigh=biped.THIGH, shank=biped.SHANK,
                           sample_dt=rec.SAMPLE_DT)
    assert "\n\n" + with_notebook_link(text.strip("\n"), "07_recordings") + "\n\n## " in report
