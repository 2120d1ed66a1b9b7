"""Notebook 12's report section (fql.studies.durations.report_blocks): built from tables, and the
committed report's section rebuilt from the committed tables."""

from __future__ import annotations

import pandas as pd
import pytest

import fql.studies.durations as du
from fql.model.env import DURATIONS
from fql.pipeline.report import figure, section, table, with_notebook_link
from fql.storage.paths import Paths
from fql.storage.store import experiment_config

FIXED_DP, CHOSEN_DP = "DP, T = 1 s (%)", "DP, T in {0.6, 0.8, 1, 1.2, 1.4} s (%)"  # dp_gain columns


def small(shortfalls: tuple[float, float] = (1.0, 3.0)):
    cfg = experiment_config(True)
    runs = du.fql_runs(cfg, du.Plan(episodes_paper=10, episodes_improved=20, episodes_random=30))
    run = runs[du.goal_run(runs)]
    short = pd.DataFrame({"planner": [run.name, run.name, "other"], "L_obs (m)": [0.1, 0.2, 0.1],
                          "shortfall (points)": [*shortfalls, 50.0],
                          "shortfall ci_low": [0.5, 2.25, 40.0], "shortfall ci_high": [1.5, 3.75, 60.0]})
    curve = pd.DataFrame({"episode": [5, 5, 20, 20, 30, 30], "L_obs (m)": [0.1, 0.2] * 3,
                          "mean (%)": [40.0, 30.0, 90.0, 70.0, 91.25, 80.0],
                          "ci_low (%)": [0, 0, 0, 0, 89.0, 79.0], "ci_high (%)": [0, 0, 0, 0, 93.5, 81.0]})
    gain = pd.DataFrame({FIXED_DP: [99.0, 93.75], CHOSEN_DP: [100.0, 99.5]})
    return cfg, run, short, curve, gain


def test_the_runs_and_the_plan():
    cfg = experiment_config(True)
    plan = du.plan(False, n_trials=300, episodes_random=40)
    runs = du.fql_runs(cfg, plan)
    assert [r.name for r in runs] == [
        "FQL paper preset", "FQL paper preset, joint", "FQL paper preset, independent",
        "FQL improved", "FQL improved, joint", "FQL improved, independent",
        "FQL improved, trained on the random process",
        "FQL improved, trained on the random process, joint",
        "FQL improved, trained on the random process, independent",
        "FQL improved, trained on the random process, joint, band v T"]
    assert [r.control for r in runs[:3]] == [du.NO, du.YES, du.YES]
    goal = runs[du.goal_run(runs)]
    assert goal.config.durations == DURATIONS and goal.config.episodes == 40 and not goal.constant
    assert goal.config.train_noise == 0.1 and goal.config.band_unit == "nominal"
    assert du.find_run(runs, "improved_random", band_unit="step") == 9
    with pytest.raises(ValueError, match="learner='other' is invalid"):
        du.find_run(runs, "other")
    quick = du.plan(True, n_trials=300)
    assert quick.n_trials == du.QUICK_PLAN["n_trials"] and quick.dp_grid == (251, 41)
    assert plan.fine_durations[0] == 0.6 and len(plan.fine_durations) == 17
    assert list(plan.duration_sets) == [du.ONE_SECOND, du.CANDIDATES, "17 durations"]
    with pytest.raises(ValueError, match="n_trials=0 is invalid"):
        du.plan(n_trials=0)
    with pytest.raises(ValueError, match="amplitude=0.3 is invalid"):
        du.plan(amplitude=0.3)


def test_protocol_texts():
    p = du.protocol_texts(1000, 0.1, 0.05, 200)
    assert p == {du.CONSTANT: "constant velocity (1000 test velocities)",
                 du.RANDOM: "random velocity v = 0.1 + U[-0.05, 0.05] m/s per step (200 trials)"}


def test_goal_verdict_reached_and_not():
    cfg, run, short, curve, _ = small()
    text = du.goal_verdict(cfg, run, short, curve, 2.0)
    assert text.startswith("**Goal (within 2 points of the DP policy with T chosen, every size): "
                           "not reached.**")
    assert f"The largest shortfall of '{run.name}' (30 episodes) is 3.0 points at L = 0.2 m" in text
    assert "(95% CI [2.2, 3.8]);" in text  # the worst size's CI, not the other planner's
    assert "from episode 5 to 30 the success on the trials moves L = 0.1 m: 40.0 -> 91.2 %, " \
           "L = 0.2 m: 30.0 -> 80.0 %;" in text
    assert f"{run.config.n_rules} rules x {len(cfg.actions) * len(DURATIONS)} (length, duration) pairs" \
        in text
    assert "within 2 points at L = 0.1 m." in text
    # last step of the curve: +1.2 at 0.1 (CI half-width 2.25: flat), +10.0 at 0.2 (1.0: rising)
    assert "over the last 10 episodes it changes by +1.2 at L = 0.1 m, +10.0 at L = 0.2 m points, " \
           "more than the last point's 95% CI half-width at L = 0.2 m (still rising" in text
    assert "within it at L = 0.1 m (slow, which does not show a plateau" in text
    assert "The same learner with T = 1 s" not in text  # without the long table
    other = pd.concat([short, pd.DataFrame({
        "planner": [f"FQL {run.label}, independent"] * 2, "L_obs (m)": [0.1, 0.2],
        "shortfall (points)": [0.5, 2.5], "shortfall ci_low": [0.0, 2.0],
        "shortfall ci_high": [1.0, 3.0]})], ignore_index=True)
    assert (f"of the one-output learner. '{run.name[:-7]}, "
            "independent': largest shortfall 2.5 points at L = 0.2 m, within 2 points at L = 0.1 m.") \
        in du.goal_verdict(cfg, run, other, curve, 2.0)
    long = pd.DataFrame({"protocol": du.RANDOM, "L_obs (m)": [0.1, 0.2, 0.1, 0.2],
                         "planner": [f"FQL {run.label}"] * 2 + ["DP policy"] * 2,
                         "duration": du.NO, "mean (%)": [97.0, 90.0, 100.0, 94.5]})
    short["FQL mean (%)"], short["DP policy (%)"] = [99.0, 96.5, 0.0], [100.0, 99.5, 0.0]
    with_long = du.goal_verdict(cfg, run, short, curve, 2.0, DURATIONS, long)
    assert with_long.startswith(text)
    assert with_long.endswith("The same learner with T = 1 s (same episodes, seeds and streams) ends "
                              "3.0, 4.5 points below its own DP policy with T = 1 s at L = 0.1 / 0.2 m; "
                              "choosing T moves the FQL mean by +2.0, +6.5 points where it moves the DP "
                              "policy by +0.0, +5.0 (L = 0.1 / 0.2 m).")
    reached = du.goal_verdict(cfg, run, short, curve, 3.0)
    assert "every size): reached.**" in reached and "learning curve" not in reached
    # a wrong number changes the text
    _, _, other, _, _ = small((1.0, 3.2))
    assert "is 3.2 points at L = 0.2 m" in du.goal_verdict(cfg, run, other, curve, 2.0)


def test_report_blocks_order_numbers_and_bad_tables():
    cfg, run, short, curve, gain = small()
    tables = {k: f"TABLE {k}" for k in du.REPORT_TABLES}
    plan = du.Plan(n_trials=11, check_trials=13, episodes_paper=10, episodes_improved=20,
                   episodes_random=30, tabular_episodes=40)
    cfg = cfg.replace(n_test_velocities=7)
    blocks = du.report_blocks(cfg, plan, run, short, curve, gain, tables, ["FIG a", "FIG b"])
    text = "\n\n".join(blocks)
    assert [b for b in blocks if b.startswith(("TABLE", "FIG"))] == [
        "TABLE closing", "TABLE gain", "TABLE check", "TABLE shortfall", "TABLE band", "FIG a", "FIG b"]
    assert "constant velocity (7 test velocities); random velocity v = 0.1" in text
    assert f"mean over {cfg.n_seeds} seeds." in text and "candidates {0.6, 0.8, 1, 1.2, 1.4} s)" in text
    assert "FQL paper preset 10 episodes, improved 20, improved trained on the random process 30, " \
           "tabular Q 40 " in text
    assert "from 99.0 -> 100.0 / 93.8 -> 99.5 % (predicted; the last columns: the policies on the 11 " \
           "trials)" in text
    assert "against 13 fresh trials" in text and "not reached.**" in text
    with pytest.raises(ValueError, match=r"tables=\['band'\] is invalid: allowed a mapping with the keys"):
        du.report_blocks(cfg, plan, run, short, curve, gain, {"band": ""}, [])


def test_the_committed_section_is_rebuilt_from_the_committed_tables():
    """results/README.md's section of notebook 12, byte for byte, from results/tables and the
    notebook's default parameters. The text gives the DP optima to 0.1 point and
    ``12_dp_gain.csv`` holds them to 0.01 (93.7487 is 93.75 there, 93.7 in the text), so the
    two optima the text quotes are solved again (seconds) and checked against that table."""
    paths = Paths()
    report = paths.report.read_text(encoding="utf-8")
    if f"## {du.REPORT_TITLE}" not in report:
        pytest.skip("no notebook 12 section in the committed report")
    cfg = experiment_config(False)
    plan = du.plan()  # the notebook's default parameters
    runs = du.fql_runs(cfg, plan)
    read = {k: pd.read_csv(paths.table(f"12_{k}")) for k in
            ("closing", "dp_gain", "dp_check", "shortfall", "band", "learning_curve", "long")}
    dps = du.solve_dps(cfg, plan.dp_grid, {du.ONE_SECOND: (1.0,), du.CANDIDATES: DURATIONS}, 0.1, 0.1)
    gain = read["dp_gain"].copy()
    for name, col in ((du.ONE_SECOND, FIXED_DP), (du.CANDIDATES, CHOSEN_DP)):
        solved = [100 * dps[(name, float(s))].success_probability for s in gain["L_obs (m)"]]
        assert [f"{x:.2f}" for x in solved] == [f"{x:.2f}" for x in gain[col]], col
        gain[col] = solved
    tables = {"closing": table(read["closing"], 1), "gain": table(read["dp_gain"], 2),
              "check": table(read["dp_check"], 3), "shortfall": table(read["shortfall"], 2),
              "band": table(read["band"], 2)}
    text = section(du.REPORT_TITLE, *du.report_blocks(
        cfg, plan, runs[du.goal_run(runs)], read["shortfall"], read["learning_curve"], gain, tables,
        [figure(n, c) for n, c in du.FIGURES], read["long"]))
    assert "\n\n" + with_notebook_link(text.strip("\n"), "12_step_duration") + "\n\n## " in report
