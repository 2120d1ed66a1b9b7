"""Notebook 14's study (fql.studies.walkway, docs/model.md §9.10) on tiny inputs: the planners
on the one runner, the reference, the tables and the figures; the sagittal tie at W = the
walkway's width."""

import numpy as np
import pandas as pd
import pytest

import fql.studies.walkway as wk
from fql.model.config import PAPER
from fql.model.env import SUCCESS, WALKWAY_WIDTH
from fql.model.policy import GreedyPlanner, run_policy
from fql.model.protocols import evaluate_agents, random_velocity_uniforms, train_agents
from fql.model.velocity import NoisyVelocity
from fql.planners.bound import feasible_discrete

CFG = PAPER.replace(episodes=200, n_seeds=2)


@pytest.fixture(scope="module")
def agents():
    return train_agents(CFG, executor=None)


def tiny(**changes):
    base = {"lengths": (0.3, 1.0), "widths": (0.6,), "n_velocities": 12, "n_trials": 10,
            "lg_seeds": 1, "lateral_widths": (), "example": (1.0, 0.6, 0.2)}
    return wk.plan(**{**base, **changes})


def test_plan_checks_its_parameters_and_quick_replaces_them():
    with pytest.raises(ValueError, match="n_trials=0 is invalid"):
        wk.plan(n_trials=0)
    with pytest.raises(ValueError, match="lengths=.* is invalid"):
        wk.plan(lengths=[0.0, 1.0])
    with pytest.raises(ValueError, match="lateral_widths=.* is invalid"):
        wk.plan(widths=[0.2], lateral_widths=[0.6])
    with pytest.raises(ValueError, match="example=.* is invalid"):
        wk.plan(lengths=[0.3], example=[1.0, 0.6, 0.2])
    quick = wk.plan(True, n_trials=1000)
    assert quick.n_trials == wk.QUICK_PLAN["n_trials"] and quick.lengths == wk.QUICK_PLAN["lengths"]
    assert "1000 constant velocities" in wk.budget_text(quick, 4)


def test_the_random_protocol_feeds_the_reference_the_worlds_velocities():
    plan = tiny()
    const, rand = wk.protocols(CFG, plan)
    assert np.array_equal(wk.trial_velocities(const, 3), np.repeat(const.velocities[:, None], 3, 1))
    u = random_velocity_uniforms(CFG, plan.n_trials)
    v = wk.trial_velocities(rand, 4)
    assert np.array_equal(v, NoisyVelocity(0.1, 0.1).step_velocity(0.1, u[:, 1:5]))


def test_full_width_obstacle_is_the_sagittal_world(agents):
    """At W = the walkway's width the sagittal FQL walks as in the world of §1 and the
    reference is the sagittal discrete bound."""
    plan = tiny(lengths=(0.2, 0.4), widths=(WALKWAY_WIDTH,), example=(0.4, WALKWAY_WIDTH, 0.1))
    const = wk.protocols(CFG, plan)[0]
    for L in agents.sizes[1::2]:
        ref = wk.reference_steps(CFG, float(L), WALKWAY_WIDTH, const)
        assert np.array_equal(ref > 0, feasible_discrete(const.velocities, float(L), CFG))
    study = wk.run_study(CFG, plan, agents)
    long = study.long[(study.long["protocol"] == wk.CONSTANT)
                      & (study.long["planner"] == wk.SAGITTAL)]
    out = evaluate_agents(agents.q, agents.sizes, CFG, const.velocities)
    for _, row in long.iterrows():
        i = int(np.flatnonzero(np.isclose(agents.sizes, row["L (m)"]))[0])
        assert row["success (%)"] == 100.0 * np.mean(out[i, int(row["seed"])] == SUCCESS)


def test_study_rows_tables_and_goal(agents):
    plan = tiny()
    study = wk.run_study(CFG, plan, agents)
    long = study.long
    per_scene = 1 + CFG.n_seeds + 1 + plan.lg_seeds  # reference, sagittal seeds, search, l+g
    assert len(long) == 2 * len(plan.scenes()) * per_scene
    assert long["success (%)"].between(0, 100).all()
    sag = long[(long["planner"] == wk.SAGITTAL) & (long["L (m)"] == 1.0)]
    assert (sag["success (%)"] == 0).all()  # no step clears 1 m
    const = long[long["protocol"] == wk.CONSTANT].set_index("planner")
    assert const.loc[wk.SEARCH, "expansions per step"].min() > 0
    ref = const.loc[wk.REFERENCE].set_index("L (m)")["success (%)"]
    search = const.loc[wk.SEARCH].set_index("L (m)")["success (%)"]
    assert (search >= ref).all()  # the search passes wherever a lattice walk does
    success = wk.success_table(long)
    assert list(success["planner"][:4]) == [wk.SAGITTAL, wk.SEARCH, wk.LOCAL_GLOBAL, wk.REFERENCE]
    wide = wk.wide_success(success, wk.RANDOM)
    assert list(wide.columns) == ["W (m)", "planner", "L = 0.3 m", "L = 1 m"]
    goal = wk.goal_table(study)
    assert len(goal) == 2 * len(plan.scenes()) and set(goal["goal met"]) <= {"yes", "no"}
    lg = study.success[wk.CONSTANT, wk.LOCAL_GLOBAL, 1.0, 0.6]
    assert goal.iloc[1]["local + global (%)"] == 100.0 * lg.mean()
    effort = wk.effort_table(long)
    assert set(effort["obstacle"]) == {"L < 0.5 m", "L >= 0.5 m"}
    drift = wk.run_study(CFG, plan, agents, protocol_set=[wk.drift_protocol(CFG, plan)])
    assert set(drift.long["protocol"]) == {wk.DRIFT}
    scenes_goal = pd.DataFrame([{"obstacles": "all", "reference (%)": 90.0, "seeds": 1,
                                 "local + global where passable (%)": 99.0}])
    text = "\n".join(wk.report_blocks(plan, CFG.n_seeds, goal, {k: "" for k in (
        "goal", "constant", "random", "effort", "drift", "drift_goal", "scenes", "scenes_goal")},
        [], wk.goal_table(drift), scenes_goal))
    assert "The goal, as measured" in text and "Lateral drift" in text


def test_lateral_learner_and_example_walks(agents):
    plan = tiny(lateral_widths=(0.6,), lateral_seeds=1, lateral_episodes=50)
    lateral = wk.lateral_agents(CFG, plan, None)
    trained = lateral[0.6]
    assert trained.config.with_laterals and trained.config.obstacle_width == 0.6
    assert trained.q.shape[:2] == (2, 1)
    study = wk.run_study(CFG, plan, agents, lateral)
    assert (study.long["planner"] == wk.LATERAL).sum() == 2 * 2
    examples = wk.example_traces(CFG, plan, agents, lateral)
    assert [name for name, _ in examples] == list(dict.fromkeys(name for name, _ in examples))
    traces = wk.example_walks(examples, plan, CFG)
    assert list(dict.fromkeys(traces["planner"])) == [wk.SAGITTAL, wk.SEARCH, wk.LOCAL_GLOBAL,
                                                      wk.LATERAL]
    search = traces[traces["planner"] == wk.SEARCH]
    out, steps = run_policy(wk.FootstepSearch(), 1, 1.0, wk.ConstantVelocity(np.array([0.2])),
                            CFG, walkway=wk.Walkway(obstacle_width=0.6))
    assert search["step"].max() == steps[0] and (search["outcome"].iloc[-1] == "success") == \
        (out[0] == SUCCESS)
    assert set(search["foot"].iloc[2:4]) == {"left", "right"}  # the feet alternate
    sagittal = traces[traces["planner"] == wk.SAGITTAL]
    assert (sagittal["y"].abs() == 0.075).all()  # lateral 0: the feet stay in their lanes
    assert isinstance(GreedyPlanner(agents.q[0, 0], CFG), GreedyPlanner)
    plans = dict(examples)[wk.SEARCH].steps["plan"]  # the search's plans, kept for the recording
    assert plans.notna().all() and all(len(p) >= 1 for p in plans)
    assert set(wk.RECORDED) <= set(dict(examples))


def test_figures_draw_the_study(agents):
    import matplotlib.pyplot as plt

    import fql.views.figures.walkway as pw

    plan = tiny(n_velocities=4, n_trials=4)
    study = wk.run_study(CFG, plan, agents)
    fig = pw.success_vs_length(wk.success_table(study.long), [wk.CONSTANT, wk.RANDOM],
                               list(wk.PLANNERS), wk.REFERENCE)
    assert len(fig.axes) == 2 and fig.axes[0].get_xlabel() == ""
    plt.close(fig)
    fig = pw.top_view(wk.example_walks(wk.example_traces(CFG, plan, agents), plan, CFG), "example")
    assert sum(ax.get_visible() for ax in fig.axes) == 3
    plt.close(fig)
