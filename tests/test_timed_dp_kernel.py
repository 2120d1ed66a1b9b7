"""The compiled DP backups with durations against their numpy second engine: value functions,
decisions and executed trials bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import DURATIONS
from fql.model.policy import run_policy
from fql.model.protocols import random_velocity_uniforms
from fql.model.velocity import NoisyVelocity
from fql.planners.timed_dp import solve_timed_dp, solve_timed_dp_numpy

CASES = [  # size (m), base, amplitude (m/s), durations (s)
    (0.2, 0.1, 0.1, DURATIONS),
    (0.4, 0.1, 0.1, (1.0,)),
    (0.1, 0.2, 0.05, (0.6, 0.7, 1.3)),
    (0.3, 0.1, 0.0, DURATIONS),  # a deterministic displacement
]


def _gaps(policy, n: int = 4000) -> np.ndarray:
    """Random gaps, the grid nodes, points next to them and outside the grid (m)."""
    g = policy.d_grid
    rng = np.random.default_rng(5)
    return np.concatenate([rng.uniform(-0.1, g[-1] + 0.1, n), g, np.nextafter(g, -1.0),
                           np.nextafter(g, 9.0), [0.0, -0.0, g[-1], 1e-300]])


@pytest.mark.parametrize(("size", "base", "amplitude", "durations"), CASES)
def test_compiled_solve_and_decisions_are_the_numpy_ones_bit_for_bit(size, base, amplitude, durations):
    new = solve_timed_dp(size, base, amplitude, n_d=401, n_lengths=41, durations=durations)
    old = solve_timed_dp_numpy(size, base, amplitude, n_d=401, n_lengths=41, durations=durations)
    assert new.sweeps == old.sweeps
    assert new.value.tobytes() == old.value.tobytes()
    d = _gaps(new)
    s_new, t_new = new.action_for(d)
    s_old, t_old = new.action_for_numpy(d)
    assert np.array_equal(s_new, s_old) and np.array_equal(t_new, t_old)


@pytest.mark.parametrize(("size", "base", "amplitude", "durations"), CASES[:3])
def test_compiled_trials_are_the_numpy_trials(size, base, amplitude, durations):
    p = solve_timed_dp(size, base, amplitude, n_d=401, n_lengths=41, durations=durations)
    u = random_velocity_uniforms(PAPER, 300)
    runs = [run_policy(lambda rows, d, v, f=f: f(d), 300, size, NoisyVelocity(base, amplitude),
                       PAPER, u) for f in (p.action_for, p.action_for_numpy)]
    for a, b in zip(runs[0], runs[1], strict=True):
        assert np.array_equal(a, b)
