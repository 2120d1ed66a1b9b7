"""The two-output FQL: today's learner with one 1 s duration, the plain reference draw for draw."""

from __future__ import annotations

import numpy as np
import pytest

from fql.model.config import FQLConfig
from fql.model.policy import evaluate_constant, greedy_table
from fql.model.protocols import random_velocity_trials, random_velocity_uniforms, test_velocities
from fql.model.timed_agent import (
    DurationSpec,
    TimedAgents,
    draws_per_step,
    greedy_tables,
    timed_constant,
    timed_random,
    train_timed,
)
from fql.model.timed_reference import train_timed_reference
from fql.model.train import train_batch
from fql.runtime.seeding import agent_generator

SIZES = np.array([0.1, 0.4, 0.2])
SEEDS = np.array([0, 1, 2])
CONFIGS = {
    "paper": FQLConfig(episodes=150),
    "improved": FQLConfig(episodes=150, p_greedy_final=1.0, d_sets=21, v_sets=7, p_eps=0.7),
    "noisy": FQLConfig(episodes=120, train_noise=0.1, train_v_low=0.1, train_v_high=0.1,
                       beta_final=0.05, terminal_bootstrap=True),
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
@pytest.mark.parametrize("reading", ["joint", "independent"])
def test_one_duration_of_one_second_is_todays_learner_bit_for_bit(name, reading):
    cfg = CONFIGS[name]
    old = train_batch(cfg, SIZES, SEEDS)
    q, steps, _ = train_timed(cfg, DurationSpec((1.0,), reading), SIZES, SEEDS)
    assert len(q) == 1 and np.array_equal(q[0], old.q)
    assert np.array_equal(steps, old.steps)


@pytest.mark.parametrize("name", sorted(CONFIGS))
@pytest.mark.parametrize("spec", [DurationSpec(), DurationSpec(reading="independent"),
                                  DurationSpec(band="step"),
                                  DurationSpec((0.6, 1.0, 1.4), "independent", "step")],
                         ids=lambda s: s.label())
def test_batched_two_output_learner_equals_the_plain_reference(name, spec):
    cfg = CONFIGS[name]
    q, _, _ = train_timed(cfg, spec, SIZES[:2], SEEDS[:2])
    for i in range(2):
        ref = train_timed_reference(cfg, spec.durations, spec.reading, spec.band, SIZES[i],
                                    agent_generator(cfg.seed, SIZES[i], SEEDS[i]))
        assert len(ref) == len(q)
        for a, b in zip(q, ref, strict=True):
            np.testing.assert_allclose(a[i], b, rtol=0, atol=1e-12)


def test_reference_equality_over_a_draw_buffer_refill():
    cfg = FQLConfig(episodes=120)  # more than 512 steps: the draw buffer is refilled
    spec = DurationSpec(reading="independent")
    q, steps, _ = train_timed(cfg, spec, np.array([0.3]), np.array([4]))
    assert steps[0] > 512
    ref = train_timed_reference(cfg, spec.durations, spec.reading, spec.band, 0.3,
                                agent_generator(cfg.seed, 0.3, 4))
    for a, b in zip(q, ref, strict=True):
        np.testing.assert_allclose(a[0], b, rtol=0, atol=1e-12)


def test_draw_counts():
    assert draws_per_step(4, DurationSpec((1.0,), "independent")) == 15
    assert draws_per_step(4, DurationSpec()) == 15
    assert draws_per_step(4, DurationSpec(reading="independent")) == 27


def test_greedy_evaluation_at_one_second_is_todays_evaluation():
    cfg = FQLConfig(episodes=200, n_test_velocities=120)
    sizes, seeds = np.array([0.1, 0.3]), np.arange(3)
    old = train_batch(cfg, np.repeat(sizes, 3), np.tile(seeds, 2))
    q = old.q.reshape(2, 3, *old.q.shape[1:])
    agents = TimedAgents((q,), sizes, seeds, cfg, DurationSpec((1.0,)), old.steps)
    v = test_velocities(cfg)
    tables = greedy_table(q, cfg).reshape(6, -1)
    expected = evaluate_constant(tables, np.repeat(sizes, 3), v, cfg).reshape(2, 3, -1)
    assert np.array_equal(timed_constant(agents, v), expected)
    u = random_velocity_uniforms(cfg, 200)
    assert np.array_equal(timed_random(agents, 1, u), random_velocity_trials(q[1], 0.3, cfg,
                                                                              n_trials=200))


def test_greedy_tables_of_both_readings():
    cfg = FQLConfig()
    spec = DurationSpec()
    q = np.zeros((1, cfg.n_rules, 25))
    q[0, 3, 2 * 5 + 4] = 1.0  # rule 3: pair (0.3 m, 1.4 s)
    s, t = greedy_tables((q,), cfg, spec)
    assert s[0, 3] == 0.3 and t[0, 3] == 1.4 and s[0, 0] == 0.1 and t[0, 0] == 0.6
    qs, qt = np.zeros((cfg.n_rules, 5)), np.zeros((cfg.n_rules, 5))
    qs[7, 4], qt[7, 1] = 1.0, 1.0
    s, t = greedy_tables((qs, qt), cfg, DurationSpec(reading="independent"))
    assert s[7] == 0.5 and t[7] == 0.8


def test_bad_learner_options_are_refused():
    with pytest.raises(ValueError, match="reading='both' is invalid"):
        DurationSpec(reading="both")
    with pytest.raises(ValueError, match="trace_lambda=0.5 is invalid"):
        train_timed(FQLConfig(episodes=2, trace_lambda=0.5), DurationSpec(), SIZES, SEEDS)
    with pytest.raises(ValueError, match="durations=.* is invalid"):
        DurationSpec((0.2, 1.0))
