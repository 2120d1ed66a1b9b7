"""The optional learner changes and the open choices (docs/model.md §7, §8.1): the batched
trainer equals the scalar reference under each of them, the paper preset is untouched, and the
variant registry works."""

import numpy as np
import pandas as pd
import pytest

import fql
from fql.model.config import PAPER, FQLConfig
from fql.model.env import SUCCESS, BatchStepOverEnv
from fql.model.policy import run_policy
from fql.model.reference import train_reference
from fql.model.train import train_batch
from fql.model.velocity import ConstantVelocity, NoisyVelocity
from fql.runtime.seeding import agent_generator
from fql.studies.variants import (
    FINAL_CONSTANT,
    FINAL_RANDOM,
    IMPROVEMENTS,
    NOT_KEPT,
    OPEN_CHOICES,
    ablation_configs,
    choice_configs,
    evaluate_variants,
    gaps_to_target,
    get,
    goal_verdict,
    improved_config,
    noise_robustness,
    not_kept_configs,
    paper_distance,
    registry,
    wide,
)

OPTIONS = [
    {"p_greedy_final": 1.0},
    {"p_eps": 0.5, "p_greedy_final": 0.9},
    {"beta_final": 0.01},
    {"trace_lambda": 0.7},
    {"trace_lambda": 0.5, "terminal_bootstrap": True},
    {"q_init": 1.0},
    {"train_noise": 0.1},
    {"train_noise": 0.1, "v_obs_mode": "current"},
    {"d_sets": 21, "v_sets": 9},
    {"d_sets": 21, "d_range": (0.0, 1.25)},
    {"eps_reading": "explore", "trace_lambda": 0.3, "p_greedy_final": 1.0},
]


@pytest.mark.parametrize("changes", OPTIONS, ids=[",".join(sorted(o)) for o in OPTIONS])
def test_batched_trainer_equals_reference_under_each_option(changes):
    cfg = FQLConfig(episodes=120, **changes)
    batched = train_batch(cfg, [0.2, 0.3], [0, 1]).q
    for i, (size, seed) in enumerate(((0.2, 0), (0.3, 1))):
        ref = train_reference(cfg, size, agent_generator(cfg.seed, size, seed))
        assert np.abs(ref).max() > 0.1
        np.testing.assert_allclose(batched[i], ref, rtol=0, atol=1e-11)


def test_each_option_changes_the_learnt_table():
    base = train_batch(FQLConfig(episodes=120), [0.2], [0]).q
    for changes in ({"p_greedy_final": 1.0}, {"beta_final": 0.01}, {"trace_lambda": 0.7},
                    {"q_init": 1.0}, {"train_noise": 0.1}):
        other = train_batch(FQLConfig(episodes=120, **changes), [0.2], [0]).q
        assert other.shape == base.shape
        assert not np.allclose(other, base), changes


def test_defaults_keep_the_paper_preset_and_its_model_key():
    cfg = FQLConfig()
    explicit = FQLConfig(p_greedy_final=None, beta_final=None, trace_lambda=0.0, q_init=0.0,
                         v_obs_mode="previous", train_noise=0.0)
    assert cfg == explicit == PAPER
    assert "trace_lambda" not in cfg.learner_dict()  # the preset's key is what it was
    assert cfg.learner_dict()["p_eps"] == 0.1
    assert FQLConfig(trace_lambda=0.5).learner_hash() != cfg.learner_hash()
    assert FQLConfig(trace_lambda=0.5).learner_dict()["trace_lambda"] == 0.5
    a = train_batch(FQLConfig(episodes=150), [0.1], [0]).q
    b = train_batch(explicit.replace(episodes=150), [0.1], [0]).q
    assert np.array_equal(a, b)


@pytest.mark.parametrize("field,value", [
    ("p_greedy_final", 1.5), ("p_greedy_final", -0.1), ("beta_final", 0.0), ("trace_lambda", 1.2),
    ("q_init", float("nan")), ("v_obs_mode", "next"), ("train_noise", -0.1), ("train_noise", 0.5),
])
def test_bad_option_values_are_rejected_by_name(field, value):
    with pytest.raises(ValueError, match=f"^{field}=.* is invalid: allowed "):
        FQLConfig(**{field: value})


def test_schedules_are_linear_over_the_episodes():
    cfg = FQLConfig(episodes=11, p_greedy_final=1.0, beta_final=0.05)
    assert cfg.p_greedy_at(0) == pytest.approx(0.1)
    assert cfg.p_greedy_at(5) == pytest.approx(0.55)
    assert cfg.p_greedy_at(10) == pytest.approx(1.0)
    assert cfg.p_greedy_at(50) == pytest.approx(1.0)
    assert cfg.beta_at(10) == pytest.approx(0.05)
    assert FQLConfig().p_greedy_at(7) == 0.1


def test_current_velocity_observation_sees_the_coming_step():
    u = np.array([[0.9, 0.0, 1.0, 0.25]])
    seen = {"previous": [], "current": []}
    for mode in seen:
        env = BatchStepOverEnv(1, 0.1, NoisyVelocity(0.1, 0.1), v_obs_mode=mode)
        env.reset_rows(np.array([0]), u[:, 0], u[:, 0])
        for k in range(1, 4):
            seen[mode].append(float(env.v_obs[0]))
            _, _, _, v = env.advance(np.array([0.1]), u[:, k])
            seen[mode].append(float(v[0]))
    prev, cur = np.array(seen["previous"]).reshape(3, 2), np.array(seen["current"]).reshape(3, 2)
    np.testing.assert_allclose(cur[:, 0], cur[:, 1])  # observed = velocity of the step
    np.testing.assert_allclose(prev[1:, 0], prev[:-1, 1])  # observed = velocity of the last step
    assert not np.allclose(prev[:, 0], prev[:, 1])


def test_current_velocity_is_identical_at_constant_velocity():
    a = train_batch(FQLConfig(episodes=150), [0.2], [3]).q
    b = train_batch(FQLConfig(episodes=150, v_obs_mode="current"), [0.2], [3]).q
    assert np.array_equal(a, b)
    cfg = FQLConfig(v_obs_mode="current")
    out, _ = run_policy(lambda rows, d, v: np.full(rows.size, 0.5), 3, 0.1,
                        ConstantVelocity(np.array([0.0, 0.1, 0.4])), cfg)
    out2, _ = run_policy(lambda rows, d, v: np.full(rows.size, 0.5), 3, 0.1,
                         ConstantVelocity(np.array([0.0, 0.1, 0.4])), PAPER)
    assert np.array_equal(out, out2)


def test_registry_and_ablation_are_cumulative():
    reg = registry()
    assert len(reg) == len(IMPROVEMENTS) + len(NOT_KEPT) + len(OPEN_CHOICES)
    with pytest.raises(ValueError, match="variant"):
        get("no-such-variant")
    base = fql.storage.store.experiment_config(quick=True)
    rows = ablation_configs(base)
    assert rows[0][2] == base and len(rows) == len(IMPROVEMENTS) + 1
    for (_, _, before), (name, _, after), v in zip(rows[:-1], rows[1:], IMPROVEMENTS, strict=True):
        assert after == v.apply(before) and after != before, name
    more = get("more_episodes")
    assert more.apply(base).episodes == base.episodes * more.episodes_factor
    assert improved_config(base, IMPROVEMENTS[1].name) == rows[2][2]
    with pytest.raises(ValueError, match="upto"):
        improved_config(base, "nope")
    names = [n for n, _, _ in rows]
    assert improved_config(base) == rows[names.index(FINAL_CONSTANT)][2]
    extra = not_kept_configs(base, "finer_v")
    assert extra[0][2] == rows[names.index("finer_v")][2]
    for (name, _, c), v in zip(extra[1:], NOT_KEPT, strict=True):
        assert c == v.apply(extra[0][2]) and name == v.name
    choices = choice_configs(base)
    assert choices[0][2] == base
    assert get("eps_explore").apply(base).p_greedy == pytest.approx(0.9)


def test_evaluate_variants_small_run(tmp_path):
    base = FQLConfig(episodes=40, n_seeds=2, n_test_velocities=20, obstacle_sizes=(0.1, 0.4))
    configs = [("paper", "paper", base), ("explore_schedule", "+ schedule",
                                          get("explore_schedule").apply(base))]
    paths = fql.storage.paths.Paths(tmp_path).make()
    res = evaluate_variants(configs, paths, n_trials=30)
    assert set(res["protocol"]) == {"0.1", "0.4", "random"}
    assert (res["n"] == 2).all() and res["mean"].between(0, 100).all()
    again = evaluate_variants(configs, paths, n_trials=30)  # loaded from disk: same numbers
    assert again.equals(res)
    w = wide(res)
    assert list(w.columns) == ["variant", "label", "0.1", "0.4", "random"]
    d = paper_distance(res)
    assert (d["rms gap to paper (pp)"] >= 0).all()
    g = gaps_to_target(res, {"0.1": 100.0, "random": 100.0})
    assert np.allclose(g["short by (pp)"], 100.0 - g["mean"])


def test_noise_robustness_rows_per_amplitude_and_planner():
    from fql.model.protocols import random_velocity_uniforms, train_agents
    from fql.planners.search import search_random

    cfg = FQLConfig(episodes=30, n_seeds=2, n_test_velocities=10, obstacle_sizes=(0.1,))
    q = train_agents(cfg).q[0]
    out = noise_robustness({"fql": (q, cfg)}, cfg, [0.0, 0.1], n_trials=25, dp_grid=(51, 5))
    assert list(out["planner"]) == ["fql", "A* search (constant-velocity prediction)",
                                    "DP policy (solved for each a)"] * 2
    assert list(out["amplitude"]) == [0.0] * 3 + [0.1] * 3
    assert list(out["n"]) == [2, 1, 1, 2, 1, 1]
    assert out["mean"].between(0, 100).all()
    u = random_velocity_uniforms(cfg, 25)
    a_star = 100.0 * float(np.mean(search_random(0.1, cfg, u, 0.1, 0.1) == SUCCESS))
    assert out["mean"].iloc[4] == pytest.approx(a_star)
    # at a = 0 the velocity is constant 0.1 m/s, where the A* prediction is exact and succeeds
    assert out["mean"].iloc[1] == 100.0


def _gaps(short_const: float, short_random: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows = [{"variant": FINAL_CONSTANT, "protocol": p, "mean": 90.0, "ci_low": 88.0, "ci_high": 92.0,
             "min": 80.0 + i} for i, p in enumerate(("0.1", "0.4"))]
    rows.append({"variant": FINAL_RANDOM, "protocol": "random", "mean": 95.0, "ci_low": 94.0,
                 "ci_high": 96.0, "min": 93.0})
    results = pd.DataFrame(rows)
    gaps = results.copy()
    gaps["target"] = [90.0 + short_const, 90.0, 95.0 + short_random]
    gaps["short by (pp)"] = gaps["target"] - gaps["mean"]
    return results, gaps


def test_goal_verdict_says_whether_each_goal_was_reached():
    labels = {FINAL_CONSTANT: "+ 5x episodes", FINAL_RANDOM: "+ noisy"}
    text = goal_verdict(*_gaps(0.5, 1.0), labels, 1000, 1.0, 2.0)
    paras = text.split("\n\n")
    assert len(paras) == 3
    assert paras[0].startswith("**Constant velocity: goal reached.**") and "'+ 5x episodes'" in paras[0]
    assert "0.50 points at L = 0.1 m" in paras[0]
    assert paras[1] == "The worst single seed of that row: 80.0% (L = 0.1 m), 81.0% (L = 0.4 m)."
    assert paras[2].startswith("**Random velocity: goal reached.**") and "1000 trials" in paras[2]
    text = goal_verdict(*_gaps(1.5, 3.0), labels, 1000, 1.0, 2.0)
    assert "goal not reached.** With every change" in text and "goal: 1)" in text
    assert "**Random velocity: goal not reached.**" in text and "goal 2)" in text
