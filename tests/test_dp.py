import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import SUCCESS
from fql.model.policy import run_policy
from fql.model.protocols import success_rate
from fql.model.velocity import ConstantVelocity, NoisyVelocity
from fql.planners.dp import solve_dp
from fql.runtime.seeding import generator


@pytest.fixture(scope="module")
def policies():
    return {size: solve_dp(size, 0.1, 0.1, PAPER, n_d=501, n_actions=81) for size in (0.1, 0.2, 0.4)}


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
    n = 4000
    u = generator(PAPER.seed, "dp", 1).random((n, PAPER.max_steps + 1))
    for size, p in policies.items():
        out, _ = run_policy(p, n, size, NoisyVelocity(0.1, 0.1), PAPER, u)
        rate = np.mean(out == SUCCESS)
        sd = np.sqrt(max(p.success_probability * (1 - p.success_probability), 1e-4) / n)
        assert abs(rate - p.success_probability) < 4 * sd, (size, rate, p.success_probability)


def test_decisions_ignore_v_obs_and_are_valid_steps(policies):
    p = policies[0.2]
    d = np.linspace(0.0, 2.5, 50)
    a = p.decide_batch(d, np.zeros(50))
    b = p.decide_batch(d, np.full(50, 0.2))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (50,) and np.all((a >= 0.1) & (a <= 0.5))
    assert p.decide(float(d[7]), 0.3) == a[7]


def test_deterministic_velocity_reduces_to_the_bound():
    p = solve_dp(0.2, 0.1, 0.0, PAPER, n_d=501, n_actions=81)
    assert p.success_probability == pytest.approx(1.0)
    out, _ = run_policy(p, 1, 0.2, ConstantVelocity(0.1), PAPER)
    assert success_rate(out) == 100.0


def test_bad_input_raises():
    with pytest.raises(ValueError, match="amplitude"):
        solve_dp(0.1, 0.1, 0.2)
    with pytest.raises(ValueError, match="n_d"):
        solve_dp(0.1, n_d=2)
    with pytest.raises(ValueError, match="size"):
        solve_dp(0.0)
