"""Fuzzy Q-learning (Glorennec & Jouffe; the paper's section 2), for many agents at once.

Read top to bottom, the methods follow the paper's equations: the rule strengths (eq. 2) come
from :mod:`fql.model.fis`; :meth:`BatchFQL.act` picks a local action per firing rule by
epsilon-greedy and forms the global action and its Q (eqs. 3-4); :meth:`BatchFQL.learn`
forms the TD error with ``V(t+1)`` (eqs. 5-6) and updates the chosen cells (eq. 7).

Arrays of firing rules are corner-major, ``(R, n_agents)`` (numpy reduces fastest along the
first axis of such small arrays); ``q`` is ``(n_agents, n_rules, n_actions)``.
Exploration draws are passed in (three uniforms per firing rule: explore-or-not, which random
action, which of tied best actions), so that every agent can use its own random stream and a
scalar reference can be fed the very same draws.
"""

from __future__ import annotations

import numpy as np

from fql.model import checks
from fql.model.config import FQLConfig
from fql.model.env import STEP_MIN
from fql.model.fis import RuleBase, paper_rule_base
from fql.runtime.seeding import table_generator


def rule_base_for(config: FQLConfig) -> RuleBase:
    """The two-input rule base ``(v_obs, d_obs)`` of ``config``'s partitions (docs/model.md §3)."""
    return paper_rule_base(config.v_sets, config.v_range, config.d_sets, config.d_range,
                           config.d_centres, config.set_ends)


def pick_tied(best: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Index along axis 0 of one ``True`` of ``best`` ``(A, ...)``, uniformly chosen by ``u``.

    ``u`` in [0, 1) has the shape of ``best[0]``; the ``floor(u * count)``-th tie is taken.
    (Running counts by a small matrix product: much faster than ``cumsum`` on tiny axes.)
    """
    n = best.shape[0]
    flat = best.reshape(n, -1).astype(float)
    rank = _lower_ones(n) @ flat  # rank[a] = number of ties among actions 0..a
    count = rank[-1]
    target = np.minimum(np.floor(u.reshape(-1) * count), count - 1) + 1.0
    chosen = np.arange(n, dtype=float) @ (flat * (rank == target))
    return chosen.astype(np.int64).reshape(best.shape[1:])


def best_steps(q: np.ndarray, actions: np.ndarray | tuple[float, ...],
               u_tie: np.ndarray | None = None) -> np.ndarray:
    """Step length (m) of each row's best action: ``q (..., A) -> (...)``. The one place best
    actions become step lengths. On ties the first (shortest) best, or with ``u_tie`` (uniforms
    in [0, 1), of shape ``q.shape[:-1]``) the ``floor(u_tie * count)``-th of the tied best."""
    if u_tie is None:
        return np.asarray(actions, dtype=float)[np.argmax(q, axis=-1)]
    q = np.asarray(q, dtype=float)
    best = np.moveaxis(q == q.max(axis=-1, keepdims=True), -1, 0)
    return np.asarray(actions, dtype=float)[pick_tied(best, np.asarray(u_tie, dtype=float))]


def test_steps(q: np.ndarray, config: FQLConfig) -> np.ndarray:
    """The greedy step length (m) of every rule at test time, ``q (..., rules, A) -> (...,
    rules)``: each rule's best action, on ties the first (``test_ties = "first"``) or one drawn
    uniformly (``"random"``, docs/model.md §7.8) with the ``k``-th uniform of the table's own
    stream :func:`fql.runtime.seeding.table_generator` for rule ``k``."""
    if config.test_ties == "first":
        return best_steps(q, config.actions)
    q = np.asarray(q, dtype=float)
    tables = q.reshape(-1, *q.shape[-2:])
    u = np.array([table_generator(config.seed, t).random(t.shape[0]) for t in tables])
    return best_steps(q, config.actions, u.reshape(q.shape[:-1]))


test_steps.__test__ = False  # not a test (a name pytest would collect)


def _lower_ones(n: int) -> np.ndarray:
    if n not in _LOWER:
        _LOWER[n] = np.tril(np.ones((n, n)))
    return _LOWER[n]


_LOWER: dict[int, np.ndarray] = {}


class BatchFQL:
    """``n_agents`` independent FQL agents sharing one rule base and set of candidate actions."""

    def __init__(self, config: FQLConfig, n_agents: int) -> None:
        n_agents = checks.positive_int(n_agents, "n_agents")
        self.config = config
        self.rule_base = rule_base_for(config)
        self.actions = np.asarray(config.actions, dtype=float)
        self.q = np.full((n_agents, self.rule_base.n_rules, self.actions.size), config.q_init)
        self._q_flat = self.q.reshape(-1)  # a view: flat cell = (agent * rules + rule) * A + a
        # eligibility traces over the rule-action cells (only with trace_lambda > 0)
        self.trace = np.zeros_like(self.q) if config.trace_lambda > 0 else None
        self._agent_base = (np.arange(n_agents) * self.rule_base.n_rules)[None, :]
        self._action_offset = np.arange(self.actions.size)[:, None, None]

    def observe(self, d_obs: np.ndarray, v_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (2): firing rules and strengths ``(R, n)`` of the states ``(d_obs, v_obs)``."""
        return self.rule_base.fire_columns(v_obs, d_obs)

    def _cells(self, rules: np.ndarray) -> np.ndarray:
        return (self._agent_base + rules) * self.actions.size  # flat index of action 0

    def act(self, rules: np.ndarray, alpha: np.ndarray, u_explore: np.ndarray,
            u_action: np.ndarray, u_tie: np.ndarray, p_greedy: np.ndarray | float | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Epsilon-greedy local actions, then eqs. (3) and (4).

        ``p_greedy`` (per agent, or one number) overrides ``config.p_greedy`` (schedules).
        Returns the chosen action index per firing rule ``(R, n)``, the global action ``Y``
        (m) and its quality ``Q`` per agent.
        """
        p_greedy = self.config.p_greedy if p_greedy is None else p_greedy
        cells = self._cells(rules)
        q_fire = self._q_flat[cells[None] + self._action_offset]  # (A, R, n)
        greedy = pick_tied(q_fire == q_fire.max(axis=0), u_tie)
        random = np.minimum((u_action * self.actions.size).astype(np.int64), self.actions.size - 1)
        local = np.where(u_explore < p_greedy, greedy, random)
        y = np.sum(alpha * self.actions[local], axis=0)  # eq. (3)
        if self.config.set_ends == "triangles":  # strengths may sum to < 1 (docs/model.md §7.19)
            y = np.maximum(y, STEP_MIN)
        q = np.sum(alpha * self._q_flat[cells + local], axis=0)  # eq. (4)
        return local, y, q

    def value(self, rules: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """Eq. (6): ``V(t+1) = sum_k alpha_k(t+1) max_l q_k^l``."""
        q_fire = self._q_flat[self._cells(rules)[None] + self._action_offset]
        return np.sum(alpha * q_fire.max(axis=0), axis=0)

    def learn(self, rules: np.ndarray, alpha: np.ndarray, local: np.ndarray, q: np.ndarray,
              reward: np.ndarray, v_next: np.ndarray, terminal: np.ndarray,
              active: np.ndarray, beta: np.ndarray | float | None = None) -> np.ndarray:
        """Eqs. (5) and (7) for the agents in ``active``; returns the TD error per agent.

        ``beta`` (per agent, or one number) overrides ``config.beta`` (schedules). With
        ``trace_lambda > 0`` eq. (7) is generalised to eligibility traces: every cell's trace
        decays by ``gamma lambda``, the chosen cells gain ``alpha_k``, and every cell moves by
        ``dQ e``; call :meth:`reset_traces` when an episode ends.
        """
        if not self.config.terminal_bootstrap:
            v_next = np.where(terminal, 0.0, v_next)
        td = reward + self.config.gamma * v_next - q
        beta = self.config.beta if beta is None else beta
        dq = np.where(active, beta * td, 0.0)  # eq. (5)
        if self.trace is None:
            self._q_flat[self._cells(rules) + local] += dq * alpha  # eq. (7): dq_k^l = dQ alpha_k
        else:
            self.trace *= self.config.gamma * self.config.trace_lambda
            self.trace.reshape(-1)[self._cells(rules) + local] += alpha
            self.q += dq[:, None, None] * self.trace
        return td

    def reset_traces(self, rows: np.ndarray) -> None:
        """Clear the eligibility traces of agents ``rows`` (their episode ended)."""
        if self.trace is not None:
            self.trace[rows] = 0.0

    def greedy_steps(self) -> np.ndarray:
        """Step length (m) of every rule's best action at test time (:func:`test_steps`)."""
        return test_steps(self.q, self.config)
