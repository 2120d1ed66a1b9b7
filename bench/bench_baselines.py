"""Per-decision time of the baselines beside the FQL planner, and the speed of the planners'
engines (``make bench``; not a test).

(a) Planners, each trained or solved once here for one obstacle size (default 0.1 m), with 1 s
steps and with the 5 candidate durations (``fql.model.env.DURATIONS``):
- FQL ``GreedyPlanner`` (paper preset, seed 0, ``fql.model.train.train_batch``);
- tabular Q-learning ``TabularPlanner`` (11 x 6 cells, seed 0, ``fql.planners.tabular.train_tabular``);
- the DP policy (``fql.planners.dp.solve_dp``, 2001 gaps x 321 steps; a decision is a one-step look-ahead);
- the A* ``SearchPlanner`` (a fresh plan per decision, as at every double support), compiled and
  in Python.

Every planner decides on the same states: the observations ``(d_obs, v_obs)`` met by the search
planner in the random-velocity protocol (``v_k = 0.1 + U[-0.1, 0.1]``, the first trials of
``fql.model.protocols.random_velocity_uniforms``), so the states are the ones a planner really meets.
One decision (``decide``, one state) is timed call by call with ``time.perf_counter_ns``; the
table gives the median over all calls of all repeats, the 90th percentile, and for the planners
with a vectorised ``decide_batch`` the time per state of one call on all states. Medians of one
run, wall clock.

(b) Engines, for obstacle size 0.2 m on the grid of notebook 12 (2001 gaps x 161 lengths), with
1 s steps and with the 5 durations: the DP solve (compiled sweeps against numpy), the DP policy
on the random-velocity trials (compiled decisions against numpy), the A* planner on the trials
(compiled search against Python) and tabular Q training (compiled against numpy, 8 agents x
2000 episodes); CPU seconds (``time.process_time``, one repeat), the ratio, and whether the two
engines agree bit for bit (values; outcomes per trial; q-tables).

    python bench/bench_baselines.py [--size L] [--trials N] [--repeats R] [--engine-trials N]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from bench import machine  # bench/bench.py (this folder is on the path)
from fql.model.config import PAPER
from fql.model.env import DURATIONS
from fql.model.policy import GreedyPlanner
from fql.model.protocols import random_velocity_uniforms
from fql.model.train import train_batch
from fql.model.velocity import NoisyVelocity
from fql.planners.dp import simulate_dp, solve_dp
from fql.planners.search import SearchPlanner, run_search
from fql.planners.tabular import TabularGrid, TabularPlanner, train_tabular

SETTINGS = {"1 s": (1.0,), "5 durations": DURATIONS}


def visited_states(size: float, trials: int) -> tuple[np.ndarray, np.ndarray]:
    """The observations met by the search planner on the first ``trials`` random-velocity trials."""
    seen_d, seen_v = [], []

    class Recording(SearchPlanner):
        def decide_batch(self, d: np.ndarray, v: np.ndarray) -> np.ndarray:
            seen_d.append(np.array(d, dtype=float))
            seen_v.append(np.array(v, dtype=float))
            return super().decide_batch(d, v)

    run_search(Recording(size, PAPER), NoisyVelocity(0.1, 0.1), trials, PAPER,
               random_velocity_uniforms(PAPER, trials))
    return np.concatenate(seen_d), np.concatenate(seen_v)


def time_calls(one, d: np.ndarray, v: np.ndarray, repeats: int) -> np.ndarray:
    """Wall time (us) of every single call ``one(d_i, v_i)``, all repeats."""
    dl, vl = d.tolist(), v.tolist()
    for a, b in zip(dl[:50], vl[:50], strict=True):  # warm-up
        one(a, b)
    out = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        for a, b in zip(dl, vl, strict=True):
            t0 = clock()
            one(a, b)
            out.append(clock() - t0)
    return np.asarray(out) / 1000.0


def time_batch(decide, d: np.ndarray, v: np.ndarray, repeats: int) -> float:
    """Median wall time (us) per state of one vectorised ``decide_batch`` on all states."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        decide(d, v)
        times.append(time.perf_counter() - t0)
    return 1e6 * float(np.median(times)) / d.size


def cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def decisions(size: float, trials: int, repeats: int) -> None:
    """Table (a)."""
    cfg = PAPER
    print(f"# Per-decision time of the planners (L_obs = {size:g} m)\n")
    t0 = time.perf_counter()
    d, v = visited_states(size, trials)
    fql = GreedyPlanner(train_batch(cfg, [size], [0]).q[0], cfg)
    grid = TabularGrid.like_fis(cfg)
    planners = [("FQL GreedyPlanner (66 rules)", fql.decide, fql.decide_batch)]
    search = SearchPlanner(size, cfg, compiled=False)
    for name, durations in SETTINGS.items():
        q = train_tabular(cfg, np.array([size]), np.array([0]), grid, durations=durations).q[0]
        tab = TabularPlanner(q, grid, cfg, durations)
        dp = solve_dp(size, 0.1, 0.1, cfg, n_d=2001, n_actions=321, durations=durations)
        fast = SearchPlanner(size, cfg, durations=durations)
        slow = SearchPlanner(size, cfg, durations=durations, compiled=False)
        planners += [
            (f"tabular Q ({grid.label} cells), {name}", tab.decide, tab.decide_batch),
            (f"DP policy ({dp.d_grid.size} gaps x {dp.actions.size} steps, look-ahead), {name}",
             dp.decide, dp.decide_batch),
            (f"A* search (fresh plan, compiled), {name}", fast.decide, fast.decide_batch),
            (f"A* search (fresh plan, Python), {name}", slow.decide, None),
        ]
    print(f"set-up (training, DP solves, state collection): {time.perf_counter() - t0:.1f} s; "
          f"{d.size} states from {trials} random-velocity trials, {repeats} passes\n")
    print("| planner | one decision, median (us) | 90th percentile (us) | vectorised, per state (us) |")
    print("|---|---|---|---|")
    for name, one, batch in planners:
        t = time_calls(one, d, v, repeats)
        b = f"{time_batch(batch, d, v, repeats):.3f}" if batch is not None else "n/a"
        print(f"| {name} | {np.median(t):.2f} | {np.percentile(t, 90):.2f} | {b} |")
    expanded = []
    for a, b in zip(d.tolist(), v.tolist(), strict=True):
        search.plan(a, b)
        expanded.append(search.expansions)
    print(f"\nA* nodes expanded per plan (1 s): median {np.median(expanded):.0f}, max {max(expanded)}")


def engine_rows(name: str, durations: tuple[float, ...], size: float, trials: int) -> list[tuple]:
    """Rows of table (b) for one setting: (engine, compiled s, second s, identical)."""
    cfg, vel = PAPER, NoisyVelocity(0.1, 0.1)
    u = random_velocity_uniforms(cfg, trials)
    tab_cfg, sizes, seeds = cfg.replace(episodes=2000), np.full(8, size), np.arange(8)

    def both(run):
        (c_new, a), (c_old, b) = cpu(lambda: run(True)), cpu(lambda: run(False))
        return c_new, c_old, a.tobytes() == b.tobytes()

    new = solve_dp(size, 0.1, 0.1, cfg, 2001, 161, durations=durations)
    return [
        (f"DP solve, {name}", *both(lambda c: solve_dp(size, 0.1, 0.1, cfg, 2001, 161, durations=durations,
                                                       compiled=c).value)),
        (f"DP policy, {trials} trials, {name}", *both(lambda c: simulate_dp(new, cfg, u, c))),
        (f"A* search, {trials} trials, {name}", *both(lambda c: run_search(
            SearchPlanner(size, cfg, durations=durations, compiled=c), vel, trials, cfg, u))),
        (f"tabular Q, 8 x 2000 episodes, {name}", *both(lambda c: train_tabular(
            tab_cfg, sizes, seeds, durations=durations, compiled=c).q)),
    ]


def engines(trials: int) -> bool:
    """Table (b); whether every pair of engines agreed."""
    size = 0.2
    solve_dp(size, n_d=11, n_actions=3, durations=DURATIONS)  # load the compiled code
    SearchPlanner(size, PAPER, durations=DURATIONS).decide(1.0, 0.1)
    train_tabular(PAPER.replace(episodes=2), np.array([size]), np.array([0]), durations=DURATIONS)
    rows = [r for name, durations in SETTINGS.items() for r in engine_rows(name, durations, size, trials)]
    print(f"\n# Engines (L_obs = {size:g} m): compiled against the second engine\n")
    print("| engine | compiled (s) | second (s) | ratio | identical |")
    print("|---|---|---|---|---|")
    for name, a, b, same in rows:
        print(f"| {name} | {a:.3f} | {b:.3f} | {b / a:.1f}x | {same} |")
    return all(r[3] for r in rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=float, default=0.1, help="obstacle size (m)")
    ap.add_argument("--trials", type=int, default=200, help="random-velocity trials giving the states")
    ap.add_argument("--repeats", type=int, default=5, help="passes over the states")
    ap.add_argument("--engine-trials", type=int, default=1000, help="random-velocity trials of (b)")
    args = ap.parse_args(argv)
    if not 0 < args.size <= 0.4:
        ap.error(f"--size={args.size} is invalid: allowed (0, 0.4] m")
    for name in ("trials", "repeats", "engine_trials"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')}={getattr(args, name)} is invalid: allowed >= 1")
    print(f"machine at start: {machine()}\n")
    decisions(args.size, args.trials, args.repeats)
    ok = engines(args.engine_trials)
    print(f"\nmachine at end: {machine()}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
