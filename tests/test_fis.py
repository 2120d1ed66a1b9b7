"""Fuzzy inference (docs/model.md §3): strong partitions and rule strengths (eq. 2)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fql.model import reference
from fql.model.config import PAPER
from fql.model.fis import RuleBase, StrongPartition, paper_rule_base

FAST = settings(max_examples=60, deadline=None)

floats = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
inputs = st.one_of(floats, st.sampled_from([float("inf"), float("-inf")]))


@st.composite
def uniform_partitions(draw):
    low = draw(st.floats(min_value=-10, max_value=10, allow_nan=False))
    width = draw(st.floats(min_value=1e-3, max_value=10))
    n = draw(st.integers(min_value=2, max_value=15))
    return StrongPartition.uniform(low, low + width, n)


@st.composite
def irregular_partitions(draw):
    n = draw(st.integers(min_value=2, max_value=10))
    steps = draw(arrays(float, n - 1, elements=st.floats(min_value=1e-2, max_value=5)))
    low = draw(st.floats(min_value=-10, max_value=10, allow_nan=False))
    return StrongPartition(low + np.concatenate([[0.0], np.cumsum(steps)]))


partitions = st.one_of(uniform_partitions(), irregular_partitions())


def triangle(x, centres):
    """Direct triangle formula with shoulders (the definition, written out)."""
    c = np.asarray(centres)
    x = min(max(x, c[0]), c[-1])
    mu = np.zeros(c.size)
    for j in range(c.size):
        if j > 0 and c[j - 1] <= x <= c[j]:
            mu[j] = (x - c[j - 1]) / (c[j] - c[j - 1])
        if j + 1 < c.size and c[j] <= x <= c[j + 1]:
            mu[j] = max(mu[j], (c[j + 1] - x) / (c[j + 1] - c[j]))
    return mu


@FAST
@given(p=partitions, xs=st.lists(inputs, min_size=1, max_size=20))
def test_strong_partition_sums_to_one_and_lies_in_unit_interval(p, xs):
    mu = p.memberships(np.array(xs))
    assert mu.shape == (len(xs), p.n_sets)
    assert np.all(mu >= 0.0) and np.all(mu <= 1.0)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert np.all(np.count_nonzero(mu, axis=1) <= 2)
    for x, m in zip(xs, mu, strict=True):
        np.testing.assert_allclose(m, triangle(x, p.centres), rtol=0, atol=1e-9)


def test_shoulders_and_centres():
    p = StrongPartition.uniform(0.0, 0.4, 6)  # centres 0, 0.08, ..., 0.4
    np.testing.assert_allclose(p.centres, [0, 0.08, 0.16, 0.24, 0.32, 0.4])
    assert p.memberships(np.array([-5.0]))[0].tolist() == [1, 0, 0, 0, 0, 0]
    assert p.memberships(np.array([7.0]))[0].tolist() == [0, 0, 0, 0, 0, 1]
    np.testing.assert_allclose(p.memberships(np.array([0.16]))[0], [0, 0, 1, 0, 0, 0], atol=1e-12)
    # 0.12 is half-way between 0.08 and 0.16
    np.testing.assert_allclose(p.memberships(np.array([0.12]))[0], [0, 0.5, 0.5, 0, 0, 0], atol=1e-12)


def test_partition_validation():
    for bad in ([0.0], [0.0, 0.0], [0.0, 1.0, 0.5], [0.0, float("nan")]):
        with pytest.raises(ValueError, match="centres"):
            StrongPartition(bad)
    with pytest.raises(ValueError, match="n_sets"):
        StrongPartition.uniform(0, 1, 1)
    with pytest.raises(ValueError, match="partitions"):
        RuleBase([])
    with pytest.raises(ValueError, match="columns has 1 arrays"):
        paper_rule_base().fire_columns(np.array([0.1]))


def test_eq2_rule_strengths_by_hand():
    # v = 0.1 lies between the centres 0.08 (set 1) and 0.16 (set 2): w = 0.02/0.08 = 0.25,
    #   mu_v1 = 0.75, mu_v2 = 0.25;
    # d = 0.6 lies between 0.5 (set 2) and 0.75 (set 3): w = 0.1/0.25 = 0.4, mu_d2 = 0.6, mu_d3 = 0.4.
    # Rule k = i_v * 11 + i_d: 13 -> 0.75*0.6 = 0.45, 14 -> 0.75*0.4 = 0.30,
    #                          24 -> 0.25*0.6 = 0.15, 25 -> 0.25*0.4 = 0.10   (sum 1).
    rb = paper_rule_base()
    rules, alpha = rb.fire(np.array([[0.1, 0.6]]))  # inputs in rule order (v_obs, d_obs)
    assert rules[0].tolist() == [13, 14, 24, 25]
    np.testing.assert_allclose(alpha[0], [0.45, 0.30, 0.15, 0.10], rtol=0, atol=1e-12)
    dense = rb.strengths(np.array([[0.1, 0.6]]))[0]
    assert np.count_nonzero(dense) == 4 and dense[[13, 14, 24, 25]] == pytest.approx(alpha[0])
    # the plain-Python reference gives the same pairs
    ref = reference.firing(PAPER, 0.6, 0.1)
    assert [k for k, _ in ref] == [13, 14, 24, 25]
    np.testing.assert_allclose([a for _, a in ref], [0.45, 0.30, 0.15, 0.10], atol=1e-12)


@st.composite
def rule_bases(draw, max_inputs=3):
    n_in = draw(st.integers(min_value=1, max_value=max_inputs))
    return RuleBase([draw(partitions) for _ in range(n_in)])


@FAST
@given(rb=rule_bases(), data=st.data())
def test_rule_strengths_sum_to_one_and_fire_agrees_with_dense(rb, data):
    batch = data.draw(st.integers(min_value=1, max_value=8))
    x = np.array([[data.draw(inputs) for _ in range(rb.n_inputs)] for _ in range(batch)])
    rules, alpha = rb.fire(x)
    assert rules.shape == alpha.shape == (batch, 2 ** rb.n_inputs)
    assert np.all(np.diff(rules, axis=1) > 0)  # distinct and ascending
    assert np.all((rules >= 0) & (rules < rb.n_rules))
    np.testing.assert_allclose(alpha.sum(axis=1), 1.0, atol=1e-12)
    dense = rb.strengths(x)
    assert dense.shape == (batch, rb.n_rules)
    np.testing.assert_allclose(dense.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(np.count_nonzero(dense, axis=1) <= 2 ** rb.n_inputs)
    assert np.all(dense >= 0) and np.all(dense <= 1)
    # eq. (2): strength of rule (j_1, ..., j_n) = product of memberships, row-major rule index
    mus = [p.memberships(x[:, j]) for j, p in enumerate(rb.partitions)]
    for b in range(batch):
        outer = mus[0][b]
        for m in mus[1:]:
            outer = np.multiply.outer(outer, m[b])
        np.testing.assert_allclose(dense[b], outer.ravel(), atol=1e-12)
    # fire_columns is the same thing, corner-major
    r2, a2 = rb.fire_columns(*(x[:, j] for j in range(rb.n_inputs)))
    np.testing.assert_array_equal(r2.T, rules)
    np.testing.assert_array_equal(a2.T, alpha)


def test_three_input_rule_base_by_hand():
    rb = RuleBase([StrongPartition.uniform(0, 1, 3), StrongPartition.uniform(0, 2, 3),
                   StrongPartition.uniform(0, 4, 5)])
    assert rb.n_rules == 45 and rb.n_firing == 8
    # x = (0.25, 1.5, 2.5): first input sets 0/1 with 0.5/0.5; second sets 1/2 with 0.5/0.5;
    # third between centres 2 and 3 with 0.5/0.5 -> 8 rules of 1/8 each.
    # rule index = i1 * 15 + i2 * 5 + i3
    rules, alpha = rb.fire(np.array([[0.25, 1.5, 2.5]]))
    expected = sorted(a * 15 + b * 5 + c for a in (0, 1) for b in (1, 2) for c in (2, 3))
    assert rules[0].tolist() == expected
    np.testing.assert_allclose(alpha[0], 0.125, atol=1e-15)
    # x = (1.0, 0.25, 0.0): input 1 at its top centre (set 2); input 2 (centres 0, 1, 2) at 0.25:
    # 0.75/0.25 on sets 0/1;
    # input 3 at centre 0 -> rule 2*15 + 0*5 + 0 = 30 gets 0.75, rule 2*15 + 1*5 + 0 = 35 gets 0.25
    dense = rb.strengths(np.array([[1.0, 0.25, 0.0]]))[0]
    assert np.flatnonzero(dense).tolist() == [30, 35]
    np.testing.assert_allclose(dense[[30, 35]], [0.75, 0.25], atol=1e-15)


def test_paper_rule_base_shape():
    rb = paper_rule_base()
    assert rb.shape == (6, 11) and rb.n_rules == 66 and rb.n_firing == 4
    np.testing.assert_allclose(rb.partitions[1].centres, np.arange(11) * 0.25, atol=1e-12)
