"""Tabular Q-learning: the grid, determinism per seed, the greedy planner, and equality with a
plain-Python Watkins Q-learning on the same draws."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.protocols import random_velocity_uniforms
from fql.planners.tabular import TabularGrid, TabularPlanner, tabular_constant, tabular_random, train_tabular


def test_grid_cells():
    g = TabularGrid(11, 6)
    assert g.n_cells == 66 and g.label == "11x6"
    np.testing.assert_array_equal(g.cell(np.array([0.0, 0.25, 2.5, 9.0, -1.0]),
                                         np.array([0.0, 0.08, 0.4, 9.0, -1.0])),
                                  [0, 1 + 11, 10 + 55, 10 + 55, 0])
    assert TabularGrid.like_fis(PAPER, 2).label == "21x11"
    with pytest.raises(ValueError, match="n_d"):
        TabularGrid(1, 6)
    with pytest.raises(ValueError, match="v_range"):
        TabularGrid(11, 6, v_range=(0.4, 0.0))


def test_tabular_is_deterministic_per_seed_and_independent_of_the_batch():
    cfg = PAPER.replace(episodes=300)
    grid = TabularGrid.like_fis(cfg)
    batch = train_tabular(cfg, np.array([0.1, 0.2, 0.2]), np.array([0, 3, 4]), grid)
    alone = train_tabular(cfg, np.array([0.2]), np.array([3]), grid)
    again = train_tabular(cfg, np.array([0.1, 0.2, 0.2]), np.array([0, 3, 4]), grid)
    assert batch.q.shape == (3, 66, 5)
    np.testing.assert_array_equal(batch.q, again.q)
    np.testing.assert_array_equal(batch.q[1], alone.q[0])
    assert not np.array_equal(batch.q[1], batch.q[2])  # another seed, another stream
    assert np.abs(batch.q).max() > 0.1
    assert np.all(batch.steps >= cfg.episodes)


def test_tabular_evaluation_shapes_and_planner_agree():
    cfg = PAPER.replace(episodes=400)
    grid = TabularGrid.like_fis(cfg)
    res = train_tabular(cfg, np.array([0.2, 0.2]), np.array([0, 1]), grid)
    v = np.linspace(0.0, 0.4, 30)
    out = tabular_constant(res.q, grid, res.sizes, v, cfg)
    assert out.shape == (2, 30)
    u = random_velocity_uniforms(cfg, 20)
    assert tabular_random(res.q, grid, 0.2, cfg, u).shape == (2, 20)
    planner = TabularPlanner(res.q[0], grid, cfg)
    d = np.linspace(0.0, 2.6, 40)
    vv = np.linspace(0.0, 0.45, 40)
    np.testing.assert_array_equal([planner.decide(a, b) for a, b in zip(d, vv, strict=True)],
                                  planner.decide_batch(d, vv))


def test_tabular_bad_input_raises():
    with pytest.raises(ValueError, match="sizes"):
        train_tabular(PAPER, np.array([0.1]), np.array([0, 1]))


def reference_tabular(cfg, size, seed_index, grid):
    """Plain-Python Watkins Q-learning for one agent on the same draws as ``train_tabular``."""
    from fql.model.env import RUNNING, step_physics
    from fql.planners.tabular import DRAWS, tabular_generator

    gen = tabular_generator(cfg.seed, size, seed_index)
    low, high = cfg.train_v_low, cfg.train_v_high
    acts, n_a = list(cfg.actions), len(cfg.actions)
    first = gen.random(2)
    v = low + (high - low) * first[0]
    x_rob, x_obs, steps, episodes = 0.0, cfg.initial_distance, 0, 0
    q = np.full((grid.n_cells, n_a), cfg.q_init)
    block, t = None, 512

    def cell(d, vo):
        return int(grid.cell(np.array([d]), np.array([vo]))[0])

    while episodes < cfg.episodes:
        if t == 512:
            block, t = gen.random((512, DRAWS)), 0
        u, t = block[t], t + 1
        c = cell(x_obs - x_rob, v)  # constant velocity: v_obs = v
        ties = np.flatnonzero(q[c] == q[c].max())
        greedy = int(ties[min(int(np.floor(u[2] * ties.size)), ties.size - 1)])
        a = greedy if u[0] < cfg.p_greedy else min(int(u[1] * n_a), n_a - 1)
        xr, xo, r, out = step_physics(x_rob, x_obs, acts[a], v, size)
        steps += 1
        terminal = int(out) != RUNNING
        v_next = 0.0 if terminal else float(q[cell(float(xo) - float(xr), v)].max())
        q[c, a] += cfg.beta * (float(r) + cfg.gamma * v_next - q[c, a])
        if terminal or steps >= cfg.max_steps:
            v = low + (high - low) * u[4]
            x_rob, x_obs, steps, episodes = 0.0, cfg.initial_distance, 0, episodes + 1
        else:
            x_rob, x_obs = float(xr), float(xo)
    return q


@pytest.mark.parametrize("size", (0.1, 0.4))
def test_tabular_equals_a_plain_python_watkins_q(size):
    cfg = PAPER.replace(episodes=150)
    grid = TabularGrid.like_fis(cfg)
    res = train_tabular(cfg, np.array([size]), np.array([2]), grid)
    np.testing.assert_allclose(res.q[0], reference_tabular(cfg, size, 2, grid), rtol=0, atol=1e-12)


@pytest.mark.parametrize("changes", [{}, {"terminal_bootstrap": True, "max_steps": 4},
                                     {"v_obs_mode": "current", "q_init": 1.0},
                                     {"eps_reading": "explore", "gamma": 0.5, "beta": 0.3}])
def test_compiled_tabular_is_bit_identical_to_the_numpy_loop(changes):
    cfg = PAPER.replace(episodes=200, **changes)
    sizes, seeds = np.array([0.1, 0.2, 0.3, 0.4]), np.array([0, 1, 2, 3])
    for grid in (TabularGrid.like_fis(cfg), TabularGrid.like_fis(cfg, 3), TabularGrid(7, 5)):
        a = train_tabular(cfg, sizes, seeds, grid)
        b = train_tabular(cfg, sizes, seeds, grid, compiled=False)
        assert np.array_equal(a.q, b.q) and np.array_equal(a.steps, b.steps)
        assert np.abs(a.q).max() > 0.1
