"""The paper's published numbers (fql.studies.paper, docs/model.md §6) and the preset built on them."""

import inspect

from fql.model.config import PAPER
from fql.model.protocols import random_velocity_trials
from fql.studies import paper
from fql.studies.variants import RANDOM_SIZE


def test_the_paper_preset_runs_the_papers_protocol():
    assert PAPER.episodes == paper.TRAINING_EPISODES
    assert PAPER.n_test_velocities == paper.TEST_VELOCITIES
    assert PAPER.obstacle_sizes == paper.TABLE1_SIZES
    trials = inspect.signature(random_velocity_trials).parameters
    assert trials["n_trials"].default == paper.RANDOM_TRIALS
    assert (trials["base"].default, trials["amplitude"].default) == (paper.TABLE3_BASE,
                                                                     paper.TABLE3_AMPLITUDE)
    assert RANDOM_SIZE == paper.TABLE3_SIZE


def test_the_papers_episodes_fit_its_own_ranges():
    assert paper.FIGURE3_SIZE in paper.TABLE1_SUCCESS and paper.TABLE2_SIZE in paper.TABLE1_SUCCESS
    assert len(paper.TABLE2_STEPS) == len(paper.TABLE3_STEPS) == len(paper.TABLE3_V_OBS) == 6
    for s in (*paper.TABLE2_STEPS, *paper.TABLE3_STEPS):
        assert 0.1 <= s <= 0.5  # the range of the paper's candidate actions
    low = paper.TABLE3_BASE - paper.TABLE3_AMPLITUDE
    high = paper.TABLE3_BASE + paper.TABLE3_AMPLITUDE
    assert all(low <= v <= high for v in paper.TABLE3_V_OBS)  # drawn from its stated process
    assert 0 < paper.FIGURE3_THRESHOLD < 0.4 and 0 < paper.RANDOM_SUCCESS < 100
