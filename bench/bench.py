"""Throughput of the batched trainer and latency of a trained planner (``make bench``; not a test).

(a) Training: 120 agents (30 seeds x 4 obstacle sizes) x 10,000 episodes with the batched trainer
    (``fql.model.train.train_batch``), and the plain-Python scalar reference (``fql.model.reference``) on a
    few agents in the same run, both as cost per agent-episode, and their ratio.
(b) Decision latency of a trained planner (``fql.model.policy.GreedyPlanner``): one ``decide`` for one
    state, and ``decide_batch`` on 10,000 states (per state).

Times are wall-clock (``time.perf_counter``), medians over repeats. Targets: the 120
agents in <= 10 s; one decision <= 20 us; <= 1 us per state in a batch.

    python bench/bench.py [--episodes N] [--repeats R] [--ref-agents A] [--ref-episodes E]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

from fql.model.config import PAPER
from fql.model.policy import GreedyPlanner
from fql.model.reference import train_reference
from fql.model.seeding import agent_generator
from fql.model.train import train_batch

TARGET_TRAIN_S = 10.0  # s for 120 agents x 10,000 episodes
TARGET_DECIDE_US = 20.0  # us for one decision
TARGET_BATCH_US = 1.0  # us per state in a batch of 10,000


def machine() -> str:
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return (f"{platform.machine()}, nproc {os.cpu_count()}, Python {platform.python_version()}, "
            f"numpy {np.__version__}, load average {load}")


def bench_training(episodes: int, repeats: int) -> tuple[float, float, np.ndarray]:
    """Median wall time and process CPU time (s) of training the 120 agents, and their q."""
    cfg = PAPER.replace(episodes=episodes)
    sizes = np.repeat(cfg.obstacle_sizes, cfg.n_seeds)
    seeds = np.tile(np.arange(cfg.n_seeds), len(cfg.obstacle_sizes))
    times, cpu, q = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = train_batch(cfg, sizes, seeds, progress=False)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        q = res.q
    return statistics.median(times), statistics.median(cpu), q


def bench_reference(n_agents: int, episodes: int) -> tuple[float, float]:
    """Median wall and CPU seconds per agent-episode of the scalar reference."""
    cfg = PAPER.replace(episodes=episodes)
    per, per_cpu = [], []
    for i in range(n_agents):
        t0, c0 = time.perf_counter(), time.process_time()
        train_reference(cfg, 0.2, agent_generator(cfg.seed, 0.2, i))
        per.append((time.perf_counter() - t0) / episodes)
        per_cpu.append((time.process_time() - c0) / episodes)
    return statistics.median(per), statistics.median(per_cpu)


def bench_decide(planner: GreedyPlanner, repeats: int, calls: int = 20_000) -> float:
    """Median seconds of one ``decide`` call (over repeats of ``calls`` calls on varied states)."""
    rng = np.random.default_rng(0)
    states = list(zip(rng.uniform(0, 2.5, calls).tolist(), rng.uniform(0, 0.4, calls).tolist(),
                      strict=True))
    decide = planner.decide
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for d, v in states:
            decide(d, v)
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def bench_decide_batch(planner: GreedyPlanner, repeats: int, n: int = 10_000) -> float:
    """Median seconds per state of ``decide_batch`` on ``n`` states."""
    rng = np.random.default_rng(1)
    d, v = rng.uniform(0, 2.5, n), rng.uniform(0, 0.4, n)
    planner.decide_batch(d, v)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        planner.decide_batch(d, v)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=PAPER.episodes, help="episodes per agent (a)")
    ap.add_argument("--repeats", type=int, default=1, help="repeats of the 120-agent run (a)")
    ap.add_argument("--ref-agents", type=int, default=2, help="agents of the scalar reference")
    ap.add_argument("--ref-episodes", type=int, default=2000, help="episodes per reference agent")
    ap.add_argument("--latency-repeats", type=int, default=15, help="repeats of each latency run")
    args = ap.parse_args(argv)
    for name in ("episodes", "repeats", "ref_agents", "ref_episodes", "latency_repeats"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')}={getattr(args, name)} is invalid: allowed >= 1")

    n_agents = PAPER.n_seeds * len(PAPER.obstacle_sizes)
    print(f"machine: {machine()}")
    print(f"(a) training, paper preset: {PAPER.n_seeds} seeds x {len(PAPER.obstacle_sizes)} sizes = "
          f"{n_agents} agents x {args.episodes} episodes")
    wall, cpu, q = bench_training(args.episodes, args.repeats)
    batched = wall / (n_agents * args.episodes)
    ref, ref_cpu = bench_reference(args.ref_agents, args.ref_episodes)
    batched_cpu = cpu / (n_agents * args.episodes)
    planner = GreedyPlanner(q[PAPER.n_seeds], PAPER)  # obstacle 0.2 m, seed 0
    one = bench_decide(planner, args.latency_repeats)
    per_state = bench_decide_batch(planner, args.latency_repeats)

    rows = [
        ("batched trainer, 120 agents, wall time", f"{wall:.2f} s",
         f"median of {args.repeats} run(s); CPU time {cpu:.2f} s"),
        ("batched trainer, throughput", f"{1 / batched:,.0f} agent-episodes/s",
         f"{batched * 1e6:.2f} us per agent-episode"),
        ("scalar reference, per agent-episode", f"{ref * 1e6:.0f} us",
         f"{args.ref_agents} agents x {args.ref_episodes} episodes; CPU {ref_cpu * 1e6:.0f} us"),
        (f"scalar reference, 120 agents x {args.episodes} episodes",
         f"{ref * n_agents * args.episodes:.0f} s", "extrapolated"),
        ("speed-up batched / reference", f"{ref / batched:.0f} x",
         f"per agent-episode, wall time; on CPU time {ref_cpu / batched_cpu:.0f} x"),
        ("GreedyPlanner.decide, one state", f"{one * 1e6:.2f} us",
         f"median of {args.latency_repeats} x 20,000 calls"),
        ("GreedyPlanner.decide_batch, per state", f"{per_state * 1e9:.0f} ns",
         f"10,000 states, median of {args.latency_repeats}"),
    ]
    w0, w1 = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    print()
    print(f"| {'measure':<{w0}} | {'value':>{w1}} | note")
    print(f"|{'-' * (w0 + 2)}|{'-' * (w1 + 2)}|------")
    for name, value, note in rows:
        print(f"| {name:<{w0}} | {value:>{w1}} | {note}")
    print()
    if cpu < 0.8 * wall:
        print(f"note: the machine is shared (load above): the trainer got {cpu:.1f} s of CPU in "
              f"{wall:.1f} s of wall time, so the wall figures are pessimistic")
    scale = PAPER.episodes / args.episodes
    checks = [
        (f"train 120 agents x {PAPER.episodes} episodes <= {TARGET_TRAIN_S:.0f} s (wall)", wall * scale,
         TARGET_TRAIN_S, "s" + (" (scaled from the episodes run)" if scale != 1 else "")),
        (f"train 120 agents x {PAPER.episodes} episodes <= {TARGET_TRAIN_S:.0f} s (CPU time)",
         cpu * scale, TARGET_TRAIN_S, "s" + (" (scaled from the episodes run)" if scale != 1 else "")),
        (f"one decision <= {TARGET_DECIDE_US:.0f} us", one * 1e6, TARGET_DECIDE_US, "us"),
        (f"batch decision <= {TARGET_BATCH_US:.0f} us per state", per_state * 1e6, TARGET_BATCH_US, "us"),
    ]
    for text, value, target, unit in checks:
        verdict = "met" if value <= target else "NOT met"
        print(f"target {verdict}: {text} (measured {value:.3g} {unit})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
