"""Fuzzy Q-learning (docs/model.md §4): eqs. (3)-(7) against numbers worked by hand, with one
output and with two (the duration, chosen jointly or from a table of its own, §4.2)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fql.model.agent import BatchFQL, pick_tied
from fql.model.config import PAPER

# The state of test_fis.test_eq2_rule_strengths_by_hand: v = 0.1, d = 0.6 fires rules
# 13, 14, 24, 25 with alpha 0.45, 0.30, 0.15, 0.10.
RULES = [13, 14, 24, 25]
ALPHA = [0.45, 0.30, 0.15, 0.10]


def hand_agent(config=PAPER):
    agent = BatchFQL(config, 1)
    agent.q[0, 13, :5] = [0.0, 0.0, 0.0, 0.0, 2.0]    # best: action 4 (0.5 m)
    agent.q[0, 14, :5] = [0.0, 0.0, 0.0, -1.0, 0.5]
    agent.q[0, 24, :5] = [0.0, 1.0, 1.0, 0.0, 0.0]    # tie between actions 1 and 2
    agent.q[0, 25, :5] = [0.5, 0.0, 0.0, 0.0, 0.0]
    # next state (d = 1.0, v = 0.2): v half-way between 0.16 (set 2) and 0.24 (set 3); d = 1.0 is
    # the centre of set 4 -> rules 26 and 37 with 0.5 each (27 and 38 fire with strength 0)
    agent.q[0, 26, :5] = [1.0, 0.0, 0.0, 0.0, 0.0]
    agent.q[0, 37, :5] = [0.0, 0.0, 3.0, 0.0, 0.0]
    agent.q[0, 27, :5] = [9.0, 9.0, 9.0, 9.0, 9.0]
    agent.q[0, 38, :5] = [9.0, 9.0, 9.0, 9.0, 9.0]
    return agent


def col(values):
    return np.array(values, dtype=float)[:, None]


# forced draws (paper reading: greedy iff u_explore < P_eps = 0.1):
# rule 13 greedy (0.05) -> action 4; rule 14 random (0.5) with u_action 0.7 -> floor(3.5) = 3;
# rule 24 greedy (0.0) with u_tie 0.6 -> ties {1, 2}, floor(0.6 * 2) = 1 -> second tie = action 2;
# rule 25 random (0.99) with u_action 0.0 -> action 0.
U_EXPLORE = col([0.05, 0.5, 0.0, 0.99])
U_ACTION = col([0.3, 0.7, 0.3, 0.0])
U_TIE = col([0.0, 0.0, 0.6, 0.0])


def draws(*rows, tail=3):
    """A step's draws ``(k, 1)``: the given blocks of ``R`` rows, then the velocity and reset."""
    return np.vstack([*rows, np.zeros((tail, 1))])


U = draws(U_EXPLORE, U_ACTION, U_TIE)


def test_observe_gives_eq2_strengths():
    agent = hand_agent()
    rules, alpha = agent.observe(np.array([0.6]), np.array([0.1]))
    assert rules[:, 0].tolist() == RULES
    np.testing.assert_allclose(alpha[:, 0], ALPHA, atol=1e-12)
    rules, alpha = agent.observe(np.array([1.0]), np.array([0.2]))
    assert rules[:, 0].tolist() == [26, 27, 37, 38]
    np.testing.assert_allclose(alpha[:, 0], [0.5, 0.0, 0.5, 0.0], atol=1e-12)


def test_eq3_eq4_global_action_and_q():
    agent = hand_agent()
    rules, alpha = agent.observe(np.array([0.6]), np.array([0.1]))
    (local,), y, t, q = agent.act(rules, alpha, U)
    assert local[:, 0].tolist() == [4, 3, 2, 0] and t == 1.0  # 1-s steps: no duration output
    # eq. (3): Y = 0.45*0.5 + 0.30*0.4 + 0.15*0.3 + 0.10*0.1 = 0.225 + 0.12 + 0.045 + 0.01 = 0.4
    assert y[0] == pytest.approx(0.4, abs=1e-12)
    # eq. (4): Q = 0.45*2 + 0.30*(-1) + 0.15*1 + 0.10*0.5 = 0.9 - 0.3 + 0.15 + 0.05 = 0.8
    assert q[0] == pytest.approx(0.8, abs=1e-12)


def test_eps_readings():
    # "explore" reading with p_eps = 0.1: greedy iff u_explore < 0.9. Same draws:
    # rule 13 (0.05) greedy -> 4; rule 14 (0.5) greedy -> 4 (q = 0.5); rule 24 (0.0) greedy, tie -> 2;
    # rule 25 (0.99) random, u_action 0.0 -> 0.
    agent = hand_agent(PAPER.replace(eps_reading="explore"))
    rules, alpha = agent.observe(np.array([0.6]), np.array([0.1]))
    (local,), y, _, q = agent.act(rules, alpha, U)
    assert local[:, 0].tolist() == [4, 4, 2, 0]
    # Y = 0.225 + 0.30*0.5 + 0.045 + 0.01 = 0.43; Q = 0.9 + 0.30*0.5 + 0.15 + 0.05 = 1.25
    assert y[0] == pytest.approx(0.43, abs=1e-12) and q[0] == pytest.approx(1.25, abs=1e-12)
    # p_eps = 1 in the paper reading: always greedy; p_eps = 0: never
    always = hand_agent(PAPER.replace(p_eps=1.0))
    (local,), _, _, _ = always.act(rules, alpha, U)
    assert local[:, 0].tolist() == [4, 4, 2, 0]
    never = hand_agent(PAPER.replace(p_eps=0.0))
    (local,), _, _, _ = never.act(rules, alpha, draws(np.zeros((4, 1)), U_ACTION, U_TIE))
    assert local[:, 0].tolist() == [1, 3, 1, 0]  # floor(5 u_action): 1.5, 3.5, 1.5, 0


def test_eq6_next_value():
    agent = hand_agent()
    rules, alpha = agent.observe(np.array([1.0]), np.array([0.2]))
    # V(t+1) = 0.5 * max q_26 + 0.5 * max q_37 + 0 * (9 + 9) = 0.5 * 1 + 0.5 * 3 = 2.0
    assert agent.value(rules, alpha)[0] == pytest.approx(2.0, abs=1e-12)


@pytest.mark.parametrize("terminal, bootstrap, td", [
    (False, False, 1.8),  # r + gamma V - Q = 1 + 0.8*2 - 0.8 = 1.8
    (True, False, 0.2),   # V(t+1) = 0 at the end of an episode: 1 - 0.8 = 0.2
    (True, True, 1.8),    # terminal_bootstrap keeps V(t+1)
])
def test_eq5_eq7_update_of_exactly_the_chosen_cells(terminal, bootstrap, td):
    agent = hand_agent(PAPER.replace(terminal_bootstrap=bootstrap))
    before = agent.q.copy()
    rules, alpha = agent.observe(np.array([0.6]), np.array([0.1]))
    local, _, _, q = agent.act(rules, alpha, U)
    r2, a2 = agent.observe(np.array([1.0]), np.array([0.2]))
    v_next = agent.value(r2, a2)
    got = agent.learn(rules, alpha, local, q, np.array([1.0]), v_next, np.array([terminal]),
                      np.array([True]))
    assert got[0] == pytest.approx(td, abs=1e-12)
    dq = 0.1 * td  # eq. (5), beta = 0.1
    expected = before.copy()
    # eq. (7): q_k^l += dQ * alpha_k for the chosen (k, l) only
    for k, l_, a in zip(RULES, [4, 3, 2, 0], ALPHA, strict=True):
        expected[0, k, l_] += dq * a
    np.testing.assert_allclose(agent.q, expected, rtol=0, atol=1e-12)
    changed = np.argwhere(agent.q != before)
    assert sorted(map(tuple, changed[:, 1:].tolist())) == [(13, 4), (14, 3), (24, 2), (25, 0)]
    if td == 1.8:  # dQ = 0.18: 2 + 0.081, -1 + 0.054, 1 + 0.027, 0.5 + 0.018
        np.testing.assert_allclose(agent.q[0, RULES, [4, 3, 2, 0]], [2.081, -0.946, 1.027, 0.518],
                                   atol=1e-12)


def test_learn_leaves_inactive_agents_alone_and_agents_apart():
    cfg = PAPER.replace(gamma=0.5, beta=0.5)
    agent = BatchFQL(cfg, 3)
    rules, alpha = agent.observe(np.array([0.6, 0.6, 0.6]), np.array([0.1, 0.1, 0.1]))
    local, y, _, q = agent.act(rules, alpha, np.zeros((15, 3)))
    agent.learn(rules, alpha, local, q, np.array([2.0, -2.0, 2.0]), np.zeros(3),
                np.array([True, True, True]), np.array([True, True, False]))
    # dQ = 0.5 * (r - 0): +1 for agent 0, -1 for agent 1, nothing for agent 2 (inactive)
    np.testing.assert_allclose(agent.q[0, RULES, 0], ALPHA, atol=1e-12)
    np.testing.assert_allclose(agent.q[1, RULES, 0], -np.array(ALPHA), atol=1e-12)
    assert not agent.q[2].any()
    assert np.count_nonzero(agent.q) == 8


@pytest.mark.parametrize("n", [0, -1, 2.0, True])
def test_n_agents_is_validated(n):
    with pytest.raises(ValueError, match="n_agents="):
        BatchFQL(PAPER, n)


def test_greedy_steps_first_best_on_ties():
    agent = hand_agent()
    steps = agent.greedy_steps()[0]
    assert steps[13] == 0.5 and steps[24] == 0.2 and steps[0] == 0.1


# ---- two outputs: the step's length and its duration (docs/model.md §4.2) -------------------
TWO = (0.8, 1.2)  # s, two candidate durations


def test_joint_choice_eq3_per_component_over_the_pairs():
    # pair i_s * 2 + i_T: rule 13 greedy -> pair 9 (0.5 m, 1.2 s); rule 14 random, floor(10 *
    # 0.7) = 7 -> (0.4 m, 1.2 s); rule 24 greedy, tie between pairs 2 and 3, u_tie 0.6 -> pair 3
    # (0.2 m, 1.2 s); rule 25 random, u 0 -> pair 0 (0.1 m, 0.8 s)
    agent = BatchFQL(PAPER.replace(durations=TWO), 1)
    assert agent.q.shape == (1, 66, 10)
    agent.q[0, 13, 9], agent.q[0, 24, [2, 3]] = 2.0, 1.0
    rules, alpha = agent.observe(np.array([0.6]), np.array([0.1]))
    (local,), y, t, q = agent.act(rules, alpha, U)
    assert local[:, 0].tolist() == [9, 7, 3, 0]
    # Y = 0.45*0.5 + 0.30*0.4 + 0.15*0.2 + 0.10*0.1 = 0.385; T = 1 + 0.45*0.2 + 0.30*0.2 +
    # 0.15*0.2 - 0.10*0.2 = 1.16; Q = 0.45*2 + 0.15*1 = 1.05
    assert y[0] == pytest.approx(0.385, abs=1e-12) and t[0] == pytest.approx(1.16, abs=1e-12)
    assert q[0] == pytest.approx(1.05, abs=1e-12)
    s = agent.greedy_steps()[0]
    assert s.shape == (66, 2) and s[13].tolist() == [0.5, 1.2] and s[24].tolist() == [0.2, 0.8]


def test_independent_choice_two_tables_one_td_error():
    # the length table as the one-output hand agent; the duration table (columns 5, 6 = 0.8,
    # 1.2 s): rule 13 greedy -> 1.2; rule 14 random, u 0 -> 0.8; rule 24 random, floor(2 * 0.6)
    # = 1 -> 1.2; rule 25 greedy -> 1.2
    agent = hand_agent(PAPER.replace(durations=TWO, duration_choice="independent"))
    assert agent.q.shape == (1, 66, 7)
    agent.q[0, [13, 14, 25], [6, 5, 6]] = 1.0
    agent.q[0, 26, 5] = 2.0
    before = agent.q.copy()
    rules, alpha = agent.observe(np.array([0.6]), np.array([0.1]))
    u = draws(U_EXPLORE, U_ACTION, U_TIE, col([0.05, 0.5, 0.99, 0.0]), col([0.0, 0.0, 0.6, 0.0]),
              np.zeros((4, 1)))
    local, y, t, q = agent.act(rules, alpha, u)
    assert local[0][:, 0].tolist() == [4, 3, 2, 0] and local[1][:, 0].tolist() == [6, 5, 6, 6]
    # T = 1 + 0.45*0.2 - 0.30*0.2 + 0.15*0.2 + 0.10*0.2 = 1.08; Q = (0.8 + 0.85) / 2 = 0.825
    assert y[0] == pytest.approx(0.4, abs=1e-12) and t[0] == pytest.approx(1.08, abs=1e-12)
    assert q[0] == pytest.approx(0.825, abs=1e-12)
    r2, a2 = agent.observe(np.array([1.0]), np.array([0.2]))
    v_next = agent.value(r2, a2)  # (0.5 * 1 + 0.5 * 3 + 0.5 * 2 + 0.5 * 0) / 2 = 1.5
    assert v_next[0] == pytest.approx(1.5, abs=1e-12)
    td = agent.learn(rules, alpha, local, q, np.array([1.0]), v_next, np.array([False]),
                     np.array([True]))
    assert td[0] == pytest.approx(1.0 + 0.8 * 1.5 - 0.825, abs=1e-12)
    changed = sorted(map(tuple, np.argwhere(agent.q != before)[:, 1:].tolist()))
    assert changed == [(13, 4), (13, 6), (14, 3), (14, 5), (24, 2), (24, 6), (25, 0), (25, 6)]
    np.testing.assert_allclose(agent.q[0, 13, 6] - before[0, 13, 6], 0.1 * td[0] * 0.45, atol=1e-15)
    s = agent.greedy_steps()[0]
    assert s[13].tolist() == [0.5, 1.2] and s[14].tolist() == [0.5, 0.8] and s[0].tolist() == [0.1, 0.8]


@settings(max_examples=80, deadline=None)
@given(rows=st.lists(st.lists(st.booleans(), min_size=5, max_size=5).filter(any), min_size=1,
                     max_size=6),
       us=st.lists(st.floats(min_value=0.0, max_value=1.0, exclude_max=True), min_size=6, max_size=6))
def test_pick_tied_takes_the_floor_u_count_th_tie(rows, us):
    best = np.array(rows, dtype=bool).T  # (A, batch)
    u = np.array(us[:best.shape[1]])
    got = pick_tied(best, u)
    for b in range(best.shape[1]):
        ties = np.flatnonzero(best[:, b])
        assert got[b] == ties[min(int(u[b] * ties.size), ties.size - 1)]
