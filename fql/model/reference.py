"""A short scalar reference of the same model and equations, in plain Python, for the tests.

It shares no code with the batched path beyond the configuration: memberships by the triangle
formula, the collision rules and the reward written out again. Fed the same draws (see
:mod:`fql.model.train` for their order), it must produce the same q-table as :func:`train_batch`.
"""

from __future__ import annotations

import math

import numpy as np

from fql.model.config import FQLConfig

N_FIRE = 4  # firing rules of a two-input strong partition


def triangles(x: float, low: float, high: float, n: int) -> list[float]:
    """Memberships of ``x`` in ``n`` triangles centred evenly on [low, high], shoulders at ends."""
    # position t in units of the spacing; the two sets around it get 1 - w and w, w = t - floor(t)
    # (written so that a membership is exactly 0 where it should be: a 1e-17 membership would
    # nudge an untouched q-cell and break exact ties between its actions)
    t = min(max((x - low) / (high - low) * (n - 1), 0.0), n - 1.0)
    i = min(int(math.floor(t)), n - 2)
    w = t - i
    return [1.0 - w if j == i else (w if j == i + 1 else 0.0) for j in range(n)]


def distance_centres(cfg: FQLConfig) -> list[float]:
    """The distance centres (m): even, or ``low + (high - low) (i / (n - 1))**2`` ("dense")."""
    low, high, n = cfg.d_range[0], cfg.d_range[1], cfg.d_sets
    if cfg.d_centres == "even":
        return [low + (high - low) * i / (n - 1) for i in range(n)]
    return [low + (high - low) * (i / (n - 1)) ** 2 for i in range(n)]


def triangles_on(x: float, centres: list[float]) -> tuple[int, list[float]]:
    """The lower set of the firing pair and the memberships of ``x`` in triangles with their
    peaks on ``centres`` and their feet on the neighbours' (shoulders at the ends)."""
    n = len(centres)
    xc = min(max(x, centres[0]), centres[-1])
    i = 0
    while i < n - 2 and centres[i + 1] <= xc:
        i += 1
    w = (xc - centres[i]) / (centres[i + 1] - centres[i])
    return i, [1.0 - w if j == i else (w if j == i + 1 else 0.0) for j in range(n)]


def bracket(x: float, low: float, high: float, n: int) -> int:
    """Lower of the two sets whose centres enclose ``x`` (the firing pair, docs/model.md §3.2)."""
    x = min(max(x, low), high)
    return min(int(math.floor((x - low) / (high - low) * (n - 1))), n - 2)


def end_fall(x: float, centres: list[float]) -> float:
    """Triangular end sets (``set_ends = "triangles"``): outside the centres the end set's
    membership falls linearly to 0 one spacing beyond its centre; 1 inside."""
    if x < centres[0]:
        return max(1.0 - (centres[0] - x) / (centres[1] - centres[0]), 0.0)
    if x > centres[-1]:
        return max(1.0 - (x - centres[-1]) / (centres[-1] - centres[-2]), 0.0)
    return 1.0


def firing(cfg: FQLConfig, d_obs: float, v_obs: float) -> list[tuple[int, float]]:
    """The four (rule, alpha) pairs of the enclosing cell, ascending rule index (eq. 2)."""
    mv = triangles(v_obs, *cfg.v_range, cfg.v_sets)
    iv = bracket(v_obs, *cfg.v_range, cfg.v_sets)
    if cfg.d_centres == "even":
        md, jd = triangles(d_obs, *cfg.d_range, cfg.d_sets), bracket(d_obs, *cfg.d_range, cfg.d_sets)
    else:
        jd, md = triangles_on(d_obs, distance_centres(cfg))
    if cfg.set_ends == "triangles":
        lo, hi, n = cfg.v_range[0], cfg.v_range[1], cfg.v_sets
        sv = end_fall(v_obs, [lo + (hi - lo) * i / (n - 1) for i in range(n)])
        sd = end_fall(d_obs, distance_centres(cfg))
        mv, md = [m * sv for m in mv], [m * sd for m in md]
    return [(a * cfg.d_sets + b, mv[a] * md[b]) for a in (iv, iv + 1) for b in (jd, jd + 1)]


def observed_gap(cfg: FQLConfig, x_rob: float, x_obs: float, size: float) -> float:
    """d_obs (m): front foot to the near side, or to the far side (``d_obs_side = "far"``)."""
    return (x_obs + size) - x_rob if cfg.d_obs_side == "far" else x_obs - x_rob


def outcome(x_rob: float, x_obs: float, s: float, v: float, size: float, before: bool = False
            ) -> tuple[float, float, float, str]:
    """One step of the world (docs/model.md §1.2-1.4): new positions, reward (eqs. 8-9), outcome;
    ``before``: eq. (8) on the gap before the step (``band_at = "before"``, §7.18)."""
    x_rob2, x_obs2 = x_rob + s, x_obs - v
    if x_obs2 <= x_rob:
        return x_rob2, x_obs2, -2.0, "crash_stance"
    if x_rob2 > x_obs2 + size:
        return x_rob2, x_obs2, 2.0, "success"
    if x_rob2 >= x_obs2:
        return x_rob2, x_obs2, -2.0, "crash_landing"
    gap = x_obs - x_rob if before else x_obs2 - x_rob2
    r = 0.0 if gap >= 1.2 * v else (1.0 if gap >= 1.1 * v else -1.0)
    return x_rob2, x_obs2, r, "running"


def velocity_draw(cfg: FQLConfig, base: float, u: float) -> float:
    """Velocity (m/s) of one second: the base, or ``max(base + U[-a, a], 0)`` with noise ``a``,
    or ``U[train_v_low, train_v_high]`` redrawn (``train_velocity = "step"``)."""
    if cfg.train_velocity == "step":
        return cfg.train_v_low + (cfg.train_v_high - cfg.train_v_low) * u
    a = cfg.train_noise
    return max(base + a * (2.0 * u - 1.0), 0.0) if a > 0 else base


def schedule(start: float, final: float | None, episode: int, episodes: int) -> float:
    """Linear move from ``start`` (first episode) to ``final`` (last), or ``start`` if None."""
    if final is None:
        return start
    return start + (final - start) * min(1.0, episode / max(episodes - 1, 1))


def train_reference(cfg: FQLConfig, size: float, rng: np.random.Generator) -> np.ndarray:
    """Train one agent for ``cfg.episodes`` episodes, drawing from ``rng`` in the trainer's order."""
    n_a = len(cfg.actions)
    q = [[cfg.q_init] * n_a for _ in range(cfg.n_rules)]
    lam = cfg.trace_lambda
    trace = [[0.0] * n_a for _ in range(cfg.n_rules)]
    current = cfg.v_obs_mode == "current"
    lo, hi = cfg.train_v_low, cfg.train_v_high
    zero_start = cfg.v_obs_start == "zero"  # v_obs = 0 before the first step
    u0 = rng.random(2)
    base = lo + (hi - lo) * u0[0]
    v_obs = 0.0 if zero_start else velocity_draw(cfg, base, u0[1])
    x_rob, x_obs, n_steps, episode = 0.0, cfg.initial_distance, 0, 0
    while episode < cfg.episodes:
        u = rng.random(3 * N_FIRE + 3)  # explore, action, tie per rule; step, base, pre
        p_greedy = schedule(cfg.p_greedy, cfg.p_greedy_final, episode, cfg.episodes)
        beta = schedule(cfg.beta, cfg.beta_final, episode, cfg.episodes)
        fire = firing(cfg, observed_gap(cfg, x_rob, x_obs, size), v_obs)
        chosen, y, big_q = [], 0.0, 0.0
        for slot, (k, a) in enumerate(fire):
            best = max(q[k])
            ties = [j for j in range(n_a) if q[k][j] == best]
            if u[slot] < p_greedy:
                j = ties[min(int(u[2 * N_FIRE + slot] * len(ties)), len(ties) - 1)]
            else:
                j = min(int(u[N_FIRE + slot] * n_a), n_a - 1)
            chosen.append((k, j, a))
            y += a * cfg.actions[j]  # eq. (3)
            big_q += a * q[k][j]  # eq. (4)
        if cfg.set_ends == "triangles":  # strengths sum to < 1 outside the centres
            y = max(y, 0.1)
        drawn = velocity_draw(cfg, base, u[3 * N_FIRE])
        v = v_obs if current else drawn  # velocity during this step
        d_before = observed_gap(cfg, x_rob, x_obs, size)
        x_rob, x_obs, r, out = outcome(x_rob, x_obs, y, v, size, cfg.band_at == "before")
        n_steps += 1
        v_obs = drawn
        if cfg.v_obs_mode == "gap":  # the change of d_obs over the step just past, per 1 s
            v_obs = (d_before - observed_gap(cfg, x_rob, x_obs, size)) / 1.0
        end = out != "running"
        truncated = not end and n_steps >= cfg.max_steps
        v_next = sum(a * max(q[k]) for k, a in firing(cfg, observed_gap(cfg, x_rob, x_obs, size),
                                                         v_obs))  # eq. (6)
        if end and not cfg.terminal_bootstrap:
            v_next = 0.0
        dq = beta * (r + cfg.gamma * v_next - big_q)  # eq. (5)
        if lam == 0:
            for k, j, a in chosen:
                q[k][j] += dq * a  # eq. (7)
        else:  # eq. (7) with eligibility traces: e <- gamma lambda e + alpha, q += dQ e
            for row in trace:
                for j in range(n_a):
                    row[j] *= cfg.gamma * lam
            for k, j, a in chosen:
                trace[k][j] += a
            for k in range(cfg.n_rules):
                for j in range(n_a):
                    q[k][j] += dq * trace[k][j]
        if end or truncated:
            episode += 1
            base = lo + (hi - lo) * u[3 * N_FIRE + 1]
            v_obs = 0.0 if zero_start else velocity_draw(cfg, base, u[3 * N_FIRE + 2])
            x_rob, x_obs, n_steps = 0.0, cfg.initial_distance, 0
            trace = [[0.0] * n_a for _ in range(cfg.n_rules)]
    return np.array(q)


def test_steps_reference(q: np.ndarray, cfg: FQLConfig, u: list[float] | None = None) -> list[float]:
    """The greedy step (m) of every rule of one table ``q (rules, A)`` at test time: the first
    best action, or with ``u`` (one uniform per rule) the ``floor(u_k count)``-th of the tied."""
    out = []
    for k, row in enumerate(np.asarray(q, dtype=float).tolist()):
        ties = [j for j, x in enumerate(row) if x == max(row)]
        j = ties[0] if u is None else ties[min(int(math.floor(u[k] * len(ties))), len(ties) - 1)]
        out.append(cfg.actions[j])
    return out


test_steps_reference.__test__ = False  # not a test
