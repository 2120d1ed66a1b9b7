"""Fuzzy Q-learning with two outputs, the step length and its duration (docs/model.md §9).

Two readings of "a rule chooses a length and a duration":

- ``reading="joint"``: every rule chooses among the ``n_s x n_T`` pairs ``(s, T)`` (pair index
  ``i_s * n_T + i_T``), one q per pair; the global action is the strength-weighted sum of
  each component (eq. 3 per component) and ``Q`` the weighted q of the chosen pairs (eq. 4).
- ``reading="independent"``: every rule makes two local choices, a length on its length
  q-table and a duration on its duration q-table, each epsilon-greedy with its own draws.
  ``Q = (Q_s + Q_T) / 2`` and ``V(t+1) = (V_s + V_T) / 2`` (eqs. 4 and 6 per table, then
  averaged: the pair's quality read as the mean of the two), one shared TD error (eq. 5)
  updates the chosen cells of both tables (eq. 7). With one candidate duration there is no
  duration output and the learner is the one-output FQL.

Eq. (3) for the duration is written ``T = 1 + sum_k alpha_k (T_k - 1)`` s (the same as ``sum_k
alpha_k T_k`` since the strengths sum to 1, but exactly 1 s when every local duration is 1 s),
so that with the single candidate duration 1 s both readings are :class:`fql.model.agent.BatchFQL`
and :func:`fql.model.train.train_batch`, draw for draw and bit for bit.

Draws per agent and step (one stream per agent, by default the agent's
:func:`fql.model.seeding.agent_generator` stream, so runs with and without durations share
their random numbers): ``R`` explore-or-not, ``R`` random-choice, ``R`` tie-break (``R`` firing
rules) for the pair or the length; with the independent reading and more than one duration,
``3 R`` more for the duration; then one for the velocity during the step and two for the next
episode's start. The reset draws two uniforms at the very start, as in the one-output trainer.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from fql.model import checks
from fql.model.agent import pick_tied, rule_base_for
from fql.model.compiled import fis_arrays
from fql.model.config import FQLConfig, refuse_readings
from fql.model.env import DT, RUNNING
from fql.model.seeding import DrawBuffer, agent_generator
from fql.model.timed import (
    DURATIONS,
    BatchTimedEnv,
    check_band,
    check_duration_set,
    run_timed_policy,
)
from fql.model.timed_kernels import timed_greedy, train_timed_kernel
from fql.model.train import check_inputs, progress_bar, run_agents
from fql.model.velocity import (
    ConstantVelocity,
    NoisyUniformVelocity,
    NoisyVelocity,
    UniformConstantVelocity,
    VelocityProcess,
)

READINGS = ("joint", "independent")
BLOCK = 512  # steps of uniforms drawn per refill (changes no result)


@dataclass(frozen=True)
class DurationSpec:
    """What the two-output learner chooses from and how: ``durations`` (s) the candidate
    durations (increasing, in [0.6, 1.4]); ``reading`` "joint" (one q per (length, duration)
    pair) or "independent" (one q-table per output, one shared TD error); ``band`` of eq. (8)
    during training, "nominal" (units of ``v * 1 s``) or "step" (units of ``v T``)."""

    durations: tuple[float, ...] = DURATIONS
    reading: str = "joint"
    band: str = "nominal"

    def __post_init__(self) -> None:
        object.__setattr__(self, "durations", check_duration_set(self.durations))
        if self.reading not in READINGS:
            raise ValueError(f"reading={self.reading!r} is invalid: allowed one of {READINGS}")
        check_band(self.band)

    @property
    def fixed(self) -> bool:
        """True when there is one candidate duration (no duration control)."""
        return len(self.durations) == 1

    def label(self) -> str:
        if self.fixed:
            return f"T = {self.durations[0]:g} s"
        text = f"T in {{{', '.join(f'{t:g}' for t in self.durations)}}} s, {self.reading}"
        return text + (", band v T" if self.band == "step" else "")


FIXED = DurationSpec((1.0,))  # today's learner: every step lasts 1 s


def check_learner(config: FQLConfig) -> None:
    """The one-output options that the two-output learner does not offer raise here."""
    if config.trace_lambda != 0:
        raise ValueError(f"trace_lambda={config.trace_lambda!r} is invalid: allowed 0 with durations")
    if config.v_obs_mode != "previous":
        raise ValueError(f"v_obs_mode={config.v_obs_mode!r} is invalid: allowed 'previous' with "
                         "durations")
    refuse_readings(config, "durations")


def draws_per_step(n_firing: int, spec: DurationSpec) -> int:
    two = spec.reading == "independent" and not spec.fixed
    return (6 if two else 3) * n_firing + 3


def combine_duration(alpha: np.ndarray, local_t: np.ndarray) -> np.ndarray:
    """Eq. (3) for the duration: ``T = 1 + sum_k alpha_k (T_k - 1)`` (s), along axis 0."""
    return DT + np.sum(alpha * (local_t - DT), axis=0)


class _Table:
    """One q-table ``(n_agents, n_rules, n_actions)`` and its epsilon-greedy local choices."""

    def __init__(self, n_agents: int, n_rules: int, n_actions: int, q_init: float) -> None:
        self.q = np.full((n_agents, n_rules, n_actions), q_init)
        self.flat = self.q.reshape(-1)
        self.n_actions = n_actions
        self._agent_base = (np.arange(n_agents) * n_rules)[None, :]
        self._offset = np.arange(n_actions)[:, None, None]

    def cells(self, rules: np.ndarray) -> np.ndarray:
        return (self._agent_base + rules) * self.n_actions

    def choose(self, cells: np.ndarray, u_explore: np.ndarray, u_action: np.ndarray,
               u_tie: np.ndarray, p_greedy) -> np.ndarray:
        q_fire = self.flat[cells[None] + self._offset]  # (A, R, n)
        greedy = pick_tied(q_fire == q_fire.max(axis=0), u_tie)
        random = np.minimum((u_action * self.n_actions).astype(np.int64), self.n_actions - 1)
        return np.where(u_explore < p_greedy, greedy, random)

    def best(self, cells: np.ndarray) -> np.ndarray:
        return self.flat[cells[None] + self._offset].max(axis=0)


class BatchTimedFQL:
    """``n_agents`` independent two-output FQL agents (see the module docstring)."""

    def __init__(self, config: FQLConfig, spec: DurationSpec, n_agents: int) -> None:
        n_agents = checks.positive_int(n_agents, "n_agents")
        check_learner(config)
        self.config, self.spec = config, spec
        self.rule_base = rule_base_for(config)
        lengths = np.asarray(config.actions, dtype=float)
        durations = np.asarray(spec.durations, dtype=float)
        self.lengths, self.durations = lengths, durations
        n_r = self.rule_base.n_rules
        self.joint = spec.reading == "joint" or spec.fixed
        if self.joint:
            self.pair_s = np.repeat(lengths, durations.size)  # pair i_s * n_T + i_T
            self.pair_t = np.tile(durations, lengths.size)
            self.tables = (_Table(n_agents, n_r, self.pair_s.size, config.q_init),)
        else:
            self.tables = (_Table(n_agents, n_r, lengths.size, config.q_init),
                           _Table(n_agents, n_r, durations.size, config.q_init))

    @property
    def q(self) -> tuple[np.ndarray, ...]:
        """The q-tables: ``(q_pairs,)`` (joint) or ``(q_lengths, q_durations)``."""
        return tuple(t.q for t in self.tables)

    def observe(self, d_obs: np.ndarray, v_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (2): firing rules and strengths ``(R, n)``."""
        return self.rule_base.fire_columns(v_obs, d_obs)

    def act(self, rules: np.ndarray, alpha: np.ndarray, u: np.ndarray, p_greedy=None):
        """Local choices, then eqs. (3) and (4) per component. ``u`` holds the step's draws
        (rows as in the module docstring). Returns ``(local, s, T, Q)``: ``local`` one
        ``(R, n)`` index array per table, ``s`` (m), ``T`` (s), ``Q`` per agent."""
        p_greedy = self.config.p_greedy if p_greedy is None else p_greedy
        r = rules.shape[0]
        cells = [t.cells(rules) for t in self.tables]
        local = tuple(t.choose(c, u[3 * j * r:(3 * j + 1) * r], u[(3 * j + 1) * r:(3 * j + 2) * r],
                               u[(3 * j + 2) * r:(3 * j + 3) * r], p_greedy)
                      for j, (t, c) in enumerate(zip(self.tables, cells, strict=True)))
        if self.joint:
            s = np.sum(alpha * self.pair_s[local[0]], axis=0)  # eq. (3), length
            t = combine_duration(alpha, self.pair_t[local[0]])  # eq. (3), duration
            q = np.sum(alpha * self.tables[0].flat[cells[0] + local[0]], axis=0)  # eq. (4)
        else:
            s = np.sum(alpha * self.lengths[local[0]], axis=0)
            t = combine_duration(alpha, self.durations[local[1]])
            q = 0.5 * (np.sum(alpha * self.tables[0].flat[cells[0] + local[0]], axis=0)
                       + np.sum(alpha * self.tables[1].flat[cells[1] + local[1]], axis=0))
        return local, s, t, q

    def value(self, rules: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """Eq. (6) (averaged over the tables with the independent reading)."""
        vals = [np.sum(alpha * t.best(t.cells(rules)), axis=0) for t in self.tables]
        return vals[0] if len(vals) == 1 else 0.5 * (vals[0] + vals[1])

    def learn(self, rules: np.ndarray, alpha: np.ndarray, local: tuple[np.ndarray, ...],
              q: np.ndarray, reward: np.ndarray, v_next: np.ndarray, terminal: np.ndarray,
              active: np.ndarray, beta=None) -> np.ndarray:
        """Eqs. (5) and (7), one TD error shared by the tables; returns it per agent."""
        if not self.config.terminal_bootstrap:
            v_next = np.where(terminal, 0.0, v_next)
        td = reward + self.config.gamma * v_next - q
        beta = self.config.beta if beta is None else beta
        dq = np.where(active, beta * td, 0.0)  # eq. (5)
        for t, loc in zip(self.tables, local, strict=True):
            t.flat[t.cells(rules) + loc] += dq * alpha  # eq. (7)
        return td


@dataclass
class TimedAgents:
    """Trained two-output agents: ``q`` one array per table ``(n_sizes, n_seeds, rules, A)``
    (``A`` = pairs, or lengths then durations); ``sizes`` (m), ``seeds``, the learner, the spec;
    ``snapshots`` (optional) the tables after every ``snapshot_every`` episodes, one list per
    snapshot; ``steps`` per agent."""

    q: tuple[np.ndarray, ...]
    sizes: np.ndarray
    seeds: np.ndarray
    config: FQLConfig
    spec: DurationSpec
    steps: np.ndarray
    snapshots: list[tuple[np.ndarray, ...]] | None = None
    snapshot_every: int | None = None


def training_velocity(config: FQLConfig) -> VelocityProcess:
    """The training velocity process of ``config`` (as in :func:`fql.model.train.train_batch`)."""
    if config.train_noise > 0:
        return NoisyUniformVelocity(config.train_v_low, config.train_v_high, config.train_noise)
    return UniformConstantVelocity(config.train_v_low, config.train_v_high)


def _check(config: FQLConfig, spec: DurationSpec, sizes: np.ndarray, seed_indices: np.ndarray,
           snapshot_every: int | None, generators: list | None) -> tuple[np.ndarray, np.ndarray]:
    check_learner(config)
    if not isinstance(spec, DurationSpec):
        raise ValueError(f"spec={spec!r} is invalid: allowed a DurationSpec")
    return check_inputs(config, sizes, seed_indices, snapshot_every, generators)


def train_timed(config: FQLConfig, spec: DurationSpec, sizes: np.ndarray, seed_indices: np.ndarray,
                generators: list[np.random.Generator] | None = None,
                snapshot_every: int | None = None, progress: bool | None = None,
                executor: Executor | None | str = "default"
                ) -> tuple[tuple[np.ndarray, ...], np.ndarray, list | None]:
    """Train one agent per ``(sizes[i], seed_indices[i])`` for ``config.episodes`` episodes.

    The compiled kernel (:func:`fql.model.timed_kernels.train_timed_kernel`), agents spread
    over ``executor`` as in :func:`fql.model.train.train_batch` (an ``Executor``, ``None``
    for this process, or ``"default"``); bit-identical to :func:`train_timed_numpy` whatever
    the executor. ``generators`` replaces the agents' streams (tests).

    Returns the q-tables (one ``(n, rules, A)`` per table), the steps per agent and, with
    ``snapshot_every``, the tables after every ``snapshot_every`` of each agent's episodes
    (one tuple of tables ``(n, rules, A)`` per snapshot).
    """
    sizes, seed_indices = _check(config, spec, sizes, seed_indices, snapshot_every, generators)

    def args_of(c: range) -> tuple:
        gens = None if generators is None else generators[c.start:c.stop]
        return config, spec, sizes[c.start:c.stop], seed_indices[c.start:c.stop], snapshot_every, gens

    parts = run_agents(train_timed_kernel, sizes.size, config.episodes, args_of, executor, progress,
                       f"training ({spec.label()})")
    q = tuple(np.concatenate([p["q"][j] for p in parts]) for j in range(len(parts[0]["q"])))
    steps = np.concatenate([p["steps"] for p in parts])
    if not snapshot_every:
        return q, steps, None
    snaps = [np.concatenate([p["snapshots"][j] for p in parts], axis=1)
             for j in range(len(q))]
    return q, steps, [tuple(s[k] for s in snaps) for k in range(snaps[0].shape[0])]


def train_timed_numpy(config: FQLConfig, spec: DurationSpec, sizes: np.ndarray,
                      seed_indices: np.ndarray, generators: list[np.random.Generator] | None = None,
                      snapshot_every: int | None = None, progress: bool | None = None
                      ) -> tuple[tuple[np.ndarray, ...], np.ndarray, list | None]:
    """:func:`train_timed` on numpy arrays, all agents in lock-step in this process (an ended
    episode is replaced at once by the agent's next one)."""
    sizes, seed_indices = _check(config, spec, sizes, seed_indices, snapshot_every, generators)
    n = sizes.size
    gens = generators if generators is not None else [
        agent_generator(config.seed, s, i) for s, i in zip(sizes, seed_indices, strict=True)]
    agent = BatchTimedFQL(config, spec, n)
    env = BatchTimedEnv(n, sizes, training_velocity(config), config.initial_distance,
                        config.max_steps, spec.band)
    n_fire = agent.rule_base.n_firing
    first = np.array([g.random(2) for g in gens])
    env.reset_rows(np.arange(n), first[:, 0], first[:, 1])
    every = snapshot_every
    n_blocks = config.episodes // every if every else 0
    snaps = [tuple(np.zeros_like(q) for q in agent.q) for _ in range(n_blocks)] if every else None
    episodes = np.zeros(n, dtype=np.int64)
    steps = np.zeros(n, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    draws = DrawBuffer(gens, draws_per_step(n_fire, spec), BLOCK)
    bar = progress_bar(n * config.episodes, progress, f"training ({spec.label()})")
    rules, alpha = agent.observe(env.x_obs - env.x_rob, env.v_obs)
    while active.any():
        u = draws.next()
        p_now = None if config.p_greedy_final is None else config.p_greedy_at(episodes)
        beta_now = None if config.beta_final is None else config.beta_at(episodes)
        local, s, t, q = agent.act(rules, alpha, u, p_now)
        reward, outcome, truncated, _ = env.advance(s, t, u[-3])
        terminal = outcome != RUNNING
        idx = np.flatnonzero(terminal | truncated)
        pre = truncated | terminal if config.terminal_bootstrap else truncated
        v_pre = agent.value(*agent.observe(env.x_obs - env.x_rob, env.v_obs)) if pre.any() else None
        if idx.size:
            env.reset_rows(idx, u[-2, idx], u[-1, idx])
        rules2, alpha2 = agent.observe(env.x_obs - env.x_rob, env.v_obs)
        v_next = agent.value(rules2, alpha2)
        if v_pre is not None:
            v_next = np.where(pre, v_pre, v_next)
        agent.learn(rules, alpha, local, q, reward, v_next, terminal, active, beta_now)
        steps += active
        if idx.size:
            idx = idx[active[idx]]
            episodes[idx] += 1
            if every:
                snap = idx[episodes[idx] % every == 0]
                for i in snap:
                    for dst, src in zip(snaps[episodes[i] // every - 1], agent.q, strict=True):
                        dst[i] = src[i]
            active = episodes < config.episodes
            if bar is not None:
                bar.update(idx.size)
        rules, alpha = rules2, alpha2
    if bar is not None:
        bar.close()
    return agent.q, steps, snaps


def train_timed_agents(config: FQLConfig, spec: DurationSpec, snapshot_every: int | None = None,
                       progress: bool | None = None) -> TimedAgents:
    """``config.obstacle_sizes x range(config.n_seeds)`` two-output agents in one batch."""
    sizes = np.asarray(config.obstacle_sizes, dtype=float)
    seeds = np.arange(config.n_seeds)
    q, steps, snaps = train_timed(config, spec, np.repeat(sizes, seeds.size),
                                  np.tile(seeds, sizes.size), snapshot_every=snapshot_every,
                                  progress=progress)

    def shape(tables):
        return tuple(t.reshape(sizes.size, seeds.size, *t.shape[1:]) for t in tables)

    return TimedAgents(shape(q), sizes, seeds, config, spec, steps.reshape(sizes.size, seeds.size),
                       None if snaps is None else [shape(s) for s in snaps], snapshot_every)


# ---- greedy policies -------------------------------------------------------------------------
def greedy_tables(q: tuple[np.ndarray, ...], config: FQLConfig, spec: DurationSpec
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Each rule's greedy length (m) and duration (s), first best on ties: ``(..., rules)``
    each, from the tables ``q`` (joint: the best pair; independent: each table's best)."""
    lengths = np.asarray(config.actions, dtype=float)
    durations = np.asarray(spec.durations, dtype=float)
    if len(q) == 1:
        best = np.argmax(q[0], axis=-1)
        n_t = durations.size
        if q[0].shape[-1] != lengths.size * n_t:
            raise ValueError(f"q has {q[0].shape[-1]} actions: allowed {lengths.size * n_t} pairs")
        return lengths[best // n_t], durations[best % n_t]
    return lengths[np.argmax(q[0], axis=-1)], durations[np.argmax(q[1], axis=-1)]


def greedy_decider(tables_s: np.ndarray, tables_t: np.ndarray, config: FQLConfig):
    """``decide(rows, d_obs, v_obs) -> (s, T)`` with greedy tables ``(n, rules)`` (row ``i``
    uses table ``i``): eq. (3) per component over the firing rules."""
    rb = rule_base_for(config)
    tables_s, tables_t = np.asarray(tables_s, dtype=float), np.asarray(tables_t, dtype=float)
    if tables_s.ndim != 2 or tables_s.shape != tables_t.shape or tables_s.shape[1] != rb.n_rules:
        raise ValueError(f"tables of shape {tables_s.shape} and {tables_t.shape} are invalid: "
                         f"allowed two equal shapes (n, rules={rb.n_rules}) for this config")
    fs, ft = tables_s.reshape(-1), tables_t.reshape(-1)
    offset = np.arange(tables_s.shape[0]) * tables_s.shape[1]

    def decide(rows: np.ndarray, d: np.ndarray, v: np.ndarray):
        rules, alpha = rb.fire_columns(v, d)
        cells = offset[rows] + rules
        return np.sum(alpha * fs[cells], axis=0), combine_duration(alpha, ft[cells])

    return decide


def _greedy_compiled(ts: np.ndarray, tt: np.ndarray, sizes: np.ndarray, config: FQLConfig,
                     band: str, velocities: np.ndarray | None, uniforms: np.ndarray | None,
                     base: float = 0.0, amplitude: float = 0.0) -> np.ndarray | None:
    """Outcome codes ``(n, m)`` of greedy tables ``ts``/``tt (n, rules)`` by the compiled
    runner (:func:`fql.model.timed_kernels.timed_greedy`); ``None`` if a step or a duration
    leaves its range (the numpy runner then gives the error)."""
    n = ts.shape[0]
    m = velocities.size if uniforms is None else uniforms.shape[0]
    fis, cv, cd = fis_arrays(rule_base_for(config))
    outcome = np.zeros((n, m), dtype=np.int64)
    n_steps, time = np.zeros((n, m), dtype=np.int64), np.zeros((n, m))
    constant = uniforms is None
    bad = timed_greedy(np.ascontiguousarray(ts, dtype=float), np.ascontiguousarray(tt, dtype=float),
                       np.asarray(sizes, dtype=float),
                       np.asarray(velocities if constant else np.zeros(0), dtype=float),
                       np.zeros((0, 1)) if constant else np.ascontiguousarray(uniforms, dtype=float),
                       constant, float(base), float(amplitude), fis, cv, cd,
                       float(config.initial_distance), config.max_steps, band == "step",
                       outcome, n_steps, time)
    return None if bad >= 0 else outcome


def timed_constant(agents: TimedAgents, velocities: np.ndarray) -> np.ndarray:
    """Outcome codes ``(n_sizes, n_seeds, n_velocities)`` of the greedy agents at each
    constant velocity (m/s), tested with the eq. (8) band of their spec (it does not change
    outcomes). Compiled; the same outcomes as :func:`timed_constant_numpy`."""
    vel = checks.array(velocities, "velocities", low=0.0, unit="m/s").ravel()
    ts, tt = greedy_tables(agents.q, agents.config, agents.spec)
    ns, nr, n_rules = ts.shape
    sizes = np.repeat(np.asarray(agents.sizes, dtype=float), nr)
    out = _greedy_compiled(ts.reshape(-1, n_rules), tt.reshape(-1, n_rules), sizes, agents.config,
                           agents.spec.band, vel, None)
    if out is None:
        return timed_constant_numpy(agents, vel)  # raises the numpy runner's error
    return out.reshape(ns, nr, vel.size)


def timed_random(agents: TimedAgents, size_index: int, uniforms: np.ndarray, base: float = 0.1,
                 amplitude: float = 0.1) -> np.ndarray:
    """Outcome codes ``(n_seeds, n_trials)`` of the agents for ``agents.sizes[size_index]`` on
    the random-velocity trials ``uniforms (n_trials, max_steps + 1)`` (common numbers),
    velocity ``base + U[-amplitude, amplitude]`` m/s per step. Compiled; the same outcomes as
    :func:`timed_random_numpy`."""
    NoisyVelocity(base, amplitude)  # validates base and amplitude
    u = np.asarray(uniforms, dtype=float)
    if u.ndim != 2 or u.shape[1] < agents.config.max_steps + 1:
        raise ValueError(f"uniforms has shape {u.shape}: allowed (n_trials, >= max_steps + 1 = "
                         f"{agents.config.max_steps + 1})")
    ts, tt = greedy_tables(tuple(q[size_index] for q in agents.q), agents.config, agents.spec)
    sizes = np.full(ts.shape[0], float(agents.sizes[size_index]))
    out = _greedy_compiled(ts, tt, sizes, agents.config, agents.spec.band, None, u, base, amplitude)
    if out is None:
        return timed_random_numpy(agents, size_index, u, base, amplitude)
    return out


def timed_constant_numpy(agents: TimedAgents, velocities: np.ndarray) -> np.ndarray:
    """:func:`timed_constant` with :func:`fql.model.timed.run_timed_policy` (numpy)."""
    ts, tt = greedy_tables(agents.q, agents.config, agents.spec)
    ns, nr, n_rules = ts.shape
    vel = np.asarray(velocities, dtype=float)
    m = vel.size
    rows = np.repeat(np.arange(ns * nr), m)
    sizes = np.repeat(np.repeat(agents.sizes, nr), m)
    decide = greedy_decider(ts.reshape(-1, n_rules)[rows], tt.reshape(-1, n_rules)[rows], agents.config)
    out, _, _ = run_timed_policy(decide, rows.size, sizes, ConstantVelocity(np.tile(vel, ns * nr)),
                                 agents.config, band=agents.spec.band)
    return out.reshape(ns, nr, m)


def timed_random_numpy(agents: TimedAgents, size_index: int, uniforms: np.ndarray,
                       base: float = 0.1, amplitude: float = 0.1) -> np.ndarray:
    """:func:`timed_random` with :func:`fql.model.timed.run_timed_policy` (numpy)."""
    ts, tt = greedy_tables(tuple(q[size_index] for q in agents.q), agents.config, agents.spec)
    nr, n_rules = ts.shape
    m = uniforms.shape[0]
    rows = np.repeat(np.arange(nr), m)
    decide = greedy_decider(ts[rows], tt[rows], agents.config)
    out, _, _ = run_timed_policy(decide, rows.size, float(agents.sizes[size_index]),
                                 NoisyVelocity(base, amplitude), agents.config,
                                 np.tile(uniforms, (nr, 1)), agents.spec.band)
    return out.reshape(nr, m)


__all__ = ["FIXED", "READINGS", "BatchTimedFQL", "DurationSpec", "TimedAgents", "check_learner",
           "combine_duration", "draws_per_step", "greedy_decider", "greedy_tables",
           "timed_constant", "timed_constant_numpy", "timed_random",
           "timed_random_numpy", "train_timed", "train_timed_agents",
           "train_timed_numpy", "training_velocity"]
