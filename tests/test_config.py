"""The configuration object: paper preset, validation of every field."""

import dataclasses

import numpy as np
import pytest

from fql.model.config import PAPER, FQLConfig
from fql.model.env import check_obstacle_size


def test_paper_preset():
    c = FQLConfig()
    assert c == PAPER
    assert (c.v_sets, c.v_range, c.d_sets, c.d_range) == (6, (0.0, 0.4), 11, (0.0, 2.5))
    assert c.actions == (0.1, 0.2, 0.3, 0.4, 0.5)
    assert (c.p_eps, c.eps_reading, c.beta, c.gamma, c.terminal_bootstrap) == (0.1, "greedy", 0.1, 0.8,
                                                                                False)
    assert (c.episodes, c.train_v_low, c.train_v_high, c.initial_distance) == (10_000, 0.0, 0.4, 2.5)
    assert c.obstacle_sizes == (0.1, 0.2, 0.3, 0.4) and c.n_seeds == 30
    assert (c.n_test_velocities, c.test_v_low, c.test_v_high) == (1000, 0.0, 0.4)
    assert c.n_rules == 66


def test_p_greedy_for_both_readings():
    assert PAPER.p_greedy == 0.1  # the paper: P_eps is the probability of the greedy choice
    assert PAPER.replace(eps_reading="explore").p_greedy == pytest.approx(0.9)
    assert PAPER.replace(p_eps=0.3, eps_reading="explore").p_greedy == pytest.approx(0.7)


def test_frozen_and_replace():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER.gamma = 0.5
    c = PAPER.replace(gamma=0.5, actions=[0.1, 0.5])
    assert c.gamma == 0.5 and c.actions == (0.1, 0.5) and PAPER.gamma == 0.8
    with pytest.raises(ValueError, match="unknown configuration field.*gammma"):
        PAPER.replace(gammma=0.5)


def test_dict_round_trip_and_hash():
    d = PAPER.to_dict()
    assert FQLConfig.from_dict(d) == PAPER
    assert PAPER.learner_hash() == FQLConfig().learner_hash()
    assert PAPER.replace(gamma=0.7).learner_hash() != PAPER.learner_hash()
    # test-protocol fields do not change what a trained agent is
    assert PAPER.replace(n_test_velocities=10).learner_hash() == PAPER.learner_hash()
    with pytest.raises(ValueError, match="unknown configuration field"):
        FQLConfig.from_dict({**d, "colour": "red"})


@pytest.mark.parametrize("d", [None, [("gamma", 0.5)], "gamma=0.5"])
def test_from_dict_refuses_what_is_not_a_dict(d):
    # None raised "'NoneType' object is not iterable"; a list of pairs named its items as fields
    with pytest.raises(ValueError, match=r"^d=.* is invalid: allowed a dict of configuration"):
        FQLConfig.from_dict(d)


def test_numbers_given_as_int_or_float_are_the_same_configuration():
    a, b = PAPER.replace(gamma=1, beta=1, p_eps=0), PAPER.replace(gamma=1.0, beta=1.0, p_eps=0.0)
    assert a == b and a.learner_hash() == b.learner_hash()
    # numpy scalars (e.g. from a grid of values) are the same configuration too
    c = PAPER.replace(gamma=np.float32(0.5), seed=np.int64(3), d_sets=np.int32(11))
    assert c == PAPER.replace(gamma=float(np.float32(0.5)), seed=3)
    assert type(c.seed) is int and type(c.gamma) is float and c.learner_hash()


# (field, bad value, text the message must contain: the allowed range)
INVALID = [
    ("obstacle_sizes", (0.0,), "(0, 0.4]"),
    ("obstacle_sizes", (0.1, 0.41), "(0, 0.4]"),
    ("obstacle_sizes", (-0.1,), "(0, 0.4]"),
    ("obstacle_sizes", (), "1 to 100"),
    ("obstacle_sizes", (float("nan"),), "(0, 0.4]"),
    ("train_v_low", -0.1, ">= 0"),
    ("train_v_high", -0.1, "train_v_low"),      # lower > upper (0 > -0.1)
    ("test_v_low", -0.01, ">= 0"),
    ("test_v_high", -0.2, "test_v_low"),
    ("episodes", 0, "[1, 10000000]"),
    ("episodes", -5, "[1, 10000000]"),
    ("p_eps", -0.1, "[0, 1]"),
    ("p_eps", 1.1, "[0, 1]"),
    ("p_eps", float("nan"), "finite"),
    ("beta", 0.0, "(0, 1]"),
    ("beta", 1.5, "(0, 1]"),
    ("beta", -0.1, "(0, 1]"),
    ("gamma", -0.1, "[0, 1]"),
    ("gamma", 1.01, "[0, 1]"),
    ("gamma", float("inf"), "finite"),
    ("v_sets", 1, "[2, 1000]"),
    ("d_sets", 1, "[2, 1000]"),
    ("d_sets", 0, "[2, 1000]"),
    ("actions", (0.05, 0.2), "[0.1, 0.5]"),
    ("actions", (0.1, 0.6), "[0.1, 0.5]"),
    ("actions", (), "[0.1, 0.5]"),
    ("v_range", (0.4, 0.0), "low < high"),
    ("v_range", (-0.1, 0.4), "0 <= low"),
    ("v_range", (0.0, 0.2, 0.4), "(low, high)"),
    ("d_range", (1.0, 1.0), "low < high"),
    ("d_range", (0.0, float("inf")), "(low, high)"),
    ("eps_reading", "exploit", "greedy"),
    ("initial_distance", 0.0, "> 0"),
    ("max_steps", 0, "[1, 10000]"),
    ("n_seeds", 0, "[1, 10000]"),
    ("n_test_velocities", 0, "[1, 1000000]"),
    ("seed", -1, "[0, "),
    # wrong types
    ("v_sets", 6.0, "integer"),
    ("d_sets", "11", "integer"),
    ("episodes", 1e4, "integer"),
    ("episodes", True, "integer"),
    ("seed", 1.5, "integer"),
    ("p_eps", "0.1", "number"),
    ("beta", None, "number"),
    ("gamma", True, "number"),
    ("terminal_bootstrap", 1, "True or False"),
    ("eps_reading", 1, "greedy"),
    ("actions", 0.3, "sequence"),
    ("actions", ("a", "b"), "sequence"),
    ("obstacle_sizes", 0.2, "sequence"),
    ("v_range", None, "sequence"),
    ("train_v_high", "0.4", "number"),
]


@pytest.mark.parametrize("field, value, allowed", INVALID,
                         ids=[f"{f}={v!r}" for f, v, _ in INVALID])
def test_every_invalid_field_raises_naming_field_value_and_range(field, value, allowed):
    with pytest.raises(ValueError) as err:
        FQLConfig(**{field: value})
    msg = str(err.value)
    assert msg.startswith(f"{field}="), msg
    assert allowed in msg, msg
    assert "allowed" in msg
    with pytest.raises(ValueError, match=f"^{field}="):
        PAPER.replace(**{field: value})


def test_velocity_bounds_lower_above_upper():
    with pytest.raises(ValueError, match=r"train_v_high=0.1 .*>= train_v_low=0.2"):
        FQLConfig(train_v_low=0.2, train_v_high=0.1)
    FQLConfig(train_v_low=0.2, train_v_high=0.2)  # a single velocity is allowed


@pytest.mark.parametrize("size", [0.0, -0.1, 0.400001, float("nan"), "0.2", True])
def test_check_obstacle_size_rejects(size):
    with pytest.raises(ValueError, match=r"obstacle_size=.*\(0, 0.4\]"):
        check_obstacle_size(size)


def test_check_obstacle_size_accepts_edges():
    assert check_obstacle_size(0.4) == 0.4 and check_obstacle_size(1e-6) == 1e-6


def test_valid_non_default_configurations():
    c = FQLConfig(v_sets=2, d_sets=2, actions=(0.1,), p_eps=0.0, beta=1.0, gamma=0.0,
                  episodes=1, obstacle_sizes=(0.4,), max_steps=1)
    assert c.n_rules == 4
    assert FQLConfig(gamma=1.0, p_eps=1.0).gamma == 1.0
