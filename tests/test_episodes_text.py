"""The report text of notebooks 05 (Table 2 / Figure 4) and 06 (Table 3 / Figure 5), from
fql.studies.experiments: built from tables, and the committed report's sections rebuilt from the
committed tables."""

from __future__ import annotations

import pandas as pd
import pytest

import fql.studies.experiments as ex
from fql.pipeline.report import figure, section, summary_table, table, with_notebook_link
from fql.storage.paths import Paths
from fql.storage.store import experiment_config
from fql.studies import paper
from fql.views import biped


def trace(outcomes: list[str]) -> pd.DataFrame:
    return pd.DataFrame({"outcome": outcomes})


def test_step_columns_name_the_seed_and_keep_the_table_order():
    assert list(ex.step_columns(3).values()) == [
        "step", "paper: L_step (m)", "paper replayed: d_obs before (m)", "paper replayed: outcome",
        "seed 3: d_obs before (m)", "seed 3: L_step (m)", "seed 3: outcome"]
    with_v = ex.step_columns(3, with_v=True)
    assert list(with_v)[1] == "paper_v_obs" and with_v["ours_v_obs"] == "seed 3: v_obs (m/s)"
    assert ex.counts_columns(0.15) == {"outcome": "outcome at v = 0.15 m/s"}


def test_table2_blocks_carry_the_numbers():
    counts = pd.DataFrame({"outcome": ["success", "crash_stance"], "seeds": [17, 13]})
    tables = {"steps": "STEPS", "counts": "COUNTS", "joints": "JOINTS"}
    blocks = ex.table2_blocks(trace(["running", "success"]), trace(["running"] * 4 + ["crash_landing"]),
                              counts, tables, ["FIG"], shown_seed=2, velocity=0.15, size=0.3, n_seeds=30)
    assert blocks[0] == ("The paper's step lengths, the gap to the obstacle before each step when the "
                         "paper's sequence is replayed through the model (it steps over at step 2: "
                         "success), and the greedy episode of our seed 2 at v = 0.15 m/s, L_obs = 0.3 m "
                         "(crash_landing after 5 steps). Over all 30 seeds, 17 step over at this velocity.")
    assert blocks[1:5] == ["STEPS", "COUNTS", "FIG", "JOINTS"] and blocks[5].startswith("Tables: ")
    assert ex.table2_title(0.15, 0.3) == "Table 2 and Figure 4: v = 0.15 m/s, L_obs = 0.3 m"
    (_, footsteps), (_, joints) = ex.figure4_captions(0.7, 0.45, 0.35, 0.06, 0.025)
    assert "left: the paper's steps replayed" in footsteps
    assert "height of 0.7 m and legs of 0.45 m + 0.35 m" in joints and "drawn 0.06 m high" in joints
    assert "every 0.025 s;" in joints
    with pytest.raises(ValueError, match=r"tables=\['steps'\] is invalid: allowed a mapping"):
        ex.table2_blocks(trace(["success"]), trace(["success"]), counts, {"steps": ""}, [],
                         shown_seed=0, velocity=0.1, size=0.2, n_seeds=30)


def test_table3_blocks_carry_the_numbers():
    blocks = ex.table3_blocks(trace(["running"] * 5 + ["success"]), trace(["running", "crash_stance"]),
                              {"steps": "STEPS", "rate": "RATE"}, ["F1", "F2"], shown_seed=4, trial=7,
                              n_trials=500, base=0.15, amplitude=0.05)
    assert blocks[0].startswith("Velocity redrawn every second, v_k = 0.15 + U[-0.05, 0.05] m/s.")
    assert "replayed: success at step 6) beside the greedy episode of our seed 4 on the draws of " \
           "trial 7 (crash_stance after 2 steps):" in blocks[0]
    assert blocks[1:6] == ["STEPS", "Success rate over 500 trials (the same draws for every seed), paper "
                           "beside ours:", "RATE", "F1", "F2"]
    assert ex.table3_title(0.2) == "Table 3 and Figure 5: random velocity, L_obs = 0.2 m"
    assert ex.figure5_captions(85.0)[1][1].endswith("dashed: the paper's 85%.")


def traces_from(steps: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The replayed and our episode's outcomes, from the side-by-side steps table."""
    return (trace([o for o in steps["replay_outcome"] if isinstance(o, str) and o]),
            trace([o for o in steps["ours_outcome"] if isinstance(o, str) and o]))


def committed_steps(report: str, ours: str) -> str:
    """The committed report's steps table, checked against ``ours`` (the same table rendered
    from the CSV): the CSV keeps 6 significant digits, so a value that is a tie at the report's
    2 decimals there (0.885, from 0.88499...) may round the other way; a cell may differ by one
    unit in the last place, every other cell must be the same text."""
    header = ours.split("\n", 1)[0]
    start = report.index("\n" + header + "\n") + 1
    theirs = report[start:report.index("\n\n", start)]
    rows_o, rows_t = ([r.split(" | ") for r in t.split("\n")] for t in (ours, theirs))
    assert len(rows_o) == len(rows_t)
    for ro, rt in zip(rows_o, rows_t, strict=True):
        assert len(ro) == len(rt)
        for a, b in zip(ro, rt, strict=True):
            if a != b:  # one unit in the last place at most
                assert abs(float(a) - float(b)) < 0.0100001, (a, b)
    return theirs


def committed_report() -> str:
    return Paths().report.read_text(encoding="utf-8")


def test_the_committed_table2_section_is_rebuilt_from_the_committed_tables():
    """results/README.md's section of notebook 05, byte for byte, from results/tables and the
    notebook's default parameters (seed 0, v = 0.1 m/s, L_obs = 0.2 m)."""
    paths, report = Paths(), committed_report()
    shown_seed, velocity, size = 0, 0.1, 0.2
    if f"## {ex.table2_title(velocity, size)}\n" not in report:
        pytest.skip("no notebook 05 section in the committed report")
    steps = pd.read_csv(paths.table("05_table2"))
    counts = pd.read_csv(paths.table("05_table2_seeds"))
    joints = pd.read_csv(paths.table("05_figure4_joints"))
    replay, ours = traces_from(steps)
    tables = {"steps": committed_steps(report, table(steps.rename(columns=ex.step_columns(shown_seed)), 2)),
              "counts": table(counts.rename(columns=ex.counts_columns(velocity))),
              "joints": table(joints.rename(columns=ex.JOINT_COLUMNS), 1)}
    captions = ex.figure4_captions(biped.HIP_HEIGHT, biped.THIGH, biped.SHANK, biped.OBSTACLE_HEIGHT,
                                   biped.SAMPLE_DT)
    text = section(ex.table2_title(velocity, size), *ex.table2_blocks(
        replay, ours, counts, tables, [figure(n, c) for n, c in captions], shown_seed=shown_seed,
        velocity=velocity, size=size, n_seeds=experiment_config(False).n_seeds))
    assert "\n\n" + with_notebook_link(text.strip("\n"), "05_table2") + "\n\n## " in report


def test_the_committed_table3_section_is_rebuilt_from_the_committed_tables():
    """results/README.md's section of notebook 06, byte for byte, from results/tables and the
    notebook's default parameters (seed 0, trial 0, 1000 trials, L_obs = 0.1 m)."""
    paths, report = Paths(), committed_report()
    shown_seed, trial, n_trials, size = 0, 0, 1000, 0.1
    if f"## {ex.table3_title(size)}\n" not in report:
        pytest.skip("no notebook 06 section in the committed report")
    steps = pd.read_csv(paths.table("06_table3"))
    rate = pd.read_csv(paths.table("06_table3_random_velocity"))
    replay, ours = traces_from(steps)
    tables = {"steps": table(steps.rename(columns=ex.step_columns(shown_seed, with_v=True)), 2),
              "rate": table(summary_table(rate, {"what": "what"}))}
    captions = ex.figure5_captions(paper.RANDOM_SUCCESS)
    text = section(ex.table3_title(size), *ex.table3_blocks(
        replay, ours, tables, [figure(n, c) for n, c in captions], shown_seed=shown_seed, trial=trial,
        n_trials=n_trials, base=paper.TABLE3_BASE, amplitude=paper.TABLE3_AMPLITUDE))
    assert "\n\n" + with_notebook_link(text.strip("\n"), "06_table3") + "\n\n## " in report
