"""A short scalar reference of the two-output FQL (docs/model.md §9), in plain Python, for
the tests.

It shares no code with the batched path (:mod:`fql.model.timed_agent`) beyond the
configuration: the firing rules, the velocity draw and the schedules are those of the
one-output reference :mod:`fql.model.reference`; the step with a duration, the collision rules
and eq. (8) with its two bands are written out again. Fed the same draws (order in
:mod:`fql.model.timed_agent`), it must produce the same q-tables as
:func:`fql.model.timed_agent.train_timed`.
"""

from __future__ import annotations

import numpy as np

from fql.model.config import FQLConfig
from fql.model.reference import N_FIRE, firing, schedule, velocity_draw


def timed_outcome(x_rob: float, x_obs: float, s: float, t: float, v: float, size: float,
                  band: str = "nominal") -> tuple[float, float, float, str]:
    """One step of length ``s`` (m) and duration ``t`` (s): positions, reward, outcome."""
    x_rob2, x_obs2 = x_rob + s, x_obs - v * t
    if x_obs2 <= x_rob:
        return x_rob2, x_obs2, -2.0, "crash_stance"
    if x_rob2 > x_obs2 + size:
        return x_rob2, x_obs2, 2.0, "success"
    if x_rob2 >= x_obs2:
        return x_rob2, x_obs2, -2.0, "crash_landing"
    unit = v * 1.0 if band == "nominal" else v * t
    gap = x_obs2 - x_rob2
    r = 0.0 if gap >= 1.2 * unit else (1.0 if gap >= 1.1 * unit else -1.0)
    return x_rob2, x_obs2, r, "running"


def _choose(q_row: list[float], u_explore: float, u_action: float, u_tie: float,
            p_greedy: float) -> int:
    n = len(q_row)
    if u_explore < p_greedy:
        best = max(q_row)
        ties = [j for j in range(n) if q_row[j] == best]
        return ties[min(int(u_tie * len(ties)), len(ties) - 1)]
    return min(int(u_action * n), n - 1)


def train_timed_reference(cfg: FQLConfig, durations: tuple[float, ...], reading: str, band: str,
                          size: float, rng: np.random.Generator) -> list[np.ndarray]:
    """Train one agent; returns its q-tables: ``[pairs]`` (joint, or one duration) or
    ``[lengths, durations]`` (independent)."""
    lengths = list(cfg.actions)
    two = reading == "independent" and len(durations) > 1
    if two:
        outputs = [lengths, list(durations)]
    else:  # pair i_s * n_T + i_T
        outputs = [[(s, t) for s in lengths for t in durations]]
    q = [[[cfg.q_init] * len(out) for _ in range(cfg.n_rules)] for out in outputs]
    lo, hi = cfg.train_v_low, cfg.train_v_high
    u0 = rng.random(2)
    base = lo + (hi - lo) * u0[0]
    v_obs = velocity_draw(cfg, base, u0[1])
    x_rob, x_obs, n_steps, episode = 0.0, cfg.initial_distance, 0, 0

    def value(fire) -> float:  # eq. (6), averaged over the tables
        vals = [sum(a * max(table[k]) for k, a in fire) for table in q]
        return vals[0] if len(vals) == 1 else 0.5 * (vals[0] + vals[1])

    while episode < cfg.episodes:
        u = rng.random((6 if two else 3) * N_FIRE + 3)
        p_greedy = schedule(cfg.p_greedy, cfg.p_greedy_final, episode, cfg.episodes)
        beta = schedule(cfg.beta, cfg.beta_final, episode, cfg.episodes)
        fire = firing(cfg, x_obs - x_rob, v_obs)
        chosen = []  # (table, rule, index, alpha)
        qs = []
        s, dt = 0.0, 0.0
        for j, table in enumerate(q):
            qj = 0.0
            for slot, (k, a) in enumerate(fire):
                i = _choose(table[k], u[3 * j * N_FIRE + slot], u[(3 * j + 1) * N_FIRE + slot],
                            u[(3 * j + 2) * N_FIRE + slot], p_greedy)
                chosen.append((j, k, i, a))
                qj += a * table[k][i]  # eq. (4)
                if two:
                    if j == 0:
                        s += a * lengths[i]  # eq. (3), length
                    else:
                        dt += a * (durations[i] - 1.0)  # eq. (3), duration
                else:
                    s += a * outputs[0][i][0]
                    dt += a * (outputs[0][i][1] - 1.0)
            qs.append(qj)
        big_q = qs[0] if len(qs) == 1 else 0.5 * (qs[0] + qs[1])
        t = 1.0 + dt
        v = velocity_draw(cfg, base, u[-3])  # velocity during this step
        x_rob, x_obs, r, out = timed_outcome(x_rob, x_obs, s, t, v, size, band)
        n_steps += 1
        v_obs = v
        end = out != "running"
        truncated = not end and n_steps >= cfg.max_steps
        v_next = value(firing(cfg, x_obs - x_rob, v_obs))
        if end and not cfg.terminal_bootstrap:
            v_next = 0.0
        dq = beta * (r + cfg.gamma * v_next - big_q)  # eq. (5), shared
        for j, k, i, a in chosen:
            q[j][k][i] += dq * a  # eq. (7)
        if end or truncated:
            episode += 1
            base = lo + (hi - lo) * u[-2]
            v_obs = velocity_draw(cfg, base, u[-1])
            x_rob, x_obs, n_steps = 0.0, cfg.initial_distance, 0
    return [np.array(table) for table in q]
