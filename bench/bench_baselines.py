"""Per-decision time of the baselines beside the FQL planner (``make bench``; not a test).

Planners, each trained or solved once here for one obstacle size (default 0.1 m):
- FQL ``GreedyPlanner`` (paper preset, seed 0, ``fql.model.train.train_batch``);
- tabular Q-learning ``TabularPlanner`` (11 x 6 cells, seed 0, ``fql.planners.tabular.train_tabular``);
- the DP policy (``fql.planners.dp.solve_dp``, 2001 gaps x 321 steps; a decision is a one-step look-ahead);
- the A* ``SearchPlanner`` (a fresh plan per decision, as at every double support).

Every planner decides on the same states: the observations ``(d_obs, v_obs)`` met by the search
planner in the random-velocity protocol (``v_k = 0.1 + U[-0.1, 0.1]``, the first trials of
``fql.model.protocols.random_velocity_uniforms``), so the states are the ones a planner really meets.
One decision (``decide_one`` / ``decide``, plain Python, one state) is timed call by call with
``time.perf_counter_ns``; the table gives the median over all calls of all repeats, the 90th
percentile, and for the planners with a vectorised ``decide`` the time per state of one call on
all states. Medians of one run, wall clock.

    python bench/bench_baselines.py [--size L] [--trials N] [--repeats R]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from fql.model.config import PAPER
from fql.model.policy import GreedyPlanner, run_policy
from fql.model.protocols import random_velocity_uniforms
from fql.model.train import train_batch
from fql.model.velocity import NoisyVelocity
from fql.planners.dp import solve_dp
from fql.planners.search import SearchPlanner
from fql.planners.tabular import TabularGrid, TabularPlanner, train_tabular


def machine() -> str:
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return (f"{platform.machine()}, nproc {os.cpu_count()}, Python {platform.python_version()}, "
            f"numpy {np.__version__}, load average {load}")


def visited_states(size: float, trials: int) -> tuple[np.ndarray, np.ndarray]:
    """The observations met by the search planner on the first ``trials`` random-velocity trials."""
    seen_d, seen_v = [], []

    class Recording(SearchPlanner):
        def decide_batch(self, d: np.ndarray, v: np.ndarray) -> np.ndarray:
            seen_d.append(np.array(d, dtype=float))
            seen_v.append(np.array(v, dtype=float))
            return super().decide_batch(d, v)

    run_policy(Recording(size, PAPER), trials, size, NoisyVelocity(0.1, 0.1), PAPER,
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=float, default=0.1, help="obstacle size (m)")
    ap.add_argument("--trials", type=int, default=200, help="random-velocity trials giving the states")
    ap.add_argument("--repeats", type=int, default=5, help="passes over the states")
    args = ap.parse_args()
    if not 0 < args.size <= 0.4:
        raise SystemExit(f"--size={args.size} is invalid: allowed (0, 0.4] m")
    if args.trials < 1 or args.repeats < 1:
        raise SystemExit("--trials and --repeats must be >= 1")
    size, cfg = args.size, PAPER

    print(f"# Per-decision time of the planners (L_obs = {size:g} m)\n")
    print(f"machine: {machine()}\n")
    t0 = time.perf_counter()
    d, v = visited_states(size, args.trials)
    fql = GreedyPlanner(train_batch(cfg, [size], [0]).q[0], cfg)
    grid = TabularGrid.like_fis(cfg)
    tab = TabularPlanner(train_tabular(cfg, np.array([size]), np.array([0]), grid).q[0], grid, cfg)
    dp = solve_dp(size, 0.1, 0.1, cfg, n_d=2001, n_actions=321)
    search = SearchPlanner(size, cfg)
    print(f"set-up (training, DP solve, state collection): {time.perf_counter() - t0:.1f} s; "
          f"{d.size} states from {args.trials} random-velocity trials, {args.repeats} passes\n")

    planners = [
        ("FQL GreedyPlanner (66 rules)", fql.decide, fql.decide_batch),
        (f"tabular Q ({grid.label} cells)", tab.decide, tab.decide_batch),
        (f"DP policy ({dp.d_grid.size} gaps x {dp.actions.size} steps, look-ahead)", dp.decide,
         dp.decide_batch),
        ("A* search (fresh plan)", search.decide, None),
    ]
    print("| planner | one decision, median (us) | 90th percentile (us) | vectorised, per state (us) |")
    print("|---|---|---|---|")
    for name, one, batch in planners:
        t = time_calls(one, d, v, args.repeats)
        b = f"{time_batch(batch, d, v, args.repeats):.3f}" if batch is not None else "n/a"
        print(f"| {name} | {np.median(t):.2f} | {np.percentile(t, 90):.2f} | {b} |")
    expanded = []
    for a, b in zip(d.tolist(), v.tolist(), strict=True):
        search.plan(a, b)
        expanded.append(search.expansions)
    print(f"\nA* nodes expanded per plan: median {np.median(expanded):.0f}, max {max(expanded)}")


if __name__ == "__main__":
    main()
