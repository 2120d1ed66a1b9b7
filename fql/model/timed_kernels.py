"""Compiled (numba) two-output FQL training and greedy evaluation with step durations
(docs/model.md §9), one agent or one episode at a time.

The same equations as :mod:`fql.model.timed_agent`, written as scalar loops over one agent's
steps, with the jitted helpers of :mod:`fql.model.compiled` (firing, ties, velocity draws,
schedules). Each agent draws from its own stream in the numpy trainer's order (two uniforms for
the first episode, then ``3 R + 3`` per step, ``6 R + 3`` with the independent reading and more
than one duration: see :mod:`fql.model.timed_agent`), drawn here in blocks; since a generator's
stream does not depend on how it is chunked, every q-table and snapshot is bit-identical to
:func:`fql.model.timed_agent.train_timed_numpy`. Every sum over the firing rules is taken in
rule order from the first term, as numpy reduces along axis 0, and eq. (3) for the duration is
``1 + sum_k alpha_k (T_k - 1)`` as there.
"""

from __future__ import annotations

import numpy as np

from fql.model.compiled import (
    N_FIRE,
    _fire,
    _pick,
    _schedule,
    _value,
    _velocity,
    fis_arrays,
    jit,
)
from fql.model.env import (
    CRASH_LANDING,
    CRASH_STANCE,
    DT,
    R_CLOSE,
    R_CRASH,
    R_FAR,
    R_READY,
    R_SUCCESS,
    READY_HIGH,
    READY_LOW,
    RUNNING,
    STEP_MAX,
    STEP_MIN,
    SUCCESS,
)
from fql.model.seeding import agent_generator
from fql.model.timed import T_MAX, T_MIN

BLOCK_STEPS = 4096  # steps of uniforms drawn per block and agent (does not change any result)


@jit
def _timed_step(x_rob, x_obs, s, t, v, size, band_step):
    """:func:`fql.model.timed.timed_physics` of one episode: ``(x_rob', x_obs', reward, outcome)``."""
    x_rob_new = x_rob + s
    x_obs_new = x_obs - v * t
    far_side = x_obs_new + size
    if x_obs_new <= x_rob:
        return x_rob_new, x_obs_new, R_CRASH, CRASH_STANCE
    if x_rob_new > far_side:
        return x_rob_new, x_obs_new, R_SUCCESS, SUCCESS
    if x_rob_new >= x_obs_new:
        return x_rob_new, x_obs_new, R_CRASH, CRASH_LANDING
    unit = v * t if band_step else v * DT
    gap = x_obs_new - x_rob_new
    if gap >= READY_HIGH * unit:
        return x_rob_new, x_obs_new, R_FAR, RUNNING
    if gap >= READY_LOW * unit:
        return x_rob_new, x_obs_new, R_READY, RUNNING
    return x_rob_new, x_obs_new, R_CLOSE, RUNNING  # eq. (8)


@jit
def _choose(q, rules, ut, first, p_greedy, local):
    """Epsilon-greedy local choices on table ``q`` from the draws ``ut[first:first + 3 R]``."""
    n_a = q.shape[1]
    for c in range(N_FIRE):
        if ut[first + c] < p_greedy:
            local[c] = _pick(q, rules[c], ut[first + 2 * N_FIRE + c])
        else:
            local[c] = min(np.int64(ut[first + N_FIRE + c] * n_a), n_a - 1)


@jit
def timed_run(u, state, count, q0, q1, snaps0, snaps1, out_s, out_t, fis, cv, cd, learner, flags,
              episodes, max_steps, every, size):
    """Train one two-output agent over the block of draws ``u (T, K)``; resumable.

    ``q0`` is the pair table (joint) or the length table, ``q1`` the duration table
    (independent; unused otherwise); ``out_s``/``out_t`` the length (m) and duration (s) of
    each action of ``q0`` (joint: the pairs) and of ``q1``. ``state`` = ``[x_rob, x_obs, base,
    v_obs]``, ``count`` = ``[steps in the episode, episodes done, steps done]``; ``learner`` =
    ``[p_greedy, p_greedy_final, beta, beta_final, gamma, train_v_low, train_v_high,
    train_noise, initial_distance]``; ``flags`` = ``[has p_greedy_final, has beta_final,
    terminal_bootstrap, two tables, band v T]``. Returns the rows of ``u`` used.
    """
    p0, p1, b0, b1, gamma = learner[0], learner[1], learner[2], learner[3], learner[4]
    lo, hi, noise, d0 = learner[5], learner[6], learner[7], learner[8]
    has_p, has_b, bootstrap, two, band_step = flags[0], flags[1], flags[2], flags[3], flags[4]
    k_vel = 6 * N_FIRE if two else 3 * N_FIRE
    rules = np.empty(N_FIRE, dtype=np.int64)
    alpha = np.empty(N_FIRE)
    rules2 = np.empty(N_FIRE, dtype=np.int64)
    alpha2 = np.empty(N_FIRE)
    local0 = np.empty(N_FIRE, dtype=np.int64)
    local1 = np.empty(N_FIRE, dtype=np.int64)
    x_rob, x_obs, base, v_obs = state[0], state[1], state[2], state[3]
    n_steps, episode, total = count[0], count[1], count[2]
    t = 0
    fired = False
    while t < u.shape[0] and episode < episodes:
        ut = u[t]
        t += 1
        p_greedy = _schedule(p0, p1, has_p, episode, episodes)
        beta = _schedule(b0, b1, has_b, episode, episodes)
        if not fired:
            _fire(x_obs - x_rob, v_obs, fis, cv, cd, rules, alpha)
        _choose(q0, rules, ut, 0, p_greedy, local0)
        if two:
            _choose(q1, rules, ut, 3 * N_FIRE, p_greedy, local1)
        # eqs. (3) and (4) per component, summed in rule order
        s = alpha[0] * out_s[local0[0]]
        q_s = alpha[0] * q0[rules[0], local0[0]]
        if two:
            dt = alpha[0] * (out_t[local1[0]] - DT)
            q_t = alpha[0] * q1[rules[0], local1[0]]
        else:
            dt = alpha[0] * (out_t[local0[0]] - DT)
            q_t = 0.0
        for c in range(1, N_FIRE):
            s += alpha[c] * out_s[local0[c]]
            q_s += alpha[c] * q0[rules[c], local0[c]]
            if two:
                dt += alpha[c] * (out_t[local1[c]] - DT)
                q_t += alpha[c] * q1[rules[c], local1[c]]
            else:
                dt += alpha[c] * (out_t[local0[c]] - DT)
        duration = DT + dt
        big_q = 0.5 * (q_s + q_t) if two else q_s
        v = _velocity(base, ut[k_vel], noise)  # the velocity during the step
        x_rob, x_obs, reward, outcome = _timed_step(x_rob, x_obs, s, duration, v, size, band_step)
        v_obs = v
        n_steps += 1
        terminal = outcome != RUNNING
        truncated = not terminal and n_steps >= max_steps
        if terminal and not bootstrap:
            v_next = 0.0
        else:  # eq. (6) from the state before any reset (averaged over two tables)
            _fire(x_obs - x_rob, v_obs, fis, cv, cd, rules2, alpha2)
            v_next = _value(q0, rules2, alpha2)
            if two:
                v_next = 0.5 * (v_next + _value(q1, rules2, alpha2))
        if terminal or truncated:
            base = lo + (hi - lo) * ut[k_vel + 1]
            v_obs = _velocity(base, ut[k_vel + 2], noise)
            x_rob, x_obs, n_steps = 0.0, d0, 0
        td = reward + gamma * v_next - big_q
        dq = beta * td  # eq. (5), shared by the tables
        for c in range(N_FIRE):
            q0[rules[c], local0[c]] += dq * alpha[c]  # eq. (7)
        if two:
            for c in range(N_FIRE):
                q1[rules[c], local1[c]] += dq * alpha[c]
        total += 1
        fired = not (terminal or truncated)
        if fired:
            rules, rules2 = rules2, rules
            alpha, alpha2 = alpha2, alpha
        else:
            episode += 1
            if every > 0 and episode % every == 0:
                snaps0[episode // every - 1] = q0
                if two:
                    snaps1[episode // every - 1] = q1
    state[0], state[1], state[2], state[3] = x_rob, x_obs, base, v_obs
    count[0], count[1], count[2] = n_steps, episode, total
    return t


def draws_per_step(two: bool) -> int:
    return (6 if two else 3) * N_FIRE + 3


def train_timed_kernel(config, spec, sizes: np.ndarray, seed_indices: np.ndarray,
                       snapshot_every: int | None = None,
                       generators: list[np.random.Generator] | None = None
                       ) -> dict[str, object]:
    """Train the two-output agents ``(sizes[i], seed_indices[i])`` one after the other here.

    ``spec``: a :class:`fql.model.timed_agent.DurationSpec`. Inputs are checked by the caller
    (:func:`fql.model.timed_agent.train_timed`). Returns ``q`` (one ``(n, rules, A)`` array
    per table), ``snapshots`` (one ``(n_snap, n, rules, A)`` per table) and ``steps (n,)``.
    """
    from fql.model.agent import rule_base_for

    rb = rule_base_for(config)
    if rb.n_firing != N_FIRE:
        raise ValueError(f"rule base fires {rb.n_firing} rules: the kernel handles {N_FIRE}")
    fis, cv, cd = fis_arrays(rb)
    lengths = np.asarray(config.actions, dtype=float)
    durations = np.asarray(spec.durations, dtype=float)
    two = spec.reading == "independent" and durations.size > 1
    if two:
        out_s, out_t, shapes = lengths, durations, (lengths.size, durations.size)
    else:
        out_s, out_t = np.repeat(lengths, durations.size), np.tile(durations, lengths.size)
        shapes = (out_s.size,)
    n, n_rules = len(sizes), rb.n_rules
    every = int(snapshot_every or 0)
    n_blocks = config.episodes // every if every else 0
    learner = np.array([config.p_greedy, config.p_greedy_final or 0.0, config.beta,
                        config.beta_final or 0.0, config.gamma, config.train_v_low,
                        config.train_v_high, config.train_noise, config.initial_distance])
    flags = np.array([config.p_greedy_final is not None, config.beta_final is not None,
                      config.terminal_bootstrap, two, spec.band == "step"])
    q = [np.full((n, n_rules, a), config.q_init) for a in shapes]
    snaps = [np.zeros((n_blocks, n, n_rules, a)) for a in shapes]
    steps = np.zeros(n, dtype=np.int64)
    block = np.empty((BLOCK_STEPS, draws_per_step(two)))
    dummy_q, dummy_snap = np.zeros((1, 1)), np.zeros((0, 1, 1))
    for i in range(n):
        g = generators[i] if generators is not None else agent_generator(
            config.seed, float(sizes[i]), int(seed_indices[i]))
        first = g.random(2)
        base = config.train_v_low + (config.train_v_high - config.train_v_low) * first[0]
        state = np.array([0.0, config.initial_distance, base,
                          _velocity(base, first[1], config.train_noise)])
        count = np.zeros(3, dtype=np.int64)
        s0 = np.zeros((n_blocks, n_rules, shapes[0]))
        s1 = np.zeros((n_blocks, n_rules, shapes[1])) if two else dummy_snap
        q0 = q[0][i]
        q1 = q[1][i] if two else dummy_q
        while count[1] < config.episodes:
            g.random(out=block)
            timed_run(block, state, count, q0, q1, s0, s1, out_s, out_t, fis, cv, cd, learner,
                      flags, config.episodes, config.max_steps, every, float(sizes[i]))
        snaps[0][:, i] = s0
        if two:
            snaps[1][:, i] = s1
        steps[i] = count[2]
    return {"q": tuple(q), "snapshots": tuple(snaps), "steps": steps}


# -- greedy evaluation -----------------------------------------------------------------------
@jit
def timed_greedy(tables_s, tables_t, sizes, velocities, u, constant, v_base, amplitude, fis, cv,
                 cd, initial_distance, max_steps, band_step, outcome, n_steps, time):
    """Greedy episodes of every table pair ``(tables_s[i], tables_t[i])`` (length m, duration
    s per rule; obstacle ``sizes[i]``) under ``m`` velocity settings: ``constant`` -> at
    ``velocities[j]`` m/s throughout; otherwise ``v_base + amplitude (2 u - 1)`` redrawn every
    step from ``u[j, k]`` (column 0: before the first step). Writes ``outcome``, ``n_steps``
    and ``time`` (s) ``(n, m)``. Returns the first row ``i * m + j`` whose step left
    [STEP_MIN, STEP_MAX] m or [T_MIN, T_MAX] s (then not simulated further), or -1."""
    rules = np.empty(N_FIRE, dtype=np.int64)
    alpha = np.empty(N_FIRE)
    m = velocities.size if constant else u.shape[0]
    for r in range(tables_s.shape[0]):
        for j in range(m):
            if constant:
                base = velocities[j]
                v_obs = base
            else:
                base = v_base
                v_obs = base + amplitude * (2.0 * u[j, 0] - 1.0)
            x_rob, x_obs, elapsed = 0.0, initial_distance, 0.0
            out = RUNNING
            k = 0
            while True:
                k += 1
                _fire(x_obs - x_rob, v_obs, fis, cv, cd, rules, alpha)
                s = alpha[0] * tables_s[r, rules[0]]
                dt = alpha[0] * (tables_t[r, rules[0]] - DT)
                for c in range(1, N_FIRE):
                    s += alpha[c] * tables_s[r, rules[c]]  # eq. (3), greedy
                    dt += alpha[c] * (tables_t[r, rules[c]] - DT)
                duration = DT + dt
                if not (STEP_MIN - 1e-12 <= s <= STEP_MAX + 1e-12) or \
                        not (T_MIN - 1e-12 <= duration <= T_MAX + 1e-12):
                    return r * m + j
                v = base if constant else base + amplitude * (2.0 * u[j, k] - 1.0)
                x_rob, x_obs, _, out = _timed_step(x_rob, x_obs, s, duration, v, sizes[r],
                                                   band_step)
                v_obs = v
                elapsed += duration
                if out != RUNNING or k >= max_steps:
                    break
            outcome[r, j] = out
            n_steps[r, j] = k
            time[r, j] = elapsed
    return -1


__all__ = ["BLOCK_STEPS", "draws_per_step", "timed_greedy", "timed_run", "train_timed_kernel"]
