"""The search over the readings (fql.studies.design, space, search and threshold): the stage-1
half fraction and its resolution, the effect model recovering known effects and refusing an
aliased order, the space's points and their configuration changes, the seeded TPE study's
determinism, its stopping rule and repeats, and the threshold fit and signature on hand-made
sweeps."""

from __future__ import annotations

import numpy as np
import pytest

from fql.studies import design, search, space, threshold


# ---- design ------------------------------------------------------------------------------
def test_the_stage_1_design_is_a_resolution_xii_half_fraction_holding_the_preset():
    x = design.fraction(space.LETTERS, space.GENERATORS)
    assert x.shape == (2048, 12) and len({tuple(r) for r in x}) == 2048
    assert (x[0] == -1).all() and (x.sum(axis=0) == 0).all()
    assert design.defining_words(space.GENERATORS) == ["".join(sorted(space.LETTERS))]
    assert design.resolution(space.GENERATORS) == 12 and design.roman(12) == "XII"
    assert design.clear_order(space.GENERATORS, 12) == 5
    assert (design.term_column(x, space.LETTERS, space.LETTERS) == 1).all()


def test_a_full_factorial_has_every_combination_and_no_word():
    x = design.full_factorial(5)
    assert x.shape == (32, 5) and len({tuple(r) for r in x}) == 32
    assert design.defining_words({}) == [] and design.resolution({}, 5) == 6


def test_the_effect_model_recovers_known_effects_and_predicts_unrun_combinations():
    letters = "ABCDEF"
    gens = {"F": "ABCDE"}  # resolution VI: terms up to order 2 clear
    x = design.fraction(letters, gens)
    truth = {"": 10.0, "A": 2.0, "C": -1.5, "AB": 0.75, "DE": -0.5}

    def y_of(rows):
        return design.predict(truth, rows, letters)

    coef = design.fit_effects(x, y_of(x), letters, 2)
    for t, b in coef.items():
        assert b == pytest.approx(truth.get(t, 0.0), abs=1e-12)
    every = design.full_factorial(6)  # the unrun half too
    np.testing.assert_allclose(design.predict(coef, every, letters), y_of(every))
    with pytest.raises(ValueError, match="aliased"):
        design.fit_effects(x, y_of(x), letters, 3)  # ABC = DEF in this half fraction


def test_bad_generators_are_refused():
    with pytest.raises(ValueError, match="generators"):
        design.fraction("ABC", {"C": "CA"})
    with pytest.raises(ValueError, match="letters"):
        design.fraction("ABC", {"D": "AB"})


# ---- space -------------------------------------------------------------------------------
def test_rows_become_points_and_points_become_configuration_changes():
    x = design.fraction(space.LETTERS, space.GENERATORS)
    p0 = space.row_params(x[0])
    assert space.params_to_changes(p0) == {}
    p = space.row_params(-x[0])
    ch = space.params_to_changes(p)
    assert ch == {c.field: c.levels[1] for c in space.TWO_LEVEL}
    q = dict(p0, **{"d_range:high": 2.0, "v_range:high": 0.5, "reward_point": "body"})
    assert space.params_to_changes(q) == {"d_range": (0.0, 2.0), "v_range": (0.0, 0.5),
                                          "reward_point": "body"}
    assert space.params_to_changes(dict(p0, **{"v_range:low": 0.031})) == {"v_range": (0.03, 0.4)}
    with pytest.raises(ValueError, match="params"):
        space.params_to_changes({"no_such": 1})
    with pytest.raises(ValueError, match="reward_point"):
        space.params_to_changes({"reward_point": "knee"})


def test_every_choice_has_the_paper_words_a_reading_and_a_section():
    for c in (*space.TWO_LEVEL, *space.TEST_CHOICES, *space.CONTINUOUS, *space.CATEGORICAL):
        assert c.words and c.reading and c.section.startswith("§7")
    assert len(space.LETTERS) == len(set(space.LETTERS)) == 12
    assert {c.name for c in space.SEARCHED} >= {"reward_point", "d_range:high", "v_range:high"}


# ---- search ------------------------------------------------------------------------------
SPACE = (space.Choice("a", "categorical", ("x", "y", "z"), "training", "w", "r", "§7"),
         space.Choice("b", "continuous", (0.0,), "training", "w", "r", "§7", bounds=(0.0, 1.0),
                      step=0.05))


def toy(params):
    v = -abs(params["b"] - 0.7) - (0.0 if params["a"] == "z" else 0.5)
    return v, {"note": params["a"]}


def run_toy(seed, n=25, patience=100):
    study = search.make_study(seed, n_startup=5)
    search.tell_prior(study, [({"a": "x", "b": 0.0}, toy({"a": "x", "b": 0.0})[0])], SPACE)
    return search.run_search(study, toy, n, patience, 0.0, enqueue=[{"a": "y", "b": 0.5}],
                             space=SPACE)


def test_the_seeded_study_is_deterministic_and_improves_on_a_toy_objective():
    a, b = run_toy(3), run_toy(3)
    assert a.equals(b)
    assert a.loc[0, "a"] == "y" and a.loc[0, "b"] == 0.5  # the enqueued point first
    assert a["value"].max() > -0.2  # found the neighbourhood of (z, 0.7)
    assert (a["best"].diff().fillna(0) >= 0).all()
    assert not run_toy(4).equals(a)


def test_repeats_are_told_without_evaluating_and_patience_stops_the_stage():
    calls = []

    def flat(params):
        calls.append(params)
        return 1.0, {}

    study = search.make_study(0, n_startup=2)
    out = search.run_search(study, flat, 50, 5, 0.01, space=SPACE[:1])
    assert len(out) == 6  # the first sets the best, five more without gain stop it
    assert len(calls) == out["evaluated"].sum() <= 3  # only three distinct points exist
    assert (out.loc[~out["evaluated"], "value"] == 1.0).all()


# ---- threshold ---------------------------------------------------------------------------
def test_step_fit_on_a_clean_step_a_noisy_one_and_the_ends():
    v = np.linspace(0.0, 0.4, 401)
    clean = v < 0.125
    noisy = clean.copy()
    noisy[[10, 20, 300]] = ~noisy[[10, 20, 300]]
    vs, ag = threshold.step_fit(np.stack([clean, noisy, np.ones(401, bool), np.zeros(401, bool)]), v)
    assert vs[0] == pytest.approx(0.1245) and ag[0] == 1.0
    assert vs[1] == pytest.approx(0.1245) and ag[1] == pytest.approx(398 / 401)
    assert vs[2] == 0.4 and ag[2] == 1.0 and vs[3] == 0.0 and ag[3] == 1.0
    with pytest.raises(ValueError, match="increasing"):
        threshold.step_fit(clean, v[::-1])


def test_the_paper_implies_thresholds_and_the_signature_needs_all_three_properties():
    imp = threshold.implied_thresholds({0.1: 65.6, 0.2: 31.3, 0.3: 21.7, 0.4: 4.8})
    assert imp[0.2] == pytest.approx(0.1252) and imp[0.1] > imp[0.2] > imp[0.3] > imp[0.4]
    ag = {s: 0.99 for s in imp}
    assert threshold.signature(imp, ag)["shown"]
    assert not threshold.signature(imp, {**ag, 0.3: 0.8})["shown"]
    assert not threshold.signature({**imp, 0.4: 0.4}, ag)["inside"]
    rising = {0.1: 0.1, 0.2: 0.2, 0.3: 0.25, 0.4: 0.3}
    s = threshold.signature(rising, ag)
    assert s["clean"] and s["inside"] and not s["falling"] and not s["shown"]


def test_every_mechanism_is_one_named_change_in_a_known_group():
    groups = {"observation", "reward band", "step bounds", "training distribution",
              "exploration at test"}
    assert {m.group for m in threshold.MECHANISMS} == groups
    assert len({m.name for m in threshold.MECHANISMS}) == len(threshold.MECHANISMS)
    assert all(m.changes and m.why for m in threshold.MECHANISMS)
