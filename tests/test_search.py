"""The A* search planner: exact at constant velocity (the discrete bound), shortest plans,
the fallback step, determinism, refused inputs."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import SUCCESS, simulate_sequence
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.planners.bound import feasible_discrete, witness_discrete
from fql.planners.search import SearchPlanner, search_constant, search_random

SIZES = (0.1, 0.2, 0.3, 0.4)


@pytest.mark.parametrize("size", SIZES)
def test_search_succeeds_exactly_where_the_discrete_bound_is_feasible(size):
    v = np.concatenate([test_velocities(PAPER), np.linspace(0.4, 1.3, 200)])
    out = search_constant(size, v, PAPER)
    np.testing.assert_array_equal(out == SUCCESS, feasible_discrete(v, size, PAPER))


def test_search_plan_is_shortest_and_valid():
    for size in SIZES:
        planner = SearchPlanner(size)
        for v in np.linspace(0.003, 0.397, 23):  # off the exact ties (margins of 1e-16 m)
            plan = planner.plan(2.5, float(v))
            wit = witness_discrete(float(v), size)
            assert (plan is None) == (wit is None)
            if plan is None:
                continue
            assert len(plan) == len(wit)  # A* with an admissible heuristic: fewest steps
            assert simulate_sequence(plan, float(v), size)["outcome"].iloc[-1] == "success"


def test_search_falls_back_to_the_shortest_step_when_no_plan_exists():
    planner = SearchPlanner(0.4)
    assert planner.plan(2.5, 0.0) is None  # an exact tie (see fql.planners.bound)
    assert planner.decide(2.5, 0.0) == 0.1
    assert planner.plan(0.05, 0.1) is None  # the obstacle reaches the stance foot


def test_search_random_velocity_runs_and_is_deterministic():
    u = random_velocity_uniforms(PAPER, 50)
    a = search_random(0.1, PAPER, u)
    b = search_random(0.1, PAPER, u)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (50,) and np.any(a == SUCCESS)


def test_search_bad_input_raises():
    with pytest.raises(ValueError, match="size"):
        SearchPlanner(0.5)
    with pytest.raises(ValueError, match="clearance_weight"):
        SearchPlanner(0.1, clearance_weight=-1.0)
