"""Speed of the step-duration planners' compiled engines against their numpy/Python second
engines (``make bench``; not a test).

For obstacle size 0.2 m and the 5 candidate durations, on the grid of notebook 12 (2001 gaps x
161 lengths): the DP solve (compiled sweeps against numpy), the DP policy on the random-velocity
trials (compiled decisions against numpy), and the A* planner on the random-velocity trials
(compiled search against Python); CPU seconds (``time.process_time``, one repeat), the ratio, and
whether the two engines agree bit for bit (values; outcomes and step counts per trial).

    python bench/bench_timed_planners.py [--trials N]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from bench import machine  # bench/bench.py (this folder is on the path)
from fql.model.config import PAPER
from fql.model.env import DURATIONS
from fql.model.policy import run_policy
from fql.model.protocols import random_velocity_uniforms
from fql.model.velocity import NoisyVelocity
from fql.planners.timed_dp import solve_timed_dp, solve_timed_dp_numpy
from fql.planners.timed_search import TimedSearchPlanner


def cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000, help="random-velocity trials")
    args = ap.parse_args(argv)
    if args.trials < 1:
        ap.error(f"--trials={args.trials} is invalid: allowed >= 1")
    size, cfg, vel = 0.2, PAPER, NoisyVelocity(0.1, 0.1)
    u = random_velocity_uniforms(cfg, args.trials)
    print(f"machine at start: {machine()}")
    solve_timed_dp(size, n_d=11, n_lengths=3)  # load the compiled code
    TimedSearchPlanner(size, cfg).decide_batch(np.array([1.0]), np.array([0.1]))
    rows, ok = [], True
    c_new, new = cpu(lambda: solve_timed_dp(size, 0.1, 0.1, cfg, 2001, 161, DURATIONS))
    c_old, old = cpu(lambda: solve_timed_dp_numpy(size, 0.1, 0.1, cfg, 2001, 161, DURATIONS))
    same = new.value.tobytes() == old.value.tobytes()
    ok &= same
    rows.append(("DP solve", c_new, c_old, same))

    def trials(decide):
        return cpu(lambda: run_policy(lambda r, d, v: decide(d, v), args.trials, size, vel, cfg, u))

    c_new, r_new = trials(lambda d, v: new.action_for(d))
    c_old, r_old = trials(lambda d, v: new.action_for_numpy(d))
    same = all(np.array_equal(a, b) for a, b in zip(r_new, r_old, strict=True))
    ok &= same
    rows.append((f"DP policy, {args.trials} trials", c_new, c_old, same))
    planner = TimedSearchPlanner(size, cfg)

    def python(d, v):
        pairs = [planner.decide_python(a, b) for a, b in zip(d.tolist(), v.tolist(), strict=True)]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    c_new, r_new = trials(planner.decide_batch)
    c_old, r_old = trials(python)
    same = all(np.array_equal(a, b) for a, b in zip(r_new, r_old, strict=True))
    ok &= same
    rows.append((f"A* search, {args.trials} trials", c_new, c_old, same))
    print(f"{'':28s} {'compiled':>10s} {'second':>10s} {'ratio':>7s}  identical")
    for name, a, b, s in rows:
        print(f"{name:28s} {a:9.2f}s {b:9.2f}s {b / a:6.1f}x  {s}")
    print(f"machine at end: {machine()}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
