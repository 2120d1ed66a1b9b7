"""The compiled tabular Q-learner over (length, duration) pairs against its numpy lock-step
loop: q-tables bit for bit, and the same executed trials."""

from __future__ import annotations

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import DURATIONS
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.planners.timed_tabular import timed_tabular_constant, timed_tabular_random, train_timed_tabular


@pytest.mark.parametrize("durations", [DURATIONS, (1.0,), (0.6, 1.3)])
def test_compiled_q_tables_and_trials_are_the_numpy_ones(durations):
    cfg = PAPER.replace(episodes=300)
    sizes, seeds = np.repeat([0.1, 0.3], 3), np.tile(np.arange(3), 2)
    new = train_timed_tabular(cfg, sizes, seeds, durations=durations)
    old = train_timed_tabular(cfg, sizes, seeds, durations=durations, compiled=False)
    assert new.q.tobytes() == old.q.tobytes()
    assert np.array_equal(new.pair_s, old.pair_s) and np.array_equal(new.pair_t, old.pair_t)
    rows = np.arange(sizes.size)
    u = random_velocity_uniforms(PAPER, 100)
    assert np.array_equal(timed_tabular_random(new, rows, PAPER, u),
                          timed_tabular_random(old, rows, PAPER, u))
    v = test_velocities(PAPER)
    assert np.array_equal(timed_tabular_constant(new, rows, v, PAPER),
                          timed_tabular_constant(old, rows, v, PAPER))
