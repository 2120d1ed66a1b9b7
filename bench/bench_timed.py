"""Throughput of the two-output (step-duration) FQL trainers (``make bench``; not a test).

120 agents (30 seeds x 4 obstacle sizes) of the paper preset choosing among the 5 candidate
durations, for each reading of the two outputs (joint, independent): the compiled kernel on one
core (``fql.model.timed_agent.train_timed``, ``executor=None``), the kernel on a pool of 2 worker
processes, and the numpy lock-step trainer (``train_timed_numpy``), in one run; medians over
repeats (wall clock, ``time.perf_counter``), the ratios between them, and the q-tables of the
three compared bit for bit. Then the greedy evaluation of the joint agents (constant-velocity
sweep at 1,000 velocities and 1,000 random-velocity trials per size), compiled against numpy.

    python bench/bench_timed.py [--episodes N] [--repeats R] [--numpy-repeats R]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from bench import machine, timed  # bench/bench.py (this folder is on the path)
from fql.model.config import PAPER
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.model.timed_agent import (
    DurationSpec,
    TimedAgents,
    timed_constant,
    timed_constant_numpy,
    timed_random,
    timed_random_numpy,
    train_timed,
    train_timed_numpy,
)
from fql.runtime.parallel import process_pool


def same(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a[0], b[0], strict=True)) and \
        np.array_equal(a[1], b[1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=PAPER.episodes, help="episodes per agent")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the kernel runs")
    ap.add_argument("--numpy-repeats", type=int, default=1, help="repeats of the numpy runs")
    args = ap.parse_args(argv)
    for name in ("episodes", "repeats", "numpy_repeats"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')}={getattr(args, name)} is invalid: allowed >= 1")
    cfg = PAPER.replace(episodes=args.episodes)
    sizes = np.repeat(cfg.obstacle_sizes, cfg.n_seeds)
    seeds = np.tile(np.arange(cfg.n_seeds), len(cfg.obstacle_sizes))
    work = sizes.size * args.episodes
    print(f"machine at start: {machine()}")
    print(f"two-output FQL, paper preset, durations {{0.6, ..., 1.4}} s: {cfg.n_seeds} seeds x "
          f"{len(cfg.obstacle_sizes)} sizes = {sizes.size} agents x {args.episodes} episodes")
    pool = process_pool(2)
    rows, ok = [], True
    kept = None
    for reading in ("joint", "independent"):
        spec = DurationSpec(reading=reading)
        train_timed(cfg.replace(episodes=2), spec, sizes[:1], seeds[:1], executor=None)  # load
        train_timed(cfg.replace(episodes=2), spec, sizes, seeds, executor=pool)  # start workers
        k1, k1_cpu, r1 = timed(lambda s=spec: train_timed(cfg, s, sizes, seeds, executor=None),
                               args.repeats)
        k2, _, r2 = timed(lambda s=spec: train_timed(cfg, s, sizes, seeds, executor=pool),
                          args.repeats)
        nb, nb_cpu, rn = timed(lambda s=spec: train_timed_numpy(cfg, s, sizes, seeds, progress=False),
                               args.numpy_repeats)
        identical = same(r1, rn) and same(r2, rn)
        ok = ok and identical
        rows += [
            (f"{reading}: kernel, 1 core", f"{k1:.3f} s",
             f"median of {args.repeats}; CPU {k1_cpu:.3f} s; {work / k1:,.0f} agent-episodes/s"),
            (f"{reading}: kernel, 2 worker processes", f"{k2:.3f} s", f"median of {args.repeats}"),
            (f"{reading}: numpy lock-step trainer", f"{nb:.2f} s",
             f"median of {args.numpy_repeats}; CPU {nb_cpu:.2f} s"),
            (f"{reading}: ratio numpy / kernel 1 core", f"{nb / k1:.1f} x",
             f"on CPU time {nb_cpu / k1_cpu:.1f} x"),
            (f"{reading}: ratio 2 workers / 1 core", f"{k1 / k2:.2f} x", "speed-up, wall"),
            (f"{reading}: q-tables kernel 1 core = 2 workers = numpy", "yes" if identical else "NO",
             "np.array_equal"),
        ]
        if reading == "joint":
            kept = (spec, r1)
    spec, r1 = kept
    shape = (len(cfg.obstacle_sizes), cfg.n_seeds)
    agents = TimedAgents(tuple(q.reshape(*shape, *q.shape[1:]) for q in r1[0]),
                         np.asarray(cfg.obstacle_sizes, dtype=float), np.arange(cfg.n_seeds), cfg,
                         spec, r1[1].reshape(shape))
    vel, u = test_velocities(cfg), random_velocity_uniforms(cfg, 1000)
    timed_constant(agents, vel[:2])  # load the compiled runner
    e_k, _, out_k = timed(lambda: timed_constant(agents, vel), args.repeats)
    e_n, _, out_n = timed(lambda: timed_constant_numpy(agents, vel), 1)
    j = range(len(cfg.obstacle_sizes))
    r_k, _, rk = timed(lambda: [timed_random(agents, i, u) for i in j], args.repeats)
    r_n, _, rn_ = timed(lambda: [timed_random_numpy(agents, i, u) for i in j], 1)
    same_eval = np.array_equal(out_k, out_n) and all(
        np.array_equal(a, b) for a, b in zip(rk, rn_, strict=True))
    ok = ok and same_eval
    rows += [
        ("joint: constant sweep 120 agents x 1,000 velocities, compiled", f"{e_k:.3f} s",
         f"median of {args.repeats}"),
        ("joint: constant sweep, numpy runner", f"{e_n:.2f} s", f"ratio {e_n / e_k:.0f} x"),
        ("joint: 1,000 random trials x 120 agents, compiled", f"{r_k:.3f} s",
         f"median of {args.repeats}"),
        ("joint: random trials, numpy runner", f"{r_n:.2f} s",
         f"ratio {r_n / r_k:.0f} x; outcomes equal: {'yes' if same_eval else 'NO'}"),
    ]
    w0, w1 = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    print()
    print(f"| {'measure':<{w0}} | {'value':>{w1}} | note")
    print(f"|{'-' * (w0 + 2)}|{'-' * (w1 + 2)}|------")
    for name, value, note in rows:
        print(f"| {name:<{w0}} | {value:>{w1}} | {note}")
    print()
    print(f"machine at end: {machine()}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
