"""Bound, DP, A* and tabular Q over (length, duration): today's planners at T = 1 s bit for bit,
and hand-worked cases where the duration decides."""

from __future__ import annotations

import numpy as np
import pytest

from fql.model.config import PAPER, FQLConfig
from fql.model.env import SUCCESS, simulate_sequence
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.planners.bound import feasible_continuous, feasible_discrete
from fql.planners.dp import simulate_dp, solve_dp
from fql.planners.search import search_constant, search_random
from fql.planners.tabular import tabular_constant, tabular_random, train_tabular
from fql.planners.timed_bound import feasible_timed_continuous, feasible_timed_discrete
from fql.planners.timed_dp import simulate_timed_dp, solve_timed_dp, timed_dp_check
from fql.planners.timed_search import TimedSearchPlanner, timed_search_constant, timed_search_random
from fql.planners.timed_tabular import timed_tabular_constant, timed_tabular_random, train_timed_tabular

V = test_velocities(PAPER)


@pytest.mark.parametrize("size", [0.1, 0.2, 0.3, 0.4])
def test_bound_at_one_second_is_todays_bound(size):
    assert np.array_equal(feasible_timed_continuous(V, size, duration_range=(1.0, 1.0)),
                          feasible_continuous(V, size))
    assert np.array_equal(feasible_timed_discrete(V, size, durations=(1.0,)), feasible_discrete(V, size))


def test_durations_never_lose_a_velocity_and_recover_the_discrete_tie_at_0_4_m_per_s():
    for size in (0.1, 0.2, 0.3, 0.4):
        assert np.all(feasible_timed_discrete(V, size) >= feasible_discrete(V, size))
    # L = 0.4 m, v = 0.4 m/s: with 1 s steps the last gap would have to be exactly 0.1 m (a tie);
    # a 1.2 s step moves the obstacle 0.48 m, off the 0.1 m lattice
    assert not feasible_discrete(np.array([0.4]), 0.4)[0]
    assert feasible_timed_discrete(np.array([0.4]), 0.4)[0]
    # v = 0: the obstacle does not move, durations cannot help
    assert not feasible_timed_discrete(np.array([0.0]), 0.4)[0]


def test_continuous_durations_hand_case():
    # D = 2.5 m, v = 2 m/s (far above the test range): one 0.5 m step of 1 s leaves the near
    # side at 0.5 m, the far side at 0.6 m (L = 0.1 m): the foot lands at 0.5 m (crash); in
    # 0.6 s the near side is at 1.3 m: a stance foot at 0 and a 0.5 m step lands before it...
    # no success at n = 1 for any T in [0.6, 1.4]: X in [-0.3, 1.3], need 0 in (X - 0.4, X),
    # i.e. X in (0, 0.4): T in (1.05, 1.25) s, so continuous T succeeds, T = 1 s does not
    v = np.array([2.0])
    assert feasible_timed_continuous(v, 0.1, duration_range=(0.6, 1.4))[0]
    assert not feasible_timed_continuous(v, 0.1, duration_range=(1.0, 1.0))[0]
    assert not feasible_timed_discrete(v, 0.1, durations=(0.6, 0.8, 1.0, 1.4))[0]
    assert feasible_timed_discrete(v, 0.1, durations=(1.2,))[0]
    seq = simulate_sequence([0.5], 2.0, 0.1, durations=[1.2])
    assert seq["outcome"].iloc[0] == "success"


@pytest.mark.parametrize("size", [0.2, 0.4])
def test_dp_at_one_second_is_todays_dp(size):
    old = solve_dp(size, n_d=301, n_actions=41)
    new = solve_timed_dp(size, n_d=301, n_lengths=41, durations=(1.0,))
    assert np.array_equal(old.value, new.value) and old.sweeps == new.sweeps
    u = random_velocity_uniforms(PAPER, 300)
    assert np.array_equal(simulate_dp(old, PAPER, u), simulate_timed_dp(new, PAPER, u))


def test_dp_with_durations_is_at_least_as_good_and_matches_fresh_trials():
    for size in (0.3, 0.4):
        old = solve_timed_dp(size, n_d=401, n_lengths=41, durations=(1.0,))
        new = solve_timed_dp(size, n_d=401, n_lengths=41)
        assert np.all(new.value >= old.value - 1e-12)
        assert new.success_probability > old.success_probability + 0.1
    u = np.random.default_rng(9).random((3000, PAPER.max_steps + 1))
    row = timed_dp_check(new, PAPER, u)
    assert abs(row["difference (standard errors)"]) < 4


def test_dp_last_step_hand_case():
    # L = 0.4 m, v ~ U[0, 0.2] m/s, a 0.5 m last step from gap d succeeds iff
    # d - 0.1 < v T < d, with v T uniform on [0, 0.2 T]
    p = solve_timed_dp(0.4, n_d=251, n_lengths=5)
    q = p.q_values(np.array([0.2, 0.12]))
    q20, q12 = q[0].reshape(5, 5), q[1].reshape(5, 5)  # (lengths, durations)
    # gap 0.2 m: window (0.1, 0.2): T = 1 s gives 0.1 / 0.2; T = 0.6 s only (0.12 - 0.1) / 0.12;
    # T = 1.4 s 0.1 / 0.28: the nominal duration is best
    np.testing.assert_allclose([q20[4, 2], q20[4, 0], q20[4, 4]], [0.5, 0.02 / 0.12, 0.1 / 0.28],
                               atol=1e-9)
    # gap 0.12 m: window (0.02, 0.12): T = 0.6 s covers 0.1 / 0.12 of its range, T = 1 s 0.1 / 0.2
    np.testing.assert_allclose([q12[4, 0], q12[4, 2]], [0.1 / 0.12, 0.5], atol=1e-9)
    s, t = p.action_for(np.array([0.2, 0.12]))
    assert s.tolist() == [0.5, 0.5] and t.tolist() == [1.0, 0.6]


@pytest.mark.parametrize("size", [0.1, 0.4])
def test_search_at_one_second_is_todays_search(size):
    v = V[::25]
    assert np.array_equal(timed_search_constant(size, v, PAPER, (1.0,)), search_constant(size, v, PAPER))
    u = random_velocity_uniforms(PAPER, 60)
    assert np.array_equal(timed_search_random(size, PAPER, u, durations=(1.0,)),
                          search_random(size, PAPER, u))


def test_search_with_durations_is_exact_at_constant_velocity():
    v = V[::20]
    out = timed_search_constant(0.4, v, PAPER)
    assert np.array_equal(out == SUCCESS, feasible_timed_discrete(v, 0.4))
    plan = TimedSearchPlanner(0.1, PAPER).plan(0.2, 0.1)
    assert plan is not None and len(plan) == 1
    s, t = plan[0]
    seq = simulate_sequence([s], 0.1, 0.1, initial_distance=0.2, durations=[t])
    assert seq["outcome"].iloc[0] == "success"


def test_tabular_at_one_second_is_todays_tabular():
    cfg = FQLConfig(episodes=200)
    sizes, seeds = np.repeat([0.1, 0.3], 2), np.tile([0, 1], 2)
    old = train_tabular(cfg, sizes, seeds)
    new = train_timed_tabular(cfg, sizes, seeds, durations=(1.0,))
    assert np.array_equal(old.q, new.q)
    v = V[::40]
    assert np.array_equal(tabular_constant(old.q, old.grid, sizes, v, cfg),
                          timed_tabular_constant(new, np.arange(4), v, cfg))
    u = random_velocity_uniforms(cfg, 50)
    assert np.array_equal(tabular_random(old.q[:2], old.grid, 0.1, cfg, u),
                          timed_tabular_random(new, np.arange(2), cfg, u))
    both = train_timed_tabular(cfg, sizes, seeds)
    assert both.q.shape == (4, old.grid.n_cells, 25)


def test_bad_planner_input_is_refused():
    with pytest.raises(ValueError, match="durations=.* is invalid"):
        solve_timed_dp(0.2, durations=(2.0,))
    with pytest.raises(ValueError, match="duration_range=.* is invalid"):
        feasible_timed_continuous(V, 0.2, duration_range=(1.2, 1.0))
    with pytest.raises(ValueError, match="size=0.5 is invalid"):
        TimedSearchPlanner(0.5)
