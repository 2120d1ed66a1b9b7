"""The world with step durations: today's world at T = 1 s bit for bit, and hand-worked steps."""

from __future__ import annotations

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import (
    CRASH_LANDING,
    CRASH_STANCE,
    RUNNING,
    SUCCESS,
    BatchStepOverEnv,
    simulate_sequence,
    step_physics,
)
from fql.model.policy import run_episodes
from fql.model.timed import (
    BatchTimedEnv,
    check_duration_set,
    check_durations,
    run_timed_policy,
    simulate_timed_sequence,
    timed_physics,
)
from fql.model.velocity import ConstantVelocity, NoisyVelocity, UniformConstantVelocity


def test_one_second_steps_are_todays_physics_bit_for_bit():
    rng = np.random.default_rng(5)
    n = 20_000
    x_rob = rng.uniform(0, 2, n)
    x_obs = x_rob + rng.uniform(0, 1.2, n)
    s = rng.uniform(0.1, 0.5, n)
    v = rng.uniform(0, 0.4, n)
    size = rng.choice([0.1, 0.2, 0.3, 0.4], n)
    old = step_physics(x_rob, x_obs, s, v, size)
    for band in ("nominal", "step"):
        new = timed_physics(x_rob, x_obs, s, np.ones(n), v, size, band)
        for a, b in zip(old, new, strict=True):
            assert np.array_equal(a, b)


def test_the_batch_env_at_one_second_is_todays_env():
    rng = np.random.default_rng(2)
    n = 64
    sizes = rng.choice([0.1, 0.4], n)
    for process in (UniformConstantVelocity(), NoisyVelocity(0.1, 0.1)):
        old = BatchStepOverEnv(n, sizes, process)
        new = BatchTimedEnv(n, sizes, process)
        u = rng.random((2, n))
        old.reset_rows(np.arange(n), *u)
        new.reset_rows(np.arange(n), *u)
        for _ in range(8):
            s = rng.uniform(0.1, 0.5, n)
            u = rng.random(n)
            a = old.advance(s, u)
            b = new.advance(s, np.ones(n), u)
            for x, y in zip(a, b, strict=True):
                assert np.array_equal(x, y)
            assert np.array_equal(old.observation(), new.observation())


def test_run_timed_policy_at_one_second_is_run_episodes():
    cfg = PAPER
    u = np.random.default_rng(3).random((300, cfg.max_steps + 1))

    def decide(rows, d, v):
        return np.clip(0.35 * d - v, 0.1, 0.5)

    old, n_old = run_episodes(decide, 300, 0.2, NoisyVelocity(0.1, 0.1), cfg, u)
    new, n_new, time = run_timed_policy(lambda r, d, v: (decide(r, d, v), np.ones(r.size)), 300, 0.2,
                                        NoisyVelocity(0.1, 0.1), cfg, u)
    assert np.array_equal(old, new) and np.array_equal(n_old, n_new)
    assert np.array_equal(time, n_new.astype(float))


def test_a_long_step_clears_what_a_one_second_step_lands_on():
    # gap 0.5 m, L = 0.2 m, v = 0.2 m/s, a 0.5 m step: after 1 s the near side is at 0.3 m and
    # the far side at 0.5 m, the foot lands on the far edge (crash); after 1.4 s the obstacle
    # has moved 0.28 m, the far side is at 0.42 m and the foot lands beyond it
    x = np.zeros(3)
    out = timed_physics(x, np.full(3, 0.5), np.full(3, 0.5), np.array([0.6, 1.0, 1.4]),
                        np.full(3, 0.2), np.full(3, 0.2))
    assert out[3].tolist() == [CRASH_LANDING, CRASH_LANDING, SUCCESS]
    np.testing.assert_allclose(out[1], [0.38, 0.3, 0.22], atol=1e-15)
    assert out[2].tolist() == [-2.0, -2.0, 2.0]


def test_a_long_step_lets_the_obstacle_reach_the_stance_foot():
    # gap 0.25 m at 0.2 m/s: in 1.4 s the obstacle covers 0.28 m > 0.25 m (stance crash)
    out = timed_physics(np.zeros(2), np.full(2, 0.25), np.full(2, 0.5), np.array([1.0, 1.4]),
                        np.full(2, 0.2), np.full(2, 0.2))
    assert out[3].tolist() == [SUCCESS, CRASH_STANCE]


def test_the_two_bands_of_eq8():
    # v = 0.2 m/s, T = 0.6 s, gap after the step 0.2 m: below 1.1 v * 1 s = 0.22 m (too close,
    # -1) but above 1.2 v T = 0.144 m (far, 0)
    args = (np.zeros(1), np.array([0.82]), np.array([0.5]), np.array([0.6]), np.array([0.2]),
            np.array([0.1]))
    nominal = timed_physics(*args, band="nominal")
    step = timed_physics(*args, band="step")
    assert nominal[3][0] == RUNNING == step[3][0]
    np.testing.assert_allclose(nominal[1] - nominal[0], [0.2], atol=1e-12)
    assert nominal[2][0] == -1.0 and step[2][0] == 0.0
    # gap 0.14 m after a 0.6 s step: ready (+1) in units of v T (0.132 <= 0.14 < 0.144)
    args = (np.zeros(1), np.array([0.76]), np.array([0.5]), np.array([0.6]), np.array([0.2]),
            np.array([0.1]))
    assert timed_physics(*args, band="step")[2][0] == 1.0
    assert timed_physics(*args, band="nominal")[2][0] == -1.0


def test_simulate_timed_sequence_gives_landing_times_and_v_obs():
    df = simulate_timed_sequence([0.5, 0.5, 0.5], [0.6, 1.4, 1.0], 0.1, 0.1, initial_distance=1.5)
    np.testing.assert_allclose(df["t_end"], [0.6, 2.0, 3.0])
    np.testing.assert_allclose(df["t_start"], [0.0, 0.6, 2.0])
    np.testing.assert_allclose(df["x_obs"], [1.5 - 0.06, 1.5 - 0.2, 1.5 - 0.3], atol=1e-12)
    assert list(df["outcome"]) == ["running", "running", "success"]  # 1.5 > 1.2 + 0.1
    old = simulate_sequence([0.3, 0.2, 0.5], 0.15, 0.2)
    new = simulate_timed_sequence([0.3, 0.2, 0.5], 1.0, 0.15, 0.2)
    for col in old.columns:
        assert list(old[col]) == list(new[col])
    env = BatchTimedEnv(1, 0.2, ConstantVelocity(0.3))
    env.reset(seed=0)
    obs, *_ , info = env.step((np.array([0.2]), np.array([0.6])))
    assert obs[0, 1] == 0.3 and info["time"][0] == 0.6
    np.testing.assert_allclose(obs[0, 0], 2.5 - 0.18 - 0.2)


def test_bad_durations_are_refused_with_their_name():
    with pytest.raises(ValueError, match=r"duration=\[0.5\] is invalid: allowed finite values in \[0.6"):
        check_durations([0.5, 1.0])
    with pytest.raises(ValueError, match="durations=.* is invalid"):
        check_duration_set((1.0, 0.8))
    with pytest.raises(ValueError, match="band='x' is invalid"):
        BatchTimedEnv(2, 0.2, band="x")
    env = BatchTimedEnv(1, 0.2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="duration"):
        env.step((np.array([0.2]), np.array([2.0])))
