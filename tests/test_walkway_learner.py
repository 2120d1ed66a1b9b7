"""The learner on the walkway (docs/model.md §9.9): the one FQL with a lateral input and a
lateral output as options, its compiled loop against the numpy trainer, and the sagittal
learner as its case of a full-width obstacle."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.train import train_batch, train_batch_numpy

LATERALS = (-0.1, 0.0, 0.1, 0.2, 0.3)
BASE = PAPER.replace(episodes=300, p_greedy_final=1.0, p_eps=0.7)
SIZES, SEEDS = np.array([0.3, 1.0, 1.5]), np.array([0, 1, 2])


def test_full_width_walkway_trains_the_sagittal_agents_bit_for_bit():
    sagittal = train_batch(BASE, SIZES[:1].repeat(2), SEEDS[:2], 100, executor=None)
    walk = BASE.replace(obstacle_width=2.0)
    for engine in (train_batch, train_batch_numpy):
        kw = {"executor": None} if engine is train_batch else {}
        got = engine(walk, SIZES[:1].repeat(2), SEEDS[:2], 100, **kw)
        assert np.array_equal(got.q, sagittal.q)
        assert np.array_equal(got.snapshots, sagittal.snapshots)
        assert np.array_equal(got.td_abs, sagittal.td_abs)


@pytest.mark.parametrize("options", [
    {"obstacle_width": 2.0},
    {"obstacle_width": 0.6, "laterals": LATERALS},
    {"obstacle_width": 0.6, "lateral_sets": 5, "laterals": LATERALS,
     "duration_choice": "independent", "d_sets": 21},
    {"obstacle_width": 1.2, "lateral_sets": 7, "laterals": LATERALS, "train_noise": 0.1,
     "train_v_low": 0.1, "train_v_high": 0.1, "beta_final": 0.05},
    {"obstacle_width": 0.2, "lateral_sets": 3, "laterals": (0.0, 0.3), "q_init": 0.5,
     "terminal_bootstrap": True, "max_steps": 7},
])
def test_compiled_walkway_loop_equals_the_numpy_trainer(options):
    cfg = BASE.replace(**options)
    a = train_batch(cfg, SIZES, SEEDS, 100, executor=None)
    b = train_batch_numpy(cfg, SIZES, SEEDS, 100)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.snapshots, b.snapshots)
    assert np.array_equal(a.td_abs, b.td_abs) and np.array_equal(a.steps, b.steps)


def test_walkway_options_are_checked():
    with pytest.raises(ValueError, match="laterals=.* is invalid"):
        PAPER.replace(laterals=(0.0, 0.1), durations=(0.8, 1.2))
    with pytest.raises(ValueError, match="d_obs_side='far' is invalid"):
        PAPER.replace(obstacle_width=0.6, d_obs_side="far")
    with pytest.raises(ValueError, match="trace_lambda=0.5 is invalid"):
        PAPER.replace(obstacle_width=0.6, trace_lambda=0.5)
    with pytest.raises(ValueError, match="obstacle_sizes=1.0 is invalid"):
        PAPER.replace(obstacle_sizes=(1.0,))
    with pytest.raises(ValueError, match="lateral_sets=1 is invalid"):
        PAPER.replace(lateral_sets=1)
    with pytest.raises(ValueError, match="laterals=.* is invalid"):
        PAPER.replace(laterals=(0.2, 0.1))
    cfg = PAPER.replace(obstacle_width=0.6, lateral_sets=7, laterals=LATERALS,
                        obstacle_sizes=(1.0, 1.5))
    assert cfg.n_rules == 6 * 11 * 7 and cfg.q_width == 25 and cfg.n_firing == 8
    assert PAPER.learner_dict() == type(PAPER)().learner_dict()  # the paper's keys stay put
    assert "obstacle_width" not in PAPER.learner_dict()
