"""Tabular Watkins Q-learning over (length, duration) pairs (docs/model.md §9).

As :func:`fql.planners.tabular.train_tabular` (same grid of cells over ``(d_obs, v_obs)``,
same reward, episodes, training velocities, draws and streams), with every action a pair
``(s, T)`` of a candidate length and duration (pair ``i_s * n_T + i_T``) and the world of
:mod:`fql.model.timed`. With the single duration 1 s it is the one-duration tabular learner,
bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fql.model.agent import pick_tied
from fql.model.config import FQLConfig, refuse_readings
from fql.model.env import DURATIONS, RUNNING, BatchStepOverEnv, check_duration_set
from fql.model.policy import run_policy
from fql.model.train import agent_rows
from fql.model.velocity import ConstantVelocity, NoisyVelocity, UniformConstantVelocity
from fql.planners.tabular import DRAWS, TabularGrid, tabular_generator
from fql.planners.tabular_compiled import train_tabular_kernel
from fql.runtime.seeding import DrawBuffer


@dataclass
class TimedTabular:
    """q-tables ``(n, cells, pairs)`` of agents ``(sizes[i], seeds[i])``; pair lengths (m) and
    durations (s)."""

    q: np.ndarray
    sizes: np.ndarray
    seeds: np.ndarray
    grid: TabularGrid
    pair_s: np.ndarray
    pair_t: np.ndarray


def train_timed_tabular(cfg: FQLConfig, sizes: np.ndarray, seed_indices: np.ndarray,
                        grid: TabularGrid | None = None, durations: tuple[float, ...] = DURATIONS,
                        block: int = 512, compiled: bool = True) -> TimedTabular:
    """Watkins Q-learning over (length, duration) pairs, one agent per row. ``compiled``
    (default) runs :func:`fql.planners.tabular_compiled.train_tabular_kernel` over the pairs
    (bit-identical q-tables, agents over the default executor); ``False`` the numpy lock-step
    loop below (the second engine)."""
    refuse_readings(cfg, "durations")
    sizes, seeds = agent_rows(sizes, seed_indices)
    durations = check_duration_set(durations)
    grid = grid or TabularGrid.like_fis(cfg)
    n = sizes.size
    pair_s = np.repeat(np.asarray(cfg.actions, dtype=float), len(durations))
    pair_t = np.tile(np.asarray(durations, dtype=float), len(cfg.actions))
    n_a = pair_s.size
    gens = [tabular_generator(cfg.seed, s, i) for s, i in zip(sizes, seeds, strict=True)]
    if compiled:
        q, _ = train_tabular_kernel(cfg, sizes, gens, (grid.n_d, grid.n_v, tuple(grid.d_range),
                                                       tuple(grid.v_range)), pairs=(pair_s, pair_t))
        return TimedTabular(q, sizes, seeds, grid, pair_s, pair_t)
    env = BatchStepOverEnv(n, sizes, UniformConstantVelocity(cfg.train_v_low, cfg.train_v_high),
                        cfg.initial_distance, cfg.max_steps)
    first = np.array([g.random(2) for g in gens])
    env.reset_rows(np.arange(n), first[:, 0], first[:, 1])
    q = np.full((n, grid.n_cells, n_a), cfg.q_init)
    qf = q.reshape(-1)
    base = np.arange(n) * grid.n_cells
    a_off = np.arange(n_a)[:, None]
    episodes = np.zeros(n, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    draws = DrawBuffer(gens, DRAWS, block)
    cell = base + grid.cell(env.x_obs - env.x_rob, env.v_obs)
    while active.any():
        u = draws.next()
        qa = qf[cell * n_a + a_off]  # (A, n)
        greedy = pick_tied(qa == qa.max(axis=0), u[2])
        rand = np.minimum((u[1] * n_a).astype(np.int64), n_a - 1)
        a = np.where(u[0] < cfg.p_greedy, greedy, rand)
        reward, outcome, truncated, _ = env.advance(pair_s[a], u[3], duration=pair_t[a])
        terminal = outcome != RUNNING
        cell_pre = base + grid.cell(env.x_obs - env.x_rob, env.v_obs)
        v_next = qf[cell_pre * n_a + a_off].max(axis=0)
        if not cfg.terminal_bootstrap:
            v_next = np.where(terminal, 0.0, v_next)
        idx = np.flatnonzero(terminal | truncated)
        if idx.size:
            env.reset_rows(idx, u[4, idx], u[5, idx])
        flat = cell * n_a + a
        qf[flat] += np.where(active, cfg.beta * (reward + cfg.gamma * v_next - qf[flat]), 0.0)
        if idx.size:
            episodes[idx[active[idx]]] += 1
            active = episodes < cfg.episodes
            cell = base + grid.cell(env.x_obs - env.x_rob, env.v_obs)
        else:
            cell = cell_pre
    return TimedTabular(q, sizes, seeds, grid, pair_s, pair_t)


def _decider(tab: TimedTabular, rows: np.ndarray, m: int):
    """Greedy decisions of episodes ``k`` played by agent ``rows[k // m]`` (m episodes each)."""
    best = np.argmax(tab.q[rows], axis=-1)  # (len(rows), cells), first best on ties
    flat = best.reshape(-1)
    offset = np.repeat(np.arange(best.shape[0]) * tab.grid.n_cells, m)

    def decide(episodes, d, v):
        p = flat[offset[episodes] + tab.grid.cell(d, v)]
        return tab.pair_s[p], tab.pair_t[p]

    return decide


def timed_tabular_constant(tab: TimedTabular, rows: np.ndarray, velocities: np.ndarray,
                           cfg: FQLConfig) -> np.ndarray:
    """Outcome codes ``(len(rows), m)``: agent ``rows[i]`` at each constant velocity (m/s)."""
    vel = np.asarray(velocities, dtype=float)
    rows = np.asarray(rows)
    m = vel.size
    r = np.repeat(rows, m)
    out, _ = run_policy(_decider(tab, rows, m), r.size, tab.sizes[r],
                        ConstantVelocity(np.tile(vel, rows.size)), cfg)
    return out.reshape(rows.size, m)


def timed_tabular_random(tab: TimedTabular, rows: np.ndarray, cfg: FQLConfig, uniforms: np.ndarray,
                         base: float = 0.1, amplitude: float = 0.1) -> np.ndarray:
    """Outcome codes ``(len(rows), trials)`` on the random-velocity trials ``uniforms``."""
    rows = np.asarray(rows)
    m = uniforms.shape[0]
    r = np.repeat(rows, m)
    out, _ = run_policy(_decider(tab, rows, m), r.size, tab.sizes[r],
                        NoisyVelocity(base, amplitude), cfg, np.tile(uniforms, (rows.size, 1)))
    return out.reshape(rows.size, m)


__all__ = ["TimedTabular", "timed_tabular_constant", "timed_tabular_random", "train_timed_tabular"]
