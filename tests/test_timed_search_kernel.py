"""The compiled A* over (length, duration) pairs against the Python search: decisions and
executed trials, decision for decision."""

from __future__ import annotations

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import DURATIONS
from fql.model.policy import run_policy
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.model.velocity import ConstantVelocity, NoisyVelocity
from fql.planners.timed_search import TimedSearchPlanner


def _python_batch(planner):
    def decide(rows, d, v):
        pairs = [planner.decide_python(a, b) for a, b in zip(d.tolist(), v.tolist(), strict=True)]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    return decide


@pytest.mark.parametrize(("size", "durations"), [(0.1, DURATIONS), (0.3, DURATIONS), (0.4, (1.0,)),
                                                 (0.2, (0.6, 0.9, 1.4))])
def test_compiled_decisions_are_the_python_ones(size, durations):
    planner = TimedSearchPlanner(size, PAPER, durations)
    rng = np.random.default_rng(3)
    d = np.concatenate([rng.uniform(-0.1, 2.6, 150), [0.0, size, 0.5, 2.5]])
    v = np.concatenate([rng.uniform(0.0, 0.45, 150), [0.1, 0.0, 0.2, 0.3]])
    s_new, t_new = planner.decide_batch(d, v)
    s_old, t_old = _python_batch(planner)(None, d, v)
    assert np.array_equal(s_new, s_old) and np.array_equal(t_new, t_old)
    assert planner.decide(0.2, 0.1) == planner.decide_python(0.2, 0.1)


def test_compiled_decisions_with_a_small_expansion_cap_fall_back_as_python():
    planner = TimedSearchPlanner(0.2, PAPER, DURATIONS, max_expansions=3)
    d, v = np.array([2.5, 1.0, 0.3]), np.array([0.1, 0.2, 0.1])
    s_new, t_new = planner.decide_batch(d, v)
    s_old, t_old = _python_batch(planner)(None, d, v)
    assert np.array_equal(s_new, s_old) and np.array_equal(t_new, t_old)


@pytest.mark.parametrize("size", [0.2, 0.4])
def test_compiled_trials_are_the_python_trials(size):
    planner = TimedSearchPlanner(size, PAPER, DURATIONS)
    u = random_velocity_uniforms(PAPER, 200)
    vel = test_velocities(PAPER)
    for n, velocity, uniforms in ((200, NoisyVelocity(0.1, 0.1), u), (vel.size, ConstantVelocity(vel), None)):
        runs = [run_policy(f, n, size, velocity, PAPER, uniforms)
                for f in (lambda rows, d, v: planner.decide_batch(d, v), _python_batch(planner))]
        for a, b in zip(runs[0], runs[1], strict=True):
            assert np.array_equal(a, b)
