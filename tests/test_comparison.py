import numpy as np
import pytest

from fql.model.config import FQLConfig
from fql.model.protocols import random_velocity_uniforms, success_rate, test_velocities, train_agents
from fql.planners.bound import feasible_continuous, feasible_discrete
from fql.planners.dp import solve_dp
from fql.planners.search import search_constant
from fql.planners.tabular import TabularGrid, tabular_constant, train_tabular
from fql.studies.comparison import planner_rows, protocol_labels, tabular_rows

CFG = FQLConfig(episodes=30, n_seeds=2, n_test_velocities=12, obstacle_sizes=(0.1, 0.4))


def test_protocol_labels_name_the_protocols():
    const, rand = protocol_labels(200, 0.1, 0.05, 300)
    assert const == "constant velocity (200 test velocities)"
    assert rand == "random velocity v_k = 0.1 + U[-0.05, 0.05] (300 trials)"


def test_planner_rows_order_values_and_search_exactness():
    agents = train_agents(CFG)
    v = test_velocities(CFG)
    u = random_velocity_uniforms(CFG, 20)
    labels = protocol_labels(v.size, 0.1, 0.1, 20)
    dp_best = {s: (solve_dp(s, 0.1, 0.1, CFG, 51, 5), {"20 trials (%)": 42.0}) for s in agents.sizes}
    rows, exact = planner_rows(agents, CFG, v, u, dp_best, labels)
    assert len(rows) == 8 * agents.sizes.size
    first = [r["planner"] for r in rows[:8]]
    assert first == ["bound, discrete steps", "bound, continuous steps", "FQL (paper preset, 2 seeds)",
                     "A* search", "DP optimum (predicted)", "DP policy", "FQL (paper preset, 2 seeds)",
                     "A* search"]
    assert [r["protocol"] for r in rows[:8]] == [labels[0]] * 4 + [labels[1]] * 4
    for i, size in enumerate(agents.sizes):
        r = rows[8 * i: 8 * i + 8]
        assert r[0]["mean (%)"] == pytest.approx(100 * feasible_discrete(v, size, CFG).mean())
        assert r[1]["mean (%)"] == pytest.approx(100 * feasible_continuous(v, size, CFG).mean())
        assert r[2]["n"] == 2 and r[5]["mean (%)"] == 42.0
        assert r[3]["mean (%)"] == pytest.approx(success_rate(search_constant(size, v, CFG)))
        assert r[4]["mean (%)"] == pytest.approx(100 * dp_best[size][0].success_probability)
    assert exact == {float(s): True for s in agents.sizes}


def test_tabular_rows_match_a_direct_training():
    v = test_velocities(CFG)
    u = random_velocity_uniforms(CFG, 15)
    labels = protocol_labels(v.size, 0.1, 0.1, 15)
    grid = TabularGrid.like_fis(CFG)
    rows = tabular_rows(CFG, [grid], 2, v, u, labels)
    assert len(rows) == 2 * len(CFG.obstacle_sizes)
    assert {r["planner"] for r in rows} == {"tabular Q 11x6 (2 seeds)"}
    res = train_tabular(CFG, np.repeat(CFG.obstacle_sizes, 2), np.tile(np.arange(2), 2), grid)
    q = res.q.reshape(2, 2, grid.n_cells, -1)
    for i, size in enumerate(CFG.obstacle_sizes):
        const = success_rate(tabular_constant(q[i], grid, np.full(2, size), v, CFG))
        assert rows[2 * i]["protocol"] == labels[0] and rows[2 * i + 1]["protocol"] == labels[1]
        assert rows[2 * i]["mean (%)"] == pytest.approx(const.mean())
        assert rows[2 * i]["L_obs (m)"] == size
    assert all(0 <= r["mean (%)"] <= 100 for r in rows)
