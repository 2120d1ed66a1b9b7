"""The reading search of notebook 13 (fql.studies.readings): the design's resolution and
orthogonality, the distance arithmetic on hand-made numbers, effects of a synthetic response
with known effects, the choice of confirmed readings, the shape of Tables 2 and 3, the verdict
text on both branches, and a small screen end to end."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pandas as pd
import pytest

import fql.studies.readings as rd
from fql.model.config import FQLConfig
from fql.storage.paths import NOTEBOOKS, Paths
from fql.studies import paper as pp


# ---- design ------------------------------------------------------------------------------
def test_the_design_is_a_2_12_4_fraction_of_resolution_vi_with_the_preset_in_it():
    x = rd.design()
    assert x.shape == (256, 12)
    assert set(np.unique(x)) == {-1, 1}
    assert len({tuple(r) for r in x}) == 256  # distinct runs
    assert (x[0] == -1).all()  # run 0 is today's preset
    assert (x.sum(axis=0) == 0).all()  # every factor balanced
    words = rd.defining_words()
    assert len(words) == 2 ** len(rd.GENERATORS) - 1
    assert rd.resolution() == min(map(len, words)) == 6 >= 5
    assert rd.roman(rd.resolution()) == "VI" and rd.roman(5) == "V" and rd.roman(4) == "IV"
    # every word of the defining relation is +1 on every run (the runs satisfy it): I = +word
    for w in words:
        assert (rd.term_column(x, w) == 1).all(), w


def test_main_effects_and_two_factor_interactions_are_orthogonal():
    x = rd.design()
    cols = [np.ones(len(x))] + [rd.term_column(x, t) for t in rd.terms()]
    assert len(cols) == 1 + 12 + 66
    m = np.column_stack(cols)
    np.testing.assert_array_equal(m.T @ m, len(x) * np.eye(m.shape[1]))


def test_a_resolution_iv_design_fails_the_orthogonality_check():
    gens = {"I": "ABC", "J": "ABD", "K": "ACD", "L": "BCD"}  # words of 4 letters
    assert rd.resolution(gens) < 5
    x = rd.design(gens)
    m = np.column_stack([rd.term_column(x, t) for t in rd.terms()])
    assert not np.array_equal(m.T @ m, len(x) * np.eye(m.shape[1]))


def test_readings_follow_the_design_rows():
    x = rd.design()
    base = FQLConfig(episodes=10, n_seeds=1)
    vs = rd.reading_variants(x, base)
    assert [v.name for v in vs[:3]] == ["R000", "R001", "R002"]
    assert vs[0].changes == {} and vs[0].label == "preset"
    for v, row in zip(vs, x, strict=True):
        on = {f.field for f, s in zip(rd.FACTORS, row, strict=True) if s > 0}
        assert set(v.changes) == on
        assert all(v.changes[f.field] == f.values[1] for f in rd.FACTORS if f.field in on)
        v.apply(base)  # every reading is a valid configuration
    assert rd.unavailable(base) == []


def test_an_unknown_field_is_an_unavailable_factor_held_at_the_preset():
    ghost = rd.Factor("A", "no_such_field", ("a", "b"), ("one", "two"), "§7")
    base = FQLConfig(episodes=10)
    assert not ghost.available(base)
    factors = (ghost, *rd.FACTORS[1:])
    vs = rd.reading_variants(rd.design(), base, factors)
    assert all("no_such_field" not in v.changes for v in vs)
    assert rd.unavailable(base, factors) == [ghost]
    text = rd.plan_changes(base, factors)
    assert len(text) == 1 and "no_such_field" in text[0] and "not available" in text[0]
    assert rd.plan_changes(base) == list(rd.PLAN_CHANGES)


# ---- distance ----------------------------------------------------------------------------
def _seeds(reading: str, values: dict[str, list[float]]) -> pd.DataFrame:
    n = len(next(iter(values.values())))
    return pd.DataFrame({"reading": reading, "seed": range(n), **values})


def test_rms_and_inside_on_hand_made_numbers():
    t = rd.TARGETS
    assert list(t) == list(rd.NUMBERS) and len(t) == 6
    assert t["table1_0.1"] == 65.6 and t["figure3_above_0.12"] == 0.0 and t["random"] == 85.0
    # every mean 2 points above the paper -> rms 2; a hand-made mix
    assert rd.rms_gap({n: v + 2 for n, v in t.items()}) == pytest.approx(2.0)
    means = dict(zip(t, (65.6 + 3, 31.3 - 4, 21.7, 4.8, 0.0 + 12, 85.0 - 1), strict=True))
    assert rd.rms_gap(means) == pytest.approx(np.sqrt((9 + 16 + 0 + 0 + 144 + 1) / 6))
    # five seeds per number: the 5-95 % range is 0.8 x0 + 0.2 x1 .. 0.2 x3 + 0.8 x4
    vals = {n: [v - 2, v - 1, v, v + 1, v + 2] for n, v in t.items()}
    vals["figure3_above_0.12"] = [0.0, 1.0, 2.0, 3.0, 4.0]  # 5 % bound 0.2 > 0: outside
    vals["random"] = [80.0, 81.0, 82.0, 83.0, 85.0]  # 95 % bound 84.6 < 85: outside
    s = rd.summarize_readings(_seeds("R", vals)).iloc[0]
    assert s["n"] == 5
    assert s["figure3_above_0.12 low"] == pytest.approx(0.2)
    assert s["random high"] == pytest.approx(84.6)
    assert s["table1_0.1 low"] == pytest.approx(65.6 - 1.8)
    assert [bool(s[f"{n} inside"]) for n in rd.NUMBERS] == [True] * 4 + [False, False]
    assert s["inside"] == 4
    assert s["rms"] == pytest.approx(np.sqrt((2.0 ** 2 + 2.8 ** 2) / 6))  # 2 - 0 and 82.2 - 85
    # ends count as inside
    edge = {n: [v, v, v + 5] for n, v in t.items()}
    assert rd.summarize_readings(_seeds("E", edge)).iloc[0]["inside"] == 6
    assert rd.seed_range([1.0, 2.0, 3.0], (0.0, 100.0)) == (1.0, 3.0)


# ---- effects -----------------------------------------------------------------------------
def test_effects_recover_a_synthetic_response_exactly():
    x = rd.design()
    col = {c: x[:, i] for i, c in enumerate(rd.LETTERS)}
    y = 3 + 2.0 * col["A"] - 1.5 * col["C"] + 0.7 * col["A"] * col["B"] - 0.4 * col["K"] * col["L"]
    eff = rd.effects(x, pd.DataFrame({"y": y}), ["y"]).set_index("term")["effect"]
    expected = {t: 0.0 for t in rd.terms()}
    expected.update({"A": 4.0, "C": -3.0, "AB": 1.4, "KL": -0.8})  # twice the coefficients
    for t, e in expected.items():
        assert eff[t] == pytest.approx(e, abs=1e-12), t
    top = rd.largest_interactions(rd.effects(x, pd.DataFrame({"rms": y}), ["rms"]), "rms", 2)
    assert list(top["term"]) == ["AB", "KL"]


def test_effects_text_names_the_largest_effects_on_rms():
    x = rd.design()
    col = {c: x[:, i] for i, c in enumerate(rd.LETTERS)}
    y = 10 - 2.0 * col["K"] + 1.0 * col["A"] + 0.5 * col["D"] + 0.25 * col["L"] \
        + 0.75 * col["A"] * col["K"] - 0.3 * col["B"] * col["C"] + 0.1 * col["E"] * col["F"]
    text = rd.effects_text(rd.effects(x, pd.DataFrame({"rms": y}), ["rms"]))
    assert "Largest main effects: K (`train_velocity = \"step\"`) -4.0; A (`v_obs_mode = \"gap\"`) " \
        "+2.0; D (`eps_reading = \"explore\"`) +1.0." in text
    assert "interactions: A x K +1.5; B x C -0.6; E x F +0.2 (" in text
    assert "L (" not in text


def test_effects_of_unavailable_factors_are_blank_and_shapes_are_checked():
    x = rd.design()
    y = pd.DataFrame({"y": x[:, 0].astype(float)})
    eff = rd.effects(x, y, ["y"], available=rd.LETTERS.replace("B", "")).set_index("term")
    assert np.isnan(eff.loc["B", "effect"]) and np.isnan(eff.loc["AB", "effect"])
    assert eff.loc["A", "effect"] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="x has shape"):
        rd.effects(x[:10], y, ["y"])


# ---- confirmation ------------------------------------------------------------------------
def test_pick_confirmed_takes_the_best_distinct_readings_and_adds_the_preset():
    base = FQLConfig(episodes=10)
    vs = [rd.Variant("R000", "preset", {}), rd.Variant("R001", "D", {"eps_reading": "explore"}),
          rd.Variant("R002", "D'", {"eps_reading": "explore"}),  # the same configuration
          rd.Variant("R003", "E", {"terminal_bootstrap": True}),
          rd.Variant("R004", "J", {"q_init": 2.0})]
    table = pd.DataFrame({"reading": ["R001", "R002", "R003", "R000", "R004"]})
    assert [v.name for v in rd.pick_confirmed(table, vs, base, 2)] == ["R001", "R003", "R000"]
    assert [v.name for v in rd.pick_confirmed(table, vs, base, 3)] == ["R001", "R003", "R000"]
    assert [v.name for v in rd.pick_confirmed(table, vs, base, 4)] == ["R001", "R003", "R000", "R004"]


def test_the_papers_own_sequences_have_the_shape():
    assert rd.has_paper_shape(pp.TABLE2_STEPS, True)
    assert rd.has_paper_shape(pp.TABLE3_STEPS, True)
    assert not rd.has_paper_shape(pp.TABLE2_STEPS, False)  # a crash is not the shape
    assert not rd.has_paper_shape([0.5, 0.3, 0.4, 0.5], True)  # 0.4 follows a shorter step
    assert not rd.has_paper_shape([0.5, 0.4, 0.3, 0.44], True)  # last step too short
    assert not rd.has_paper_shape([0.3, 0.5], True)  # too few steps


# ---- verdict -----------------------------------------------------------------------------
def _confirmed(rows: list[tuple[str, float, list[float]]]) -> pd.DataFrame:
    """Confirmation rows: (reading, offset of every mean from the paper, seed spread)."""
    frames = []
    for name, offset, spread in rows:
        frames.append(_seeds(name, {n: [v + offset + s for s in spread] for n, v in rd.TARGETS.items()}))
    summary = rd.summarize_readings(pd.concat(frames, ignore_index=True))
    extra = pd.DataFrame({"reading": summary["reading"], "threshold": 0.3, "table2_shape": 10.0,
                          "table3_shape": 20.0})
    chosen = [rd.Variant(r, "preset" if r == "R000" else "D", {} if r == "R000" else
                         {"eps_reading": "explore"}) for r in summary["reading"]]
    screening = pd.DataFrame({"reading": summary["reading"], "rank": range(1, len(summary) + 1),
                              "rms": summary["rms"], "inside": summary["inside"]})
    return rd.confirmation_table(summary, extra, chosen, screening), screening


def _ranges(lowest: float, inside: int) -> pd.DataFrame:
    return pd.DataFrame([{"number": n, "what": rd.NUMBER_LABELS[n], "paper": t,
                          "lowest mean": t + lowest, "highest mean": t + lowest + 10,
                          "lowest 5%": t + lowest - 1, "highest 95%": t + lowest + 11,
                          "readings inside": inside, "readings": 256} for n, t in rd.TARGETS.items()])


def test_verdict_names_a_reading_that_holds_every_number():
    confirmed, screening = _confirmed([("R007", 0.5, [-3, 0, 3]), ("R000", 20.0, [-1, 0, 1])])
    text = rd.verdict(confirmed, _ranges(-5, 3), screening)
    assert text.startswith("**A reading reproduces the paper.**")
    assert "**R007**" in text and "eps_reading=explore" in text
    assert "rms 0.5 points" in text
    assert "Today's preset, confirmed the same way: rms 20.0 points, 0 of 6 inside." in text
    assert "at least one of the 256 screened readings" in text
    assert "random velocity, L = 0.1 m: 3 of 256. Screened readings holding all 6 at once: 1." in text


def test_verdict_names_the_closest_reading_and_the_numbers_out_of_reach():
    confirmed, screening = _confirmed([("R000", 12.0, [-1, 0, 1]), ("R009", 4.0, [-1, 0, 1])])
    ranges = _ranges(-5, 4)
    ranges.loc[4, ["readings inside", "lowest mean", "highest mean"]] = [0, 3.2, 81.4]
    text = rd.verdict(confirmed, ranges, screening)
    assert text.startswith("**No confirmed reading reproduces the paper.**")
    assert "**R009**" in text and "rms 4.0 points, 0 of 6" in text
    assert "random velocity, L = 0.1 m: 89.0 [88.1, 89.9] against 85" in text
    assert "no screened reading reaches" in text
    assert "Figure 3: success above 0.12 m/s, L = 0.2 m (0; screened means from 3.2 to 81.4" in text
    assert text.count("Table 1, L = 0.1 m (") == 0  # reachable numbers are not listed as unreachable
    assert "Table 1, L = 0.1 m: 4 of 256" in text and "L = 0.2 m: 0 of 256" not in text


def test_confirmation_shown_marks_the_numbers_inside():
    confirmed, _ = _confirmed([("R007", 0.0, [-3, 0, 3]), ("R000", 20.0, [-1, 0, 1])])
    shown = rd.confirmation_shown(confirmed)
    assert shown.iloc[0]["reading"] == "paper"
    assert shown.iloc[1][rd.NUMBER_LABELS["random"]] == "85.0 [82.3, 87.7]*"
    assert shown.iloc[2][rd.NUMBER_LABELS["random"]] == "105.0 [104.1, 105.9]"
    assert shown.iloc[1]["inside"] == "6 of 6"


# ---- plan text and the notebook ----------------------------------------------------------
def test_plan_blocks_state_the_plan_with_the_runs_parameters():
    base = FQLConfig(n_seeds=5)
    blocks = rd.plan_blocks(base, 5, 30, 1, 4, 1000)
    text = "\n".join(blocks)
    for word in ("**Target.**", "**Distance.**", "**Space.**", "**Design.**", "**Budget.**",
                 "I = ABCDE", "resolution VI", "5 seeds per size", "30 fresh seeds under root seed 1",
                 "5,120 screening agents", "600 confirmation agents"):
        assert word in text, word
    table = rd.factor_table(base)
    assert list(table["field"]) == [f.field for f in rd.FACTORS]


def test_the_notebook_states_the_plan_before_any_code_runs():
    nb = json.loads((NOTEBOOKS / "13_which_reading.ipynb").read_text(encoding="utf-8"))
    first_code = next(i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code")
    plan = "\n".join("".join(c["source"]) for c in nb["cells"][:first_code] if c["cell_type"] == "markdown")
    for f in rd.FACTORS:
        assert f"`{f.field}`" in plan, f.field
    for g, w in rd.GENERATORS.items():
        assert f"{g} = {w}" in plan
    for word in ("Target", "Distance", "Space", "Design", "Budget", "root seed (1)", "5-95 %",
                 "added after the screening was seen"):
        assert word in plan, word


# ---- end to end, small -------------------------------------------------------------------
def test_a_small_screen_and_confirmation_end_to_end(tmp_path, monkeypatch):
    import concurrent.futures as cf
    import multiprocessing

    base = FQLConfig(episodes=60, n_seeds=2, n_test_velocities=40)
    x = rd.design()[[0, 1, 2, 200]]
    vs = rd.reading_variants(x, base)
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else None
    pool = cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context(method))
    monkeypatch.setattr(rd, "default_executor", lambda: pool)  # a pool this test shuts down
    try:
        seeds = rd.screen(vs, base, 20, progress=False)
    finally:
        pool.shutdown()
    assert list(seeds.columns) == ["reading", "seed", *rd.NUMBERS]
    assert len(seeds) == 4 * 2
    again = rd._screen_chunk([v.apply(base) for v in vs], [v.name for v in vs], 20)
    pd.testing.assert_frame_equal(seeds, pd.concat(again, ignore_index=True))  # executor-free
    # through the model store: trained and stored once, then loaded, the same table
    store_paths = Paths(tmp_path / "store").make()
    monkeypatch.setattr(rd, "default_executor", lambda: None)
    stored = rd.screen(vs, base, 20, progress=False, paths=store_paths)
    assert len(list(store_paths.models.glob("fql-*.npz"))) == len(vs)

    def refuse(*args, **kwargs):
        raise AssertionError("trained again")

    monkeypatch.setattr("fql.storage.store.train_agents", refuse)
    loaded = rd.screen(vs, base, 20, progress=False, paths=store_paths)
    pd.testing.assert_frame_equal(stored, seeds)
    pd.testing.assert_frame_equal(loaded, seeds)
    monkeypatch.undo()
    summary = rd.summarize_readings(seeds)
    table = rd.screening_table(summary, vs, x)
    assert list(table["rank"]) == [1, 2, 3, 4]
    assert table["rms"].is_monotonic_increasing
    chosen = rd.pick_confirmed(table, vs, base.replace(seed=1), 2)
    assert "R000" in [v.name for v in chosen]
    cs, extra = rd.confirm(chosen, base.replace(seed=1), Paths(tmp_path).make(), 20)
    assert set(extra.columns) == {"reading", "threshold", "table2_shape", "table3_shape"}
    shares = extra[["table2_shape", "table3_shape"]].to_numpy()
    assert ((shares >= 0) & (shares <= 100)).all()
    confirmed = rd.confirmation_table(rd.summarize_readings(cs), extra, chosen, table)
    assert rd.verdict(confirmed, rd.number_ranges(summary), table).startswith("**")
    for n, c in itertools.product(rd.NUMBERS, [seeds, cs]):
        assert ((c[n] >= 0) & (c[n] <= 100)).all()


def test_the_committed_section_is_rebuilt_from_the_committed_tables():
    """results/README.md's section of notebook 13, byte for byte, from results/tables and the
    notebook's default parameters."""
    from fql.pipeline.report import figure, section, with_notebook_link
    from fql.storage.files import markdown_table
    from fql.storage.store import experiment_config

    paths = Paths()
    report = paths.report.read_text(encoding="utf-8")
    if f"## {rd.REPORT_TITLE}" not in report:
        pytest.skip("no notebook 13 section in the committed report")
    cfg = experiment_config(False)
    screen_cfg = cfg.replace(n_seeds=5)
    read = {k: pd.read_csv(paths.table(f"13_{k}")) for k in ("screening", "ranges", "confirmation")}
    shown = pd.read_csv(paths.table("13_confirmation_shown"), dtype=str, keep_default_na=False)
    top = read["screening"].head(10)[["rank", "reading", "second readings", *rd.NUMBERS, "rms", "inside"]]
    text = section(rd.REPORT_TITLE, *rd.report_blocks(
        rd.plan_blocks(screen_cfg, 5, 30, 1, 4, 1000), markdown_table(rd.factor_table(screen_cfg)),
        rd.plan_changes(screen_cfg),
        markdown_table(top.rename(columns=rd.NUMBER_LABELS).round(2), "%.1f"),
        markdown_table(read["ranges"].drop(columns=["number"]).round(1), "%.1f"),
        markdown_table(shown), rd.verdict(read["confirmation"], read["ranges"], read["screening"]),
        rd.effects_text(pd.read_csv(paths.table("13_effects"))), figure("13_effects", rd.FIGURE_CAPTION),
        ["13_factors", "13_screening", "13_screening_seeds", "13_ranges", "13_effects",
         "13_confirmation", "13_confirmation_shown", "13_confirmation_seeds"]))
    assert with_notebook_link(text.strip("\n"), "13_which_reading") in report


@pytest.mark.parametrize("run", [0, 143, 255])
def test_the_shapes_traced_episode_is_the_tested_episode(run):
    """The shapes are measured on traced episodes (fql.model.protocols.trace_episode); under
    every reading they end as the compiled test runs of the same agent end."""
    from fql.model.env import OUTCOMES
    from fql.model.protocols import random_velocity_trials, train_agents
    from fql.studies import experiments as ex

    base = FQLConfig(episodes=300, n_seeds=3, n_test_velocities=50)
    cfg = rd.reading_variants(rd.design(), base)[run].apply(base)
    agents = train_agents(cfg, executor=None)
    const = ex.outcomes_at(agents, pp.TABLE2_SIZE, pp.TABLE2_V)
    rand = random_velocity_trials(agents.q[0], pp.TABLE3_SIZE, cfg, n_trials=5)
    for j, seed in enumerate(agents.seeds):
        t2 = ex.trace_constant(agents, pp.TABLE2_SIZE, int(seed), pp.TABLE2_V)
        assert t2["outcome"].iloc[-1] == const["outcome"].iloc[j]
        t3 = ex.trace_random(agents, pp.TABLE3_SIZE, int(seed), 2, 5)
        assert t3["outcome"].iloc[-1] == OUTCOMES[int(rand[j, 2])]
