"""Tabular Q-learning, with 1 s steps and over (length, duration) pairs: the grid, determinism per
seed, the greedy planner, equality with a plain-Python Watkins Q-learning on the same draws, and
the compiled learner against the numpy loop bit for bit."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import DURATIONS
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.planners.tabular import (
    TabularGrid,
    TabularPlanner,
    step_pairs,
    tabular_constant,
    tabular_random,
    train_tabular,
)

DURATION_SETS = [(1.0,), DURATIONS, (0.6, 1.3)]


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


@pytest.mark.parametrize("durations", DURATION_SETS)
def test_tabular_evaluation_shapes_and_planner_agree(durations):
    cfg = PAPER.replace(episodes=400)
    grid = TabularGrid.like_fis(cfg)
    res = train_tabular(cfg, np.array([0.2, 0.2]), np.array([0, 1]), grid, durations=durations)
    assert res.q.shape == (2, 66, 5 * len(durations)) and res.durations == durations
    v = np.linspace(0.0, 0.4, 30)
    out = tabular_constant(res.q, grid, res.sizes, v, cfg, durations)
    assert out.shape == (2, 30)
    u = random_velocity_uniforms(cfg, 20)
    assert tabular_random(res.q, grid, 0.2, cfg, u, durations=durations).shape == (2, 20)
    planner = TabularPlanner(res.q[0], grid, cfg, durations)
    d = np.linspace(0.0, 2.6, 40)
    vv = np.linspace(0.0, 0.45, 40)
    one = [planner.decide(a, b) for a, b in zip(d, vv, strict=True)]
    batch = planner.decide_batch(d, vv)
    if len(durations) > 1:
        assert one == list(zip(*(x.tolist() for x in batch), strict=True))
        assert set(batch[1].tolist()) <= set(durations)
    else:
        np.testing.assert_array_equal(one, batch)


def test_step_pairs_are_lengths_major():
    s, t = step_pairs((0.1, 0.3), (0.6, 1.0, 1.4))
    assert s.tolist() == [0.1, 0.1, 0.1, 0.3, 0.3, 0.3] and t.tolist() == [0.6, 1.0, 1.4] * 2


def test_tabular_bad_input_raises():
    with pytest.raises(ValueError, match="sizes"):
        train_tabular(PAPER, np.array([0.1]), np.array([0, 1]))
    with pytest.raises(ValueError, match="durations=.* is invalid: allowed"):
        train_tabular(PAPER, np.array([0.1]), np.array([0]), durations=(0.5,))
    with pytest.raises(ValueError, match="band_unit='T' is invalid: allowed one of"):
        train_tabular(PAPER, np.array([0.1]), np.array([0]), band_unit="T")
    with pytest.raises(ValueError, match="q=array of shape .* is invalid: allowed shape"):
        TabularPlanner(np.zeros((66, 5)), TabularGrid(), PAPER, DURATIONS)
    with pytest.raises(ValueError, match="v_obs_mode='current' is invalid: allowed 'previous'"):
        train_tabular(PAPER.replace(v_obs_mode="current"), np.array([0.1]), np.array([0]),
                      durations=DURATIONS)


def reference_tabular(cfg, size, seed_index, grid, durations=(1.0,), band_unit="nominal"):
    """Plain-Python Watkins Q-learning for one agent on the same draws as ``train_tabular``, its
    actions every (length, duration) pair in length-major order."""
    from fql.model.env import RUNNING, step_physics
    from fql.planners.tabular import DRAWS, tabular_generator

    gen = tabular_generator(cfg.seed, size, seed_index)
    low, high = cfg.train_v_low, cfg.train_v_high
    acts = [(s, t) for s in cfg.actions for t in durations]
    n_a = len(acts)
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
        xr, xo, r, out = step_physics(x_rob, x_obs, acts[a][0], v, size, duration=acts[a][1],
                                      band_unit=band_unit)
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


@pytest.mark.parametrize(("durations", "band_unit"), [((1.0,), "nominal"), (DURATIONS, "nominal"),
                                                   (DURATIONS, "step"), ((1.2,), "step")])
@pytest.mark.parametrize("size", (0.1, 0.4))
def test_tabular_equals_a_plain_python_watkins_q(size, durations, band_unit):
    cfg = PAPER.replace(episodes=150)
    grid = TabularGrid.like_fis(cfg)
    ref = reference_tabular(cfg, size, 2, grid, durations, band_unit)
    for compiled in (True, False):
        res = train_tabular(cfg, np.array([size]), np.array([2]), grid, compiled=compiled,
                            durations=durations, band_unit=band_unit)
        np.testing.assert_allclose(res.q[0], ref, rtol=0, atol=1e-12)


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


@pytest.mark.parametrize("durations", DURATION_SETS + [(1.2,)])
def test_compiled_q_tables_and_trials_are_the_numpy_ones_with_durations(durations):
    cfg = PAPER.replace(episodes=300)
    sizes, seeds = np.repeat([0.1, 0.3], 3), np.tile(np.arange(3), 2)
    for band_unit in ("nominal", "step"):
        new = train_tabular(cfg, sizes, seeds, durations=durations, band_unit=band_unit)
        old = train_tabular(cfg, sizes, seeds, durations=durations, band_unit=band_unit, compiled=False)
        assert new.q.tobytes() == old.q.tobytes() and np.array_equal(new.steps, old.steps)
    u = random_velocity_uniforms(PAPER, 100)
    v = test_velocities(PAPER)
    out = tabular_random(new.q[:3], new.grid, 0.1, PAPER, u, durations=durations)
    assert out.shape == (3, 100)
    assert tabular_constant(new.q, new.grid, sizes, v, PAPER, durations).shape == (6, v.size)
