"""Fuzzy Q-learning (Glorennec & Jouffe; the paper's section 2), for many agents at once.

Read top to bottom, the methods follow the paper's equations: the rule strengths (eq. 2) come
from :mod:`fql.model.fis`; :meth:`BatchFQL.act` picks a local action per firing rule by
epsilon-greedy and forms the global action and its Q (eqs. 3-4); :meth:`BatchFQL.learn`
forms the TD error with ``V(t+1)`` (eqs. 5-6) and updates the chosen cells (eq. 7).

With several candidate durations (``FQLConfig.durations``, docs/model.md §4.2) a rule chooses
a (length, duration) pair from one table, or a length and a duration from two tables, and the
step's duration is eq. (3) for the duration, ``T = 1 + sum_k alpha_k (T_k - 1)`` s (equal to
``sum_k alpha_k T_k`` since the strengths sum to 1, and exactly 1 s when every local duration
is 1 s).

Arrays of firing rules are corner-major, ``(R, n_agents)`` (numpy reduces fastest along the
first axis of such small arrays); ``q`` is ``(n_agents, n_rules, q_width)``.
Exploration draws are passed in (three uniforms per firing rule and table: explore-or-not,
which random action, which of tied best actions), so that every agent can use its own random
stream and a scalar reference can be fed the very same draws.
"""

from __future__ import annotations

import numpy as np

from fql.model import checks
from fql.model.config import FQLConfig
from fql.model.env import DT, STEP_MIN
from fql.model.fis import RuleBase, StrongPartition, paper_rule_base
from fql.runtime.seeding import table_generator


def rule_base_for(config: FQLConfig) -> RuleBase:
    """The two-input rule base ``(v_obs, d_obs)`` of ``config``'s partitions (docs/model.md §3),
    with the lateral input as the third with ``lateral_sets`` (rule ``(i_v * d_sets + i_d) *
    lateral_sets + i_y``, §9.9); built once per partition (rule bases are read, never written)."""
    key = (config.v_sets, config.v_range, config.d_sets, config.d_range, config.d_centres,
           config.set_ends, config.lateral_sets, config.lateral_range)
    if key not in _RULE_BASES:
        rb = paper_rule_base(*key[:6])
        if config.lateral_sets:
            rb = RuleBase([*rb.partitions, StrongPartition.uniform(
                *config.lateral_range, config.lateral_sets, config.set_ends)])
        _RULE_BASES[key] = rb
    return _RULE_BASES[key]


_RULE_BASES: dict[tuple, RuleBase] = {}


def pick_tied(best: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Index along axis 0 of one ``True`` of ``best`` ``(A, ...)``, uniformly chosen by ``u``.

    ``u`` in [0, 1) has the shape of ``best[0]``; the ``floor(u * count)``-th tie is taken.
    (Running counts by a small matrix product for a few actions, much faster than ``cumsum``
    on tiny axes; by ``cumsum`` for more, such as the 25 (length, lateral) pairs, where the
    product's cost grows as ``A**2``. The same index either way.)
    """
    n = best.shape[0]
    flat = best.reshape(n, -1).astype(float)
    rank = _lower_ones(n) @ flat if n <= 8 else np.cumsum(flat, axis=0)  # ties among 0..a
    count = rank[-1]
    target = np.minimum(np.floor(u.reshape(-1) * count), count - 1) + 1.0
    if n > 8:  # the first action whose running count reaches the target is that tie
        return np.argmax(rank >= target, axis=0).reshape(best.shape[1:])
    chosen = np.arange(n, dtype=float) @ (flat * (rank == target))
    return chosen.astype(np.int64).reshape(best.shape[1:])


def best_steps(q: np.ndarray, actions: np.ndarray | tuple[float, ...],
               u_tie: np.ndarray | None = None) -> np.ndarray:
    """Step length (m) of each row's best action: ``q (..., A) -> (...)``. On ties the first
    (shortest) best, or with ``u_tie`` (uniforms in [0, 1), of shape ``q.shape[:-1]``) the
    ``floor(u_tie * count)``-th of the tied best."""
    return np.asarray(actions, dtype=float)[best_index(q, u_tie)]


def best_index(q: np.ndarray, u_tie: np.ndarray | None = None) -> np.ndarray:
    """Index of each row's best action, ``q (..., A) -> (...)``: the first best, or with
    ``u_tie`` the ``floor(u_tie * count)``-th of the tied best."""
    if u_tie is None:
        return np.argmax(q, axis=-1)
    q = np.asarray(q, dtype=float)
    best = np.moveaxis(q == q.max(axis=-1, keepdims=True), -1, 0)
    return pick_tied(best, np.asarray(u_tie, dtype=float))


def q_columns(config: FQLConfig) -> tuple[tuple[int, int], ...]:
    """The q-tables of a rule as ``(first column, columns)`` of its row of ``q``: one table
    (the lengths, or the (length, duration) pairs ``i_s * n_T + i_T``), or with two tables
    the lengths then the durations (docs/model.md §4.2)."""
    n_s = len(config.actions)
    if config.two_tables:
        return (0, n_s), (n_s, len(config.second_output))
    return ((0, config.q_width),)


def column_outputs(config: FQLConfig) -> tuple[np.ndarray, np.ndarray]:
    """The step length (m) and second output of every column of the first q-table: the lengths
    and ``DT`` (one output), the pairs' components (the duration in s, or the lateral placement
    in m, :attr:`fql.model.config.FQLConfig.second_output`), or with two tables the lengths
    (their durations are the second table's columns, ``durations``)."""
    lengths = np.asarray(config.actions, dtype=float)
    durations = np.asarray(config.second_output, dtype=float)
    if config.two_tables:
        return lengths, durations
    return np.repeat(lengths, durations.size), np.tile(durations, lengths.size)


def test_steps(q: np.ndarray, config: FQLConfig) -> np.ndarray:
    """The greedy action of every rule at test time, ``q (..., rules, q_width) -> (...,
    rules)`` step lengths (m), or ``(..., rules, 2)`` (length m, duration s) pairs when the
    configuration has durations (``config.with_durations``), (length, lateral) pairs (m) when it
    has lateral placements (``config.with_laterals``): each rule's best (with two
    tables, each table's best), on ties the first (``test_ties = "first"``) or one drawn
    uniformly (``"random"``, docs/model.md §7.8) with the ``k``-th uniform of the table's own
    stream :func:`fql.runtime.seeding.table_generator` for rule ``k`` (the next ``rules``
    uniforms for the second table)."""
    q = np.asarray(q, dtype=float)
    u = [None] * 2
    if config.test_ties == "random":
        tables = q.reshape(-1, *q.shape[-2:])
        gens = [table_generator(config.seed, t) for t in tables]
        u = [np.array([g.random(t.shape[0]) for g, t in zip(gens, tables, strict=True)]
                      ).reshape(q.shape[:-1]) for _ in range(2 if config.two_tables else 1)] + [None]
    lengths, durations = column_outputs(config)
    (lo, n), *second = q_columns(config)
    first = best_index(q[..., lo:lo + n], u[0])
    if not (config.with_durations or config.with_laterals):
        return lengths[first]
    if second:
        lo, n = second[0]
        return np.stack([lengths[first], durations[best_index(q[..., lo:lo + n], u[1])]], axis=-1)
    return np.stack([lengths[first], durations[first]], axis=-1)


test_steps.__test__ = False  # not a test (a name pytest would collect)


def _lower_ones(n: int) -> np.ndarray:
    if n not in _LOWER:
        _LOWER[n] = np.tril(np.ones((n, n)))
    return _LOWER[n]


_LOWER: dict[int, np.ndarray] = {}


class BatchFQL:
    """``n_agents`` independent FQL agents sharing one rule base and set of candidate actions.

    One output (the step length) or two (the length and the duration, ``config.durations``,
    docs/model.md §4.2): one table per rule of ``config.q_width`` cells (the lengths, or the
    (length, duration) pairs), or with ``duration_choice = "independent"`` two tables side by
    side in ``q``'s last axis, the lengths then the durations, each with its own local choice
    and the two read as the mean of eqs. (4) and (6). ``q`` is ``(n_agents, rules,
    q_width)``.
    """

    def __init__(self, config: FQLConfig, n_agents: int) -> None:
        n_agents = checks.positive_int(n_agents, "n_agents")
        self.config = config
        self.rule_base = rule_base_for(config)
        self.lengths, self.durations = column_outputs(config)
        self.with_durations = config.with_durations
        self.with_laterals = config.with_laterals
        self.tables = q_columns(config)
        self.width = config.q_width
        self.q = np.full((n_agents, self.rule_base.n_rules, self.width), config.q_init)
        self._q_flat = self.q.reshape(-1)  # a view: flat cell = (agent * rules + rule) * W + a
        # eligibility traces over the rule-action cells (only with trace_lambda > 0)
        self.trace = np.zeros_like(self.q) if config.trace_lambda > 0 else None
        self._agent_base = (np.arange(n_agents) * self.rule_base.n_rules)[None, :]
        self._offsets = [np.arange(lo, lo + n)[:, None, None] for lo, n in self.tables]

    def observe(self, d_obs: np.ndarray, v_obs: np.ndarray, lateral: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (2): firing rules and strengths ``(R, n)`` of the states ``(d_obs, v_obs)``, and
        ``lateral`` (m) the third input with a lateral input (docs/model.md §9.9)."""
        if self.config.lateral_sets:
            return self.rule_base.fire_columns(v_obs, d_obs, lateral)
        return self.rule_base.fire_columns(v_obs, d_obs)

    def observe_env(self, env) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`observe` of every episode of a batched environment (its lateral offset as
        the third input when there is one)."""
        lateral = env.lateral_offset() if self.config.lateral_sets else None
        return self.observe(env.d_obs(), env.v_obs, lateral)

    def _cells(self, rules: np.ndarray) -> np.ndarray:
        return (self._agent_base + rules) * self.width  # flat index of a rule's first cell

    def act(self, rules: np.ndarray, alpha: np.ndarray, u: np.ndarray,
            p_greedy: np.ndarray | float | None = None
            ) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray | float, np.ndarray]:
        """Epsilon-greedy local actions, then eqs. (3) and (4).

        ``u`` holds the step's draws per agent, ``(k, n)``: for each table, ``R`` rows
        explore-or-not, ``R`` random action, ``R`` tie-break (:mod:`fql.model.train`).
        ``p_greedy`` (per agent, or one number) overrides ``config.p_greedy`` (schedules).
        Returns the chosen column per firing rule ``(R, n)`` of each table, the global action
        ``Y`` (m), its second output (the duration ``T`` in s, ``DT`` without durations; with
        lateral placements the placement ``sum_k alpha_k e_k`` in m) and its quality ``Q`` per
        agent.
        """
        p_greedy = self.config.p_greedy if p_greedy is None else p_greedy
        r = rules.shape[0]
        cells = self._cells(rules)
        local = []
        for j, ((lo, n), offset) in enumerate(zip(self.tables, self._offsets, strict=True)):
            q_fire = self._q_flat[cells[None] + offset]  # (A, R, n)
            greedy = pick_tied(q_fire == q_fire.max(axis=0), u[(3 * j + 2) * r:(3 * j + 3) * r])
            random = np.minimum((u[(3 * j + 1) * r:(3 * j + 2) * r] * n).astype(np.int64), n - 1)
            local.append(lo + np.where(u[3 * j * r:(3 * j + 1) * r] < p_greedy, greedy, random))
        y = np.sum(alpha * self.lengths[local[0]], axis=0)  # eq. (3)
        if self.config.set_ends == "triangles":  # strengths may sum to < 1 (docs/model.md §7.19)
            y = np.maximum(y, STEP_MIN)
        t = DT
        if self.with_durations:  # eq. (3) for the duration, 1 + sum_k alpha_k (T_k - 1)
            t_local = self.durations[local[-1] - self.tables[-1][0]]
            t = DT + np.sum(alpha * (t_local - DT), axis=0)
        elif self.with_laterals:  # eq. (3) for the lateral placement (docs/model.md §9.9)
            t = np.sum(alpha * self.durations[local[-1] - self.tables[-1][0]], axis=0)
        q = np.sum(alpha * self._q_flat[cells + local[0]], axis=0)  # eq. (4)
        if len(local) == 2:  # the mean of the two tables' eq. (4)
            q = 0.5 * (q + np.sum(alpha * self._q_flat[cells + local[1]], axis=0))
        return tuple(local), y, t, q

    def value(self, rules: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """Eq. (6): ``V(t+1) = sum_k alpha_k(t+1) max_l q_k^l`` (the mean over two tables)."""
        cells = self._cells(rules)[None]
        vals = [np.sum(alpha * self._q_flat[cells + offset].max(axis=0), axis=0)
                for offset in self._offsets]
        return vals[0] if len(vals) == 1 else 0.5 * (vals[0] + vals[1])

    def learn(self, rules: np.ndarray, alpha: np.ndarray, local: tuple[np.ndarray, ...],
              q: np.ndarray, reward: np.ndarray, v_next: np.ndarray, terminal: np.ndarray,
              active: np.ndarray, beta: np.ndarray | float | None = None) -> np.ndarray:
        """Eqs. (5) and (7) for the agents in ``active``, one TD error for every table;
        returns the TD error per agent.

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
        cells = self._cells(rules)
        if self.trace is None:
            for chosen in local:
                self._q_flat[cells + chosen] += dq * alpha  # eq. (7): dq_k^l = dQ alpha_k
        else:
            self.trace *= self.config.gamma * self.config.trace_lambda
            for chosen in local:
                self.trace.reshape(-1)[cells + chosen] += alpha
            self.q += dq[:, None, None] * self.trace
        return td

    def reset_traces(self, rows: np.ndarray) -> None:
        """Clear the eligibility traces of agents ``rows`` (their episode ended)."""
        if self.trace is not None:
            self.trace[rows] = 0.0

    def greedy_steps(self) -> np.ndarray:
        """Every rule's greedy action at test time (:func:`test_steps`)."""
        return test_steps(self.q, self.config)
