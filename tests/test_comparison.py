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


# ---- notebook 08's report section -------------------------------------------------------------
def test_bound_text_names_the_sizes_that_lose_velocities():
    from fql.studies.comparison import bound_text

    cfg = FQLConfig(obstacle_sizes=(0.1, 0.4))
    paper = {0.1: 65.6, 0.4: 4.8}
    text = bound_text(cfg, test_velocities(cfg), "| bound |", paper)
    assert "Success rate on the 1000 test velocities" in text and "\n| bound |\n" in text
    assert "The paper's Table 1 (65.6 / 4.8 %" in text
    assert "With the discrete lengths only L_obs = 0.4 m loses velocities;" in text  # exact ties
    off_ties = np.array([0.013, 0.077, 0.151, 0.233, 0.317, 0.389])
    assert "The discrete lengths lose no velocity;" in bound_text(cfg, off_ties, "", paper)


def test_dp_text_reports_the_grid_change_and_the_optimum():
    import pandas as pd

    from fql.studies.comparison import dp_text

    policy = solve_dp(0.1, 0.1, 0.1, CFG, 51, 5)
    conv = pd.DataFrame({"L_obs (m)": [0.1, 0.1, 0.1], "change of predicted (points)": [np.nan, 0.5, 0.25]})
    text = dp_text(conv, {0.1: (policy, {"100 trials (%)": 97.0})}, "CONV", "CHECK", 100, 500,
                   0.1, 0.1, 85.0)
    assert "prediction moves by at most 0.500 points:\n\nCONV\n" in text
    assert "binomial standard error of up to 5.0 points" in text and "against 500 more" in text
    optimum = f"{100 * policy.success_probability:.2f}"
    assert f"the optimum is {optimum} % (predicted;\n97.0 % on the trials" in text
    assert "an optimal planner never fails." in text  # the Table 3 velocity model
    other = dp_text(conv, {0.1: (policy, {"100 trials (%)": 97.0})}, "", "", 100, 500, 0.2, 0.1, 85.0)
    assert "never fails" not in other and other.endswith("about 85 %):\n")


def test_baselines_text_and_the_whole_section():
    from fql.studies.comparison import HEADING, baselines_text, report_section

    grids = [TabularGrid(11, 6), TabularGrid(21, 11)]
    text = baselines_text(CFG, grids, 4, 0.5, {0.1: True, 0.4: True}, "CONST", "RAND", 1000)
    assert "grids of 11x6, 21x11 cells" in text and "4 seeds per size" in text
    assert "30 episodes" in text and "\n\nCONST\n\n" in text and "\n\nRAND\n\n" in text
    assert "exactly the velocities the discrete bound allows, at every size" in text
    text = baselines_text(CFG, grids, 4, 0.5, {0.1: True, 0.4: False}, "", "", 1000)
    assert "it differs from the discrete bound at L_obs = 0.4 m" in text
    section = report_section("A\n", "B\n")
    assert section == f"{HEADING}\n\nA\n\nB\n"
    assert HEADING == "## Beyond the paper: the bound and the baselines"  # names its content only
