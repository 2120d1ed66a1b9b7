"""The walkway's top view in rerun (fql.planners.episodes.trace_walk,
fql.views.recording.record_walk): the trace is the world's walk, and the recording logs the
walkway, the moving obstacles, the feet, the footprints and the plans with their replans. No
viewer is spawned."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.env import STANCE_WIDTH, Walkway, simulate_sequence
from fql.model.policy import GreedyPlanner, run_policy
from fql.model.protocols import random_velocity_uniforms
from fql.model.train import train_batch
from fql.model.velocity import ConstantVelocity, NoisyVelocity
from fql.planners.episodes import WalkTrace, trace_walk
from fql.planners.footstep_search import FootstepSearch
from fql.planners.local_global import LocalGlobalPlanner
from fql.views.biped import SUBSTEPS
from fql.views.recording import (
    WALK_ENTITIES,
    plan_footprints,
    read_recording,
    record_walk,
    walk_samples,
)

AROUND = Walkway(obstacle_width=0.6)  # a 1 m long obstacle 0.6 m wide: walked around


def test_the_trace_is_the_world_s_walk_and_its_plans_begin_with_the_step_taken():
    walk = trace_walk(FootstepSearch(), 1.0, ConstantVelocity(0.2), AROUND)
    s = walk.steps
    out, steps = run_policy(FootstepSearch(), 1, 1.0, ConstantVelocity(0.2), PAPER, walkway=AROUND)
    assert walk.outcome == "success" and len(s) == steps[0] and walk.half_width == 1.0
    replay = simulate_sequence(s["step_length"], 0.2, 1.0, laterals=s["lateral"].round(12),
                               walkway=AROUND)
    assert np.allclose(replay["x_rob"], s["x_land"], atol=1e-12)
    assert np.allclose(replay["y_rob"], s["y_land"], atol=1e-12)
    assert replay["outcome"].iloc[-1] == "success" and len(replay) == len(s)
    assert s["side"].tolist() == ["right", "left"] * (len(s) // 2) + ["right"] * (len(s) % 2)
    for r in s.itertuples(index=False):
        assert r.plan and r.plan[0][0] == pytest.approx(r.step_length, abs=1e-12)
        assert r.plan[0][1] == pytest.approx(r.lateral, abs=1e-12)
        side = 1.0 if r.side == "left" else -1.0
        assert plan_footprints(r.x_stance, r.y_stance, side, r.plan[:1])[1] == \
            pytest.approx([r.x_land, r.y_land], abs=1e-12)
    assert s["lateral"].abs().max() > 0.05 and s["y_land"].abs().max() > 0.3  # around it
    assert len(s["plan"].iloc[0]) == len(s)  # the first plan already reached the goal


def test_the_recording_logs_the_top_view(tmp_path):
    walk = trace_walk(FootstepSearch(), 1.0, ConstantVelocity(0.2), AROUND)
    path = record_walk(tmp_path / "walk.rrd", walk, title="around a 1 m obstacle")
    rec = read_recording(path)
    assert set(rec) == set(WALK_ENTITIES)
    k = len(walk.steps)
    boxes = rec["/top/obstacles"]
    assert len(boxes) == k * SUBSTEPS + 1
    # at every double support the rectangle is the world's obstacle at that step's start
    for i, r in enumerate(walk.steps.itertuples(index=False)):
        centre = boxes["Boxes2D:centers"].iloc[i * SUBSTEPS][0]
        half = boxes["Boxes2D:half_sizes"].iloc[i * SUBSTEPS][0]
        assert centre[0] - half[0] == pytest.approx(r.x_obs[0], abs=1e-6)
        assert [2 * h for h in half] == pytest.approx([r.size[0], r.y_high[0] - r.y_low[0]], abs=1e-6)
    goal = rec["/top/goal"]["LineStrips2D:strips"].iloc[0][0]
    first = walk.steps.iloc[0]
    assert goal[0][0] == pytest.approx(first["x_obs"][0] + first["size"][0], abs=1e-6)
    edges = rec["/top/walkway"]["LineStrips2D:strips"].iloc[0]
    assert sorted(e[0][1] for e in edges) == [-1.0, 1.0] and rec["/top/walkway"]["static"].all()
    prints = rec["/top/footprints"]["Points2D:positions"].iloc[-1]
    assert len(prints) == k + 2
    assert prints[-1] == pytest.approx([walk.steps["x_land"].iloc[-1], walk.steps["y_land"].iloc[-1]],
                                       abs=1e-6)
    assert len(rec["/top/replans"]) == k and len(rec["/top/replans"]["LineStrips2D:strips"].iloc[-1]) == k
    feet = rec["/top/feet/right"]["Points2D:positions"]
    assert len(feet) == k * SUBSTEPS + 1 and feet.iloc[SUBSTEPS][0] == pytest.approx([0.5, -0.075])
    assert rec["/events/outcome"]["TextLog:text"].iloc[0][0].startswith("success:")
    assert len(rec["/walk/lateral"].dropna(subset=["Scalars:scalars"])) == k
    samples = walk_samples(walk)
    assert len(samples) == k * SUBSTEPS + 1 and samples["t"].iloc[-1] == k


def test_local_and_global_plans_and_random_velocity_are_traced():
    cfg = PAPER.replace(episodes=300)
    agent = GreedyPlanner(train_batch(cfg, np.array([0.4]), np.array([0]), executor=None).q[0], cfg)
    u = random_velocity_uniforms(PAPER, 1)
    walk = trace_walk(LocalGlobalPlanner({0.4: agent}, FootstepSearch(velocity_margin=0.1)), 1.0,
                      NoisyVelocity(0.1, 0.1), Walkway(obstacle_width=1.2), uniforms=u)
    s = walk.steps
    assert len({v[0] for v in s["v"]}) > 1  # redrawn every step
    for r in s.itertuples(index=False):  # the kept plan begins with the step taken
        assert r.plan[0][0] == pytest.approx(r.step_length, abs=1e-12)
        assert r.plan[0][1] == pytest.approx(r.lateral, abs=1e-12)


class Straight:
    """A planner on the walkway that keeps no plans: the longest straight step."""

    def decide_walk(self, view):
        n = view.rows.size
        return np.full(n, 0.5), np.zeros(n)


def test_a_planner_without_plans_is_recorded_without_them(tmp_path):
    walk = trace_walk(Straight(), 1.0, ConstantVelocity(0.3), AROUND)
    assert walk.outcome == "crash_stance" and walk.steps["plan"].isna().all()
    assert walk.steps["lateral"].abs().max() < 1e-12
    assert walk.steps["y_land"].tolist()[:2] == pytest.approx([-STANCE_WIDTH / 2, STANCE_WIDTH / 2])
    rec = read_recording(record_walk(tmp_path / "straight.rrd", walk))
    assert "/top/plan" not in rec and "/top/replans" not in rec
    assert rec["/events/outcome"]["TextLog:text"].iloc[0][0].startswith("crash_stance:")


def test_bad_walks_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"^walk='str' is invalid: allowed a WalkTrace"):
        record_walk(tmp_path / "x.rrd", "walk")
    walk = trace_walk(Straight(), 1.0, ConstantVelocity(0.3), AROUND)
    empty = WalkTrace(walk.steps.iloc[:0], walk.half_width, walk.outcome)
    with pytest.raises(ValueError, match="is invalid: allowed a WalkTrace of one or more steps"):
        record_walk(tmp_path / "x.rrd", empty)
    assert not (tmp_path / "x.rrd").exists()
