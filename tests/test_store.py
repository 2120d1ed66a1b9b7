"""Trained agents on disk (fql.storage.store) and the random streams they come from (fql.model.seeding)."""

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.seeding import PURPOSES, agent_generator, generator, size_key
from fql.storage import store
from fql.storage.paths import Paths
from fql.storage.store import experiment_config, load_or_train, model_key, snapshot_interval

CFG = PAPER.replace(episodes=40, n_seeds=2, obstacle_sizes=(0.1, 0.3))


def test_model_key_follows_the_learner_not_the_test_protocol():
    key = model_key(CFG, (0.1, 0.3), (0, 1), None)
    assert key == model_key(CFG.replace(n_test_velocities=7, test_v_high=0.3), (0.1, 0.3), (0, 1), None)
    others = {model_key(CFG.replace(gamma=0.5), (0.1, 0.3), (0, 1), None),
              model_key(CFG, (0.1, 0.2), (0, 1), None),
              model_key(CFG, (0.1, 0.3), (0, 2), None),
              model_key(CFG, (0.1, 0.3), (0, 1), 10)}
    assert key not in others and len(others) == 4
    assert model_key(CFG, (0.1, 0.3), (0, 1), None) == model_key(CFG, (0.1, 0.3), (0, 1), 0)


def test_load_or_train_trains_once_then_loads(tmp_path, monkeypatch):
    paths = Paths(tmp_path).make()
    first = load_or_train(CFG, paths, snapshot_every=10, progress=False)
    assert first.q.shape == (2, 2, 66, 5) and first.snapshots.shape == (4, 2, 2, 66, 5)
    assert len(list(paths.models.glob("*.npz"))) == 1

    def refuse(*args, **kwargs):
        raise AssertionError("trained again")

    monkeypatch.setattr(store, "train_agents", refuse)
    again = load_or_train(CFG, paths, snapshot_every=10, progress=False)
    assert again.q.tobytes() == first.q.tobytes()
    assert again.snapshots.tobytes() == first.snapshots.tobytes() and again.snapshot_every == 10
    with pytest.raises(AssertionError, match="trained again"):  # another key: not loaded
        load_or_train(CFG.replace(gamma=0.5), paths, progress=False)


def test_paper_agents_share_the_snapshot_interval():
    assert snapshot_interval(PAPER) == PAPER.episodes // store.SNAPSHOTS == 500
    assert snapshot_interval(PAPER.replace(episodes=7)) == 1


def test_experiment_config_quick_and_changes():
    assert experiment_config() == PAPER
    quick = experiment_config(quick=True)
    assert {k: getattr(quick, k) for k in store.QUICK} == store.QUICK
    assert experiment_config(True, gamma=0.5) == quick.replace(gamma=0.5)
    with pytest.raises(ValueError, match="gamma"):
        experiment_config(gamma=2.0)
    assert set(store.__all__) >= {"experiment_config", "paper_agents", "load_or_train"}


def test_streams_are_named_by_purpose_and_keys():
    draw = {p: generator(0, p, 1).random(4).tolist() for p in PURPOSES}
    assert len({tuple(v) for v in draw.values()}) == len(PURPOSES)
    assert generator(0, "train", 1).random(4).tolist() == draw["train"]
    assert generator(1, "train", 1).random(4).tolist() != draw["train"]
    assert agent_generator(0, 0.2, 3).random(3).tolist() == generator(0, "train", 2000, 3).random(3).tolist()
    assert size_key(0.1) == 1000 and size_key(0.30000000000000004) == 3000
    with pytest.raises(ValueError, match="purpose"):
        generator(0, "nope")
    assert np.all(np.diff([size_key(s) for s in (0.1, 0.2, 0.3, 0.4)]) > 0)


def test_model_key_follows_the_training_code(monkeypatch):
    before = store.model_key(CFG, (0.2,), (0,), None)
    monkeypatch.setattr(store, "training_code_digest", lambda: "an edited trainer")
    assert store.model_key(CFG, (0.2,), (0,), None) != before


def test_draw_buffer_gives_each_generator_its_own_stream_whatever_the_block():
    from fql.model.seeding import DrawBuffer

    small = DrawBuffer([generator(0, "train", 1), generator(0, "train", 2)], k=3, block=2)
    big = DrawBuffer([generator(0, "train", 1), generator(0, "train", 2)], k=3, block=7)
    got = np.stack([small.next().copy() for _ in range(5)])  # (5, 3, 2): crosses two refills
    np.testing.assert_array_equal(got, np.stack([big.next().copy() for _ in range(5)]))
    np.testing.assert_array_equal(got[:, :, 1].ravel(), generator(0, "train", 2).random(15))
    with pytest.raises(ValueError, match="block=0 is invalid"):
        DrawBuffer([generator(0, "train", 1)], k=3, block=0)
