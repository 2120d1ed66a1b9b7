"""The compiled two-output trainer against the numpy trainer (bit for bit, over the learner
options and duration settings the studies train) and the plain reference; the executor and the
progress bar; compiled greedy evaluation against the numpy one."""

import concurrent.futures as cf
import json

import numpy as np
import pytest

from fql.model import timed_agent
from fql.model import train as train_module
from fql.model.config import PAPER
from fql.model.protocols import random_velocity_uniforms, test_velocities
from fql.model.timed_agent import (
    FIXED,
    DurationSpec,
    TimedAgents,
    timed_constant,
    timed_constant_numpy,
    timed_random,
    timed_random_numpy,
    train_timed,
    train_timed_agents,
    train_timed_numpy,
)
from fql.model.timed_kernels import BLOCK_STEPS
from fql.model.timed_reference import train_timed_reference
from fql.model.train import train_batch_numpy
from fql.runtime import progress as progress_module
from fql.runtime.seeding import agent_generator

BASE = PAPER.replace(episodes=100)
RANDOM = BASE.replace(train_noise=0.1, train_v_low=0.1, train_v_high=0.1)  # the random process
OPTIONS = {
    "constant": BASE,
    "random": RANDOM,
    "schedules": BASE.replace(p_eps=0.7, p_greedy_final=1.0, beta_final=0.02),
    "improved_random": RANDOM.replace(d_sets=41, v_sets=11, p_eps=0.7, p_greedy_final=1.0),
    "q_init_bootstrap": BASE.replace(q_init=0.5, terminal_bootstrap=True),
    "truncation": RANDOM.replace(max_steps=5, terminal_bootstrap=True, eps_reading="explore"),
    "other_partition": BASE.replace(v_sets=4, d_sets=7, actions=(0.1, 0.3, 0.5), gamma=0.5,
                                    train_v_low=0.05, train_v_high=0.3, initial_distance=2.0),
}
SPECS = {
    "fixed": FIXED,
    "fixed_independent_step": DurationSpec((1.0,), "independent", "step"),
    "joint": DurationSpec(),
    "joint_step": DurationSpec(band="step"),
    "independent": DurationSpec(reading="independent"),
    "independent_step": DurationSpec(reading="independent", band="step"),
    "three_independent": DurationSpec((0.6, 1.0, 1.4), "independent"),
}
SIZES, SEEDS = np.array([0.1, 0.4, 0.2]), np.array([0, 1, 5])


def same(a, b) -> bool:
    (qa, sa, na), (qb, sb, nb) = a, b
    ok = len(qa) == len(qb) and all(np.array_equal(x, y) for x, y in zip(qa, qb, strict=True))
    ok = ok and np.array_equal(sa, sb) and (na is None) == (nb is None)
    if na is not None:
        ok = ok and len(na) == len(nb) and all(
            np.array_equal(x, y) for p, r in zip(na, nb, strict=True) for x, y in zip(p, r, strict=True))
    return ok


@pytest.mark.parametrize("spec", list(SPECS))
@pytest.mark.parametrize("name", list(OPTIONS))
def test_kernel_is_bit_identical_to_the_numpy_trainer(name, spec):
    cfg, sp = OPTIONS[name], SPECS[spec]
    kernel = train_timed(cfg, sp, SIZES, SEEDS, snapshot_every=30, executor=None)
    numpy_ = train_timed_numpy(cfg, sp, SIZES, SEEDS, snapshot_every=30)
    assert same(kernel, numpy_)
    assert len(kernel[2]) == 3 and max(np.abs(q).max() for q in kernel[0]) > 0.1


@pytest.mark.parametrize("name", ["constant", "random", "schedules"])
def test_one_duration_of_one_second_is_the_one_output_trainer_bit_for_bit(name):
    cfg = OPTIONS[name]
    old = train_batch_numpy(cfg, SIZES, SEEDS, snapshot_every=25)
    for reading in ("joint", "independent"):
        q, steps, snaps = train_timed(cfg, DurationSpec((1.0,), reading), SIZES, SEEDS,
                                      snapshot_every=25, executor=None)
        assert len(q) == 1 and np.array_equal(q[0], old.q) and np.array_equal(steps, old.steps)
        assert all(np.array_equal(s[0], old.snapshots[k]) for k, s in enumerate(snaps))


@pytest.mark.parametrize("spec", ["joint", "independent_step", "three_independent"])
@pytest.mark.parametrize("name", ["random", "schedules", "truncation"])
def test_kernel_equals_the_plain_reference(name, spec):
    cfg, sp = OPTIONS[name], SPECS[spec]
    q, _, _ = train_timed(cfg, sp, SIZES[:2], SEEDS[:2], executor=None)
    for i in range(2):
        ref = train_timed_reference(cfg, sp.durations, sp.reading, sp.band, SIZES[i],
                                    agent_generator(cfg.seed, SIZES[i], SEEDS[i]))
        for a, b in zip(q, ref, strict=True):
            np.testing.assert_allclose(a[i], b, rtol=0, atol=1e-12)


def test_kernel_over_several_blocks_of_draws():
    cfg = RANDOM.replace(episodes=1000)
    kernel = train_timed(cfg, SPECS["independent"], [0.3], [2], snapshot_every=250, executor=None)
    assert kernel[1][0] > BLOCK_STEPS
    assert same(kernel, train_timed_numpy(cfg, SPECS["independent"], [0.3], [2], snapshot_every=250))


def test_one_and_two_workers_and_any_split_are_bit_identical(monkeypatch):
    sizes, seeds = np.repeat([0.1, 0.2, 0.3, 0.4], 3), np.tile([0, 1, 2], 4)
    cfg = RANDOM.replace(episodes=80)

    def run(executor, spec):
        return train_timed(cfg, spec, sizes, seeds, snapshot_every=40, executor=executor)

    for spec in (SPECS["joint_step"], SPECS["independent"]):
        inline = run(None, spec)
        with cf.ProcessPoolExecutor(1) as one, cf.ProcessPoolExecutor(2) as two:
            assert same(run(one, spec), inline)
            assert same(run(two, spec), inline)
        monkeypatch.setattr(train_module, "split", lambda n, w: [range(0, 5), range(5, n)])
        with cf.ThreadPoolExecutor(2) as pool:
            assert same(run(pool, spec), inline)
        monkeypatch.undo()
    alone = train_timed(cfg, SPECS["joint_step"], sizes[4:5], seeds[4:5], executor=None)
    assert np.array_equal(alone[0][0][0], run(None, SPECS["joint_step"])[0][0][4])


def test_the_progress_bar_and_the_watchers_file_reach_the_total(monkeypatch, tmp_path):
    seen = []

    class Bar:
        def update(self, k):
            seen.append(k)

        def close(self):
            seen.append("closed")

    target = tmp_path / "progress.json"
    monkeypatch.setenv(progress_module.ENV, str(target))
    cfg = BASE.replace(episodes=30)
    with cf.ThreadPoolExecutor(2) as pool:
        train_timed(cfg, SPECS["joint"], SIZES, SEEDS, executor=pool)
    state = json.loads(target.read_text())
    assert state["done"] and state["n"] == state["total"] == SIZES.size * cfg.episodes
    assert "joint" in state["desc"]
    monkeypatch.setattr(train_module, "progress_bar", lambda total, enabled, desc: Bar())
    with cf.ThreadPoolExecutor(2) as pool:
        train_timed(cfg, SPECS["joint"], SIZES, SEEDS, executor=pool, progress=True)
    assert seen[-1] == "closed" and sum(seen[:-1]) == SIZES.size * cfg.episodes and len(seen) > 2


def test_bad_inputs_are_refused_before_training():
    with pytest.raises(ValueError, match="executor='pool' is invalid"):
        train_timed(BASE, FIXED, SIZES, SEEDS, executor="pool")
    with pytest.raises(ValueError, match="snapshot_every=0 is invalid"):
        train_timed(BASE, FIXED, SIZES, SEEDS, snapshot_every=0)
    with pytest.raises(ValueError, match="v_obs_mode='current' is invalid"):
        train_timed(BASE.replace(v_obs_mode="current"), FIXED, SIZES, SEEDS)
    with pytest.raises(ValueError, match="spec=.* is invalid"):
        train_timed(BASE, "joint", SIZES, SEEDS)


@pytest.mark.parametrize("spec", ["fixed", "joint", "joint_step", "independent", "three_independent"])
def test_compiled_greedy_evaluation_equals_numpy(spec):
    cfg = BASE.replace(episodes=200, n_seeds=3, n_test_velocities=150)
    for train_cfg in (cfg, cfg.replace(train_noise=0.1, train_v_low=0.1, train_v_high=0.1)):
        agents = train_timed_agents(train_cfg, SPECS[spec])
        v = test_velocities(cfg)
        out = timed_constant(agents, v)
        assert out.shape == (4, 3, v.size)
        assert np.array_equal(out, timed_constant_numpy(agents, v))
        assert len(np.unique(out)) > 1  # several outcomes met
        u = random_velocity_uniforms(cfg, 150)
        for j in range(len(agents.sizes)):
            for base, amplitude in ((0.1, 0.1), (0.2, 0.05)):
                assert np.array_equal(timed_random(agents, j, u, base, amplitude),
                                      timed_random_numpy(agents, j, u, base, amplitude))


def test_greedy_evaluation_refuses_bad_trials():
    cfg = BASE.replace(episodes=5, n_seeds=1)
    agents = TimedAgents(tuple(np.zeros((1, 1, cfg.n_rules, 25)) for _ in range(1)), np.array([0.2]),
                         np.array([0]), cfg, DurationSpec(), np.zeros((1, 1), dtype=np.int64))
    with pytest.raises(ValueError, match="uniforms has shape"):
        timed_random(agents, 0, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="amplitude=0.3 is invalid"):
        timed_random(agents, 0, np.zeros((3, cfg.max_steps + 1)), 0.1, 0.3)
    with pytest.raises(ValueError, match="velocities=.* is invalid"):
        timed_constant(agents, np.array([-1.0]))


def test_greedy_decider_refuses_tables_of_another_rule_base():
    improved = PAPER.replace(d_sets=41, v_sets=11)
    with pytest.raises(ValueError, match=r"allowed two equal shapes \(n, rules=66\)"):
        timed_agent.greedy_decider(np.zeros((1, improved.n_rules)), np.ones((1, improved.n_rules)),
                                   PAPER)
