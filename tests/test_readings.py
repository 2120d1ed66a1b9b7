"""The search over the readings of notebook 13 (fql.studies.readings and readings_report): the
plan and its budget, the notebook printing the plan before any result, the pilot's draw, the
effect model's unrun half on a synthetic additive response, the noise set, the verdict on both
branches, the shapes of Tables 2 and 3, and a small search end to end through the model store
(a rerun trains nothing)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd

import fql.studies.readings as rd
import fql.studies.readings_report as rr
from fql.model.config import FQLConfig
from fql.storage.paths import NOTEBOOKS, Paths
from fql.studies import design, joint, space
from fql.studies import paper as pp


# ---- the plan ----------------------------------------------------------------------------
def test_the_plan_states_every_stage_and_a_budget_within_twice_the_old_screening():
    base = FQLConfig()
    text = "\n".join(rr.plan_blocks(rd.Plan(), base))
    for word in ("**Question.**", "**Target.**", "**Criterion (the objective).**", "**Space.**",
                 "**Stage 1 (factorial).**", "**Stage 2 (model-based).**", "**Confirmation.**",
                 "**Verdict (rule fixed here).**", "**Threshold.**", "**Budget**",
                 "M = ABCDEFGHJKL", "resolution XII", "2048 runs", "100 trials", "30 trials in a row",
                 "30 fresh seeds", "root seed 1", "at least 0.05"):
        assert word in text, word
    b = rd.budget(rd.Plan(), base)
    assert b["stage 1"] == 1024 * 4 * 10_000 + 1024 * 10_000  # one agent for all sizes: one
    assert b["total"] == sum(v for k, v in b.items() if k != "total") <= 2 * 51.2e6
    assert rd.budget(rd.QUICK_PLAN, FQLConfig(episodes=1000))["total"] < b["total"] / 100


def test_the_notebook_prints_the_plan_before_any_result():
    nb = json.loads((NOTEBOOKS / "13_which_reading.ipynb").read_text(encoding="utf-8"))
    code = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    plan_at = next(i for i, c in enumerate(code) if "rr.plan_blocks(" in c)
    first_result = next(i for i, c in enumerate(code) if "rd.run_stage1(" in c)
    assert plan_at < first_result
    assert "display(Markdown" in code[plan_at]
    md = " ".join("".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown").split())
    assert "fixed before any result was seen" in md and "added after" in md


def test_the_quick_plan_is_a_valid_design():
    x = design.fraction(space.LETTERS, rd.QUICK_PLAN.generators)
    assert x.shape == (32, 12) and len({tuple(r) for r in x}) == 32
    assert design.resolution(rd.QUICK_PLAN.generators) == 3


# ---- the pieces on synthetic tables ------------------------------------------------------
def test_the_pilot_is_drawn_by_the_root_seed_not_by_results():
    _, points = rd.stage1_points(rd.Plan())
    a = rd.pilot_points(points, rd.Plan())
    assert len(a) == 32 and len({p for p, _ in a}) == 32
    assert a == rd.pilot_points(points, rd.Plan())
    assert [p for p, _ in a] == sorted(p for p, _ in a)  # design order
    assert a != rd.pilot_points(points, dataclasses.replace(rd.Plan(), root=1))


def _long(names, means, seeds, variant=0, one=False, spread=(-2.0, 0.0, 2.0)):
    rows = []
    for name, m in zip(names, means, strict=True):
        for k in range(seeds):
            rows.append({"reading": f"{name}/t{variant}", "point": name, "variant": variant,
                         "seed": k, "one_agent": one,
                         **{n: float(np.clip(m[j] + spread[k % len(spread)], 0, 100))
                            for j, n in enumerate(rd.NUMBERS)},
                         **{f"v_star_{s:g}": 0.2 for s in rd.SIZES},
                         **{f"agreement_{s:g}": 0.9 for s in rd.SIZES}})
    return pd.DataFrame(rows)


def _model(seeds):
    counts = {n: 1000 for n in rd.NUMBERS}
    return joint.fit_seed_model(seeds, rd.NUMBERS, counts)


def test_the_unrun_half_is_predicted_from_an_additive_response():
    plan = dataclasses.replace(rd.QUICK_PLAN, stage1_generators=tuple(space.GENERATORS.items()),
                               effect_order=1)
    x, points = rd.stage1_points(plan)
    effect = np.linspace(-3, 3, 12)
    means = [np.full(6, 40.0) + (row @ effect) for row in x]
    table = _long([p for p, _ in points], means, 1, spread=(0.0,))
    model = _model(_long(["a", "b", "c"], [np.full(6, 40.0)] * 3, 3))
    pred = rd.predicted_half(x, table, model, plan)
    full = design.full_factorial(12)
    assert len(pred) == 2048 and set(pred["row"]) == set(range(4096)) - {
        i for i, r in enumerate(full) if tuple(r) in {tuple(y) for y in x}}
    truth = np.clip(40.0 + full[pred["row"].to_numpy()] @ effect, 0, 100)
    np.testing.assert_allclose(pred[rd.NUMBERS[0]], truth, atol=1e-9)
    assert pred["log10 P"].is_monotonic_decreasing


def test_the_noise_set_holds_the_best_and_its_equals_not_the_far():
    t = np.array(list(rd.TARGETS.values()))
    far = t + 30.0
    far[4] = 60.0
    seeds = pd.concat([_long(["near1"], [t + 1.0], 3), _long(["near2"], [t + 1.5], 3),
                       _long(["far"], [far], 3)], ignore_index=True)
    model = _model(seeds)
    noise = rd.noise_set(model, seeds, dataclasses.replace(rd.QUICK_PLAN, n_boot=300))
    assert list(noise["reading"][:2]) == ["near1/t0", "near2/t0"] or list(
        noise["reading"][:2]) == ["near2/t0", "near1/t0"]
    by = noise.set_index("reading")
    assert by.loc["near1/t0", "within"] and by.loc["near2/t0", "within"]
    assert not by.loc["far/t0", "within"]
    assert rd.chosen_points(noise, dataclasses.replace(rd.QUICK_PLAN, confirm_cap=1)) in (
        ["near1"], ["near2"])


def _confirmed(offset):
    t = np.array(list(rd.TARGETS.values()))
    seeds = pd.concat([_long(["T000"], [t + offset], 30, spread=tuple(np.linspace(-3, 3, 7))),
                       _long(["preset"], [t + 25.0], 30, spread=tuple(np.linspace(-3, 3, 7)))],
                      ignore_index=True)
    model = _model(seeds)
    plan = dataclasses.replace(rd.QUICK_PLAN, n_boot=200)
    sc = rd.scores(model, seeds)
    boot = rd.noise_set(model, seeds, plan).drop(columns=["within", "share"])
    conf = sc.merge(boot, on=["reading", "log10 P"]).merge(rd.empirical(model, seeds),
                                                           on="reading")
    conf = conf.sort_values("log10 P", ascending=False).reset_index(drop=True)
    reached = rd.reached_numbers(model, [seeds])
    return conf, rd.prediction_intervals(model, seeds), reached, plan


def test_the_verdict_names_a_reading_that_reproduces_the_paper():
    conf, iv, reached, plan = _confirmed(0.3)
    text = rr.verdict(conf, iv, reached, {"T000": "q_init=2", "preset": "preset"}, plan)
    assert text.startswith("**A reading reproduces the paper.**")
    assert "**T000/t0** (q_init=2;" in text and "The preset (greedy test)" in text


def test_the_verdict_names_the_closest_reading_and_the_numbers_out_of_reach():
    conf, iv, reached, plan = _confirmed(12.0)
    text = rr.verdict(conf, iv, reached, {"T000": "q_init=2", "preset": "preset"}, plan)
    assert text.startswith("**No reading of the family reproduces the paper.**")
    assert "Outside them:" in text and "Closest by the Table-1-only distance: T000/t0" in text


def test_the_papers_own_sequences_have_the_shape():
    assert rd.has_paper_shape(pp.TABLE2_STEPS, True)
    assert rd.has_paper_shape(pp.TABLE3_STEPS, True)
    assert not rd.has_paper_shape(pp.TABLE2_STEPS, False)
    assert not rd.has_paper_shape([0.5, 0.3, 0.4, 0.5], True)
    assert not rd.has_paper_shape([0.3, 0.5], True)


# ---- end to end, small -------------------------------------------------------------------
def test_a_small_search_end_to_end_through_the_model_store(tmp_path, monkeypatch):
    base = FQLConfig(episodes=60, n_seeds=2, n_test_velocities=40)
    plan = dataclasses.replace(rd.QUICK_PLAN, pilot_runs=4, trials=3, patience=2, n_boot=50,
                               confirm_cap=1, confirm_seeds=3, threshold_seeds=1, n_trials=20)
    monkeypatch.setattr(rd, "default_executor", lambda: None)
    paths = Paths(tmp_path).make()
    x, points = rd.stage1_points(plan)
    s1 = rd.run_stage1(x, points, base, paths, plan)
    assert len(s1.runs) == 32 * len(space.TEST_VARIANTS)
    assert set(s1.runs.columns) >= {"reading", "point", "variant", "seed", *rd.NUMBERS}
    for n in rd.NUMBERS:
        assert ((s1.runs[n] >= 0) & (s1.runs[n] <= 100)).all()
    trials, stage2 = rd.run_stage2(s1.scores, s1.predicted, dict(points), s1.model, base, paths,
                                   plan)
    assert 1 <= len(trials) <= 3 and set(stage2["seed"]) == set(plan.stage2_seeds)
    c = rd.run_confirmation(s1.model, stage2, trials, base, paths, plan)
    assert "preset/t0" in set(c.confirmed["reading"])
    assert set(c.seeds["seed"]) == set(range(plan.confirm_seeds))
    n_files = len(list(paths.models.glob("fql-*.npz")))

    def refuse(*args, **kwargs):
        raise AssertionError("trained again")

    monkeypatch.setattr("fql.storage.store.train_agents", refuse)
    again = rd.run_stage1(x, points, base, paths, plan)
    pd.testing.assert_frame_equal(again.runs, s1.runs)
    assert len(list(paths.models.glob("fql-*.npz"))) == n_files
