"""Rerun recordings of episodes with step durations (notebook 12): read back with the pinned
rerun-sdk and compared with the replayed sequence."""

import os

import numpy as np
import pytest

os.environ["RERUN_ANALYTICS"] = "false"

from fql.model.config import FQLConfig  # noqa: E402
from fql.model.timed import simulate_timed_sequence  # noqa: E402
from fql.views import recording as rec  # noqa: E402
from fql.views.plot_durations import SAMPLES_PER_STEP, record_timed_episode  # noqa: E402

PLANNER = {"/planner/step_length", "/planner/d_obs", "/planner/duration", "/planner/v_obs",
           "/planner/reward"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Six steps of unequal durations over a 0.2 m obstacle at 0.1 m/s, as the study traces
    them (``d_obs`` the gap before the step, ``v_obs`` the velocity seen before it)."""
    cfg = FQLConfig()
    tr = simulate_timed_sequence([0.5, 0.26, 0.37, 0.24, 0.38, 0.49],
                                 [1.0, 0.92, 1.26, 1.05, 0.93, 0.68], 0.1, 0.2)
    tr = tr.drop(columns="d_obs").rename(columns={"d_before": "d_obs"})
    tr.insert(3, "v_obs", 0.1)
    path = record_timed_episode(tmp_path_factory.mktemp("rerun") / "timed.rrd", tr, cfg, 0.2,
                                "timed example")
    return tr, path


def test_the_sequence_is_a_success_with_real_step_times(recorded):
    tr, _ = recorded
    assert tr["outcome"].iloc[-1] == "success" and (tr["outcome"].iloc[:-1] == "running").all()
    np.testing.assert_allclose(tr["t_end"].iloc[-1], 1.0 + 0.92 + 1.26 + 1.05 + 0.93 + 0.68, atol=1e-12)


def test_each_step_is_logged_when_it_starts_on_the_time_timeline(recorded):
    tr, path = recorded
    data = rec.read_recording(path)
    assert PLANNER <= set(data)
    for ent, col in (("step_length", "step_length"), ("duration", "duration"), ("d_obs", "d_obs")):
        df = data[f"/planner/{ent}"]
        df = df[~df["static"]]
        np.testing.assert_array_equal([v[0] for v in df["Scalars:scalars"]], tr[col].to_numpy())
        np.testing.assert_allclose(df["time"], tr["t_start"], atol=1e-9)  # not the step number
    steps = data["/events/steps"]
    assert steps["step"].tolist() == tr["step"].tolist()
    # the obstacle is sampled within each step and ends it where the replay puts it
    obstacle = data["/world/obstacle"]
    assert len(obstacle) == len(tr) * (SAMPLES_PER_STEP + 1)
    ends = obstacle.groupby("step").tail(1)
    np.testing.assert_allclose(ends["time"], tr["t_end"], atol=1e-9)


def test_the_blueprint_frames_the_walk_and_plots_every_planner_series(recorded):
    _, path = recorded
    bp = rec.read_blueprint(path)
    views = {p: c for p, c in bp.items() if p.startswith("/view/")
             and "ViewBlueprint:class_identifier" in c}
    kinds = {}
    for p, c in views.items():
        kinds.setdefault(c["ViewBlueprint:class_identifier"][0], []).append(
            (p, c["ViewBlueprint:space_origin"][0], bp[f"{p}/ViewContents"]["ViewContents:query"]))
    ((world, origin, query),) = kinds["2D"]
    assert (origin, query) == ("/", ["/world/**"])
    bounds = [c for p, c in bp.items() if p.startswith(world) and "VisualBounds2D" in str(c)]
    assert bounds, "the side view has visual bounds (framed on the walk, not auto-fitted)"
    assert {q for _, _, qs in kinds["TimeSeries"] for q in qs} == PLANNER
    assert bp["/time_panel"]["TimePanelBlueprint:timeline"] == ["time"]
