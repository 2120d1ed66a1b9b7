"""The DP planner, with 1 s steps and with step durations: value iteration, the policy against its
prediction, the compiled engine against the numpy backups bit for bit, hand cases."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import DURATIONS, SUCCESS
from fql.model.policy import run_policy
from fql.model.protocols import random_velocity_uniforms, success_rate
from fql.model.velocity import ConstantVelocity, NoisyVelocity
from fql.planners.dp import dp_check, simulate_dp, solve_dp
from fql.runtime.seeding import generator

DURATION_SETS = [(1.0,), DURATIONS]
CASES = [  # size (m), base, amplitude (m/s), durations (s)
    (0.2, 0.1, 0.1, DURATIONS),
    (0.4, 0.1, 0.1, (1.0,)),
    (0.1, 0.2, 0.05, (0.6, 0.7, 1.3)),
    (0.3, 0.1, 0.0, DURATIONS),  # a deterministic displacement
    (0.3, 0.1, 0.0, (1.0,)),
    (0.2, 0.1, 0.1, (1.2,)),
]


@pytest.fixture(scope="module", params=DURATION_SETS, ids=["1 s", "5 durations"])
def policies(request):
    return {size: solve_dp(size, 0.1, 0.1, PAPER, n_d=501, n_actions=81, durations=request.param)
            for size in (0.1, 0.2, 0.4)}


def test_value_iteration_is_monotone_and_bounded(policies):
    for p in policies.values():
        assert np.all(np.diff(p.history) >= -1e-15)  # V_k increases from V_0 = 0
        assert np.all((p.value >= -1e-12) & (p.value <= 1 + 1e-12))
        assert p.sweeps <= PAPER.initial_distance / 0.1 + 2
        assert p.value[0] == 0.0  # a zero gap: the obstacle reaches the stance foot
    # a larger obstacle is never easier
    assert policies[0.1].success_probability >= policies[0.2].success_probability \
        >= policies[0.4].success_probability


def test_l01_is_certain():
    # from any gap in [0.2, 0.4] m a 0.5 m step succeeds for every v in (0, 0.2); a gap of
    # exactly 0.4 + v can be prepared from [0.5, 0.9], and so on back to 2.5 m
    p = solve_dp(0.1, 0.1, 0.1, PAPER, n_d=251, n_actions=41)
    assert p.success_probability == pytest.approx(1.0, abs=1e-9)


def test_refining_the_grid_no_longer_moves_the_value():
    coarse = solve_dp(0.3, 0.1, 0.1, PAPER, n_d=251, n_actions=41).success_probability
    fine = solve_dp(0.3, 0.1, 0.1, PAPER, n_d=1001, n_actions=161).success_probability
    assert abs(fine - coarse) < 0.005


def test_simulated_policy_reaches_its_predicted_success(policies):
    n = 3000
    u = generator(PAPER.seed, "dp", 1).random((n, PAPER.max_steps + 1))
    for size, p in policies.items():
        rate = np.mean(simulate_dp(p, PAPER, u) == SUCCESS)
        sd = np.sqrt(max(p.success_probability * (1 - p.success_probability), 1e-4) / n)
        assert abs(rate - p.success_probability) < 4 * sd, (size, rate, p.success_probability)
        row = dp_check(p, PAPER, u[:1000], durations_column=True)
        assert abs(row["difference (standard errors)"]) < 4
        assert row["durations"] == "{" + ", ".join(f"{t:g}" for t in p.durations) + "} s"


def test_the_planner_interface_runs_the_policy_as_simulate_dp():
    p = solve_dp(0.2, 0.1, 0.1, PAPER, n_d=501, n_actions=81)
    u = random_velocity_uniforms(PAPER, 500)
    out, _ = run_policy(p, 500, 0.2, NoisyVelocity(0.1, 0.1), PAPER, u)
    assert np.array_equal(out, simulate_dp(p, PAPER, u))


def test_decisions_ignore_v_obs_and_are_valid_steps(policies):
    p = policies[0.2]
    d = np.linspace(0.0, 2.5, 50)
    a = p.decide_batch(d, np.zeros(50))
    b = p.decide_batch(d, np.full(50, 0.2))
    pairs = isinstance(a, tuple)
    assert pairs == (p.durations.size > 1)
    for x, y in zip(a, b, strict=True) if pairs else [(a, b)]:
        np.testing.assert_array_equal(x, y)
        assert x.shape == (50,)
    s, t = a if pairs else (a, np.ones(50))
    assert np.all((s >= 0.1) & (s <= 0.5)) and np.all((t >= 0.6) & (t <= 1.4))
    one = p.decide(float(d[7]), 0.3)
    assert one == ((s[7], t[7]) if pairs else s[7])


def test_deterministic_velocity_reduces_to_the_bound():
    p = solve_dp(0.2, 0.1, 0.0, PAPER, n_d=501, n_actions=81)
    assert p.success_probability == pytest.approx(1.0)
    out, _ = run_policy(p, 1, 0.2, ConstantVelocity(0.1), PAPER)
    assert success_rate(out) == 100.0


def _gaps(policy, n: int = 4000) -> np.ndarray:
    """Random gaps, the grid nodes, points next to them and outside the grid (m)."""
    g = policy.d_grid
    rng = np.random.default_rng(5)
    return np.concatenate([rng.uniform(-0.1, g[-1] + 0.1, n), g, np.nextafter(g, -1.0),
                           np.nextafter(g, 9.0), [0.0, -0.0, g[-1], 1e-300]])


@pytest.mark.parametrize(("size", "base", "amplitude", "durations"), CASES)
def test_compiled_solve_and_decisions_are_the_numpy_ones_bit_for_bit(size, base, amplitude, durations):
    new = solve_dp(size, base, amplitude, n_d=401, n_actions=41, durations=durations)
    old = solve_dp(size, base, amplitude, n_d=401, n_actions=41, durations=durations, compiled=False)
    assert new.sweeps == old.sweeps
    assert new.value.tobytes() == old.value.tobytes() and new.history.tobytes() == old.history.tobytes()
    d = _gaps(new)
    a, b = new.action_for(d), new.action_for(d, compiled=False)
    for x, y in zip(a, b, strict=True) if len(durations) > 1 else [(a, b)]:
        assert x.tobytes() == y.tobytes()


@pytest.mark.parametrize(("size", "base", "amplitude", "durations"), CASES[:3] + CASES[-1:])
def test_compiled_trials_are_the_numpy_trials(size, base, amplitude, durations):
    p = solve_dp(size, base, amplitude, n_d=401, n_actions=41, durations=durations)
    u = random_velocity_uniforms(PAPER, 300)
    assert np.array_equal(simulate_dp(p, PAPER, u), simulate_dp(p, PAPER, u, compiled=False))


def test_durations_are_at_least_as_good_as_one_second_steps():
    for size in (0.3, 0.4):
        one = solve_dp(size, n_d=401, n_actions=41)
        both = solve_dp(size, n_d=401, n_actions=41, durations=DURATIONS)
        assert np.all(both.value >= one.value - 1e-12)
        assert both.success_probability > one.success_probability + 0.1


def test_last_step_hand_case_with_durations():
    # L = 0.4 m, v ~ U[0, 0.2] m/s, a 0.5 m last step from gap d succeeds iff
    # d - 0.1 < v T < d, with v T uniform on [0, 0.2 T]
    p = solve_dp(0.4, n_d=251, n_actions=5, durations=DURATIONS)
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


def test_bad_input_raises():
    with pytest.raises(ValueError, match="amplitude"):
        solve_dp(0.1, 0.1, 0.2)
    with pytest.raises(ValueError, match="n_d=2 is invalid"):
        solve_dp(0.1, n_d=2)
    with pytest.raises(ValueError, match="size=0.0 is invalid"):
        solve_dp(0.0)
    with pytest.raises(ValueError, match="durations=.* is invalid: allowed"):
        solve_dp(0.2, durations=(2.0,))
    with pytest.raises(ValueError, match="v_obs_mode='current' is invalid: allowed 'previous'"):
        simulate_dp(solve_dp(0.2, n_d=51, n_actions=5, durations=DURATIONS),
                    PAPER.replace(v_obs_mode="current"), random_velocity_uniforms(PAPER, 5))
