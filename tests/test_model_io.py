"""Trained q-tables on disk: round trip, damaged files, other configurations, no pickles."""

import io
import json
import pickle
import zipfile

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.storage.model_files import FORMAT, SavedModels, load_models, save_models

CFG = PAPER.replace(episodes=40)


def models(snapshots=False):
    rng = np.random.default_rng(0)
    q = rng.normal(size=(2, 3, 66, 5))
    extra = {}
    if snapshots:
        extra = {"snapshots": rng.normal(size=(4, 2, 3, 66, 5)), "td_abs": rng.random((4, 2, 3)),
                 "snapshot_every": 10}
    return SavedModels(q, np.array([0.1, 0.3]), np.array([0, 1, 2]), CFG, **extra)


def arrays_of(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def write_npz(path, arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


@pytest.mark.parametrize("snapshots", [False, True])
def test_round_trip(tmp_path, snapshots):
    m = models(snapshots)
    path = tmp_path / "m.npz"
    save_models(path, m)
    got = load_models(path, expected=CFG)
    assert got.config == CFG
    assert got.q.tobytes() == m.q.tobytes()
    assert got.sizes.tolist() == [0.1, 0.3] and got.seeds.tolist() == [0, 1, 2]
    if snapshots:
        assert got.snapshot_every == 10
        assert got.snapshots.tobytes() == m.snapshots.tobytes()
        assert got.td_abs.tobytes() == m.td_abs.tobytes()
    else:
        assert got.snapshot_every == 0 and got.snapshots is None and got.td_abs is None
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind


def test_same_models_same_bytes(tmp_path):
    save_models(tmp_path / "a.npz", models(True))
    save_models(tmp_path / "b.npz", models(True))
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def test_save_rejects_wrong_shape(tmp_path):
    m = models()
    m.q = m.q[:, :2]
    with pytest.raises(ValueError, match="shape"):
        save_models(tmp_path / "m.npz", m)
    assert not (tmp_path / "m.npz").exists()


def test_another_configuration_is_refused(tmp_path):
    path = tmp_path / "m.npz"
    save_models(path, models())
    with pytest.raises(ValueError, match=r"another configuration.*gamma"):
        load_models(path, expected=CFG.replace(gamma=0.5))
    with pytest.raises(ValueError, match=r"another configuration.*episodes"):
        load_models(path, expected=CFG.replace(episodes=41))
    # optional learner fields beyond the paper, present on one side only
    with pytest.raises(ValueError, match=r"another configuration.*q_init"):
        load_models(path, expected=CFG.replace(q_init=1.0))
    other = tmp_path / "other.npz"
    m = models()
    m.config = CFG.replace(q_init=1.0)
    save_models(other, m)
    with pytest.raises(ValueError, match=r"another configuration.*q_init"):
        load_models(other, expected=CFG)
    # a test-protocol field does not make it another model
    assert load_models(path, expected=CFG.replace(n_test_velocities=7)).q.shape == (2, 3, 66, 5)


def damage(tmp_path, how):
    path = tmp_path / "m.npz"
    save_models(path, models(snapshots=True))
    good = path.read_bytes()
    a = arrays_of(path)
    if how == "truncated":
        path.write_bytes(good[: len(good) // 2])
    elif how == "few_bytes":
        path.write_bytes(good[:10])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "random_bytes":
        path.write_bytes(np.random.default_rng(1).bytes(5000))
    elif how == "text":
        path.write_text("not a model\n")
    elif how.startswith("missing_"):
        del a[how.removeprefix("missing_")]
        write_npz(path, a)
    elif how == "nan":
        a["q"] = a["q"].copy()
        a["q"][0, 0, 5, 2] = np.nan
        write_npz(path, a)
    elif how == "nan_snapshot":
        a["snapshots"] = a["snapshots"].copy()
        a["snapshots"][1, 0, 0, 0, 0] = np.nan
        write_npz(path, a)
    elif how == "nan_td":
        a["td_abs"] = np.full_like(a["td_abs"], np.nan)
        write_npz(path, a)
    elif how == "inf":
        a["q"] = np.full_like(a["q"], np.inf)
        write_npz(path, a)
    elif how == "wrong_shape":
        a["q"] = a["q"][:, :, :60]
        write_npz(path, a)
    elif how == "wrong_sizes":
        a["sizes"] = np.array([0.1])
        write_npz(path, a)
    elif how == "wrong_snapshots":
        a["snapshots"] = a["snapshots"][:, :1]
        write_npz(path, a)
    elif how == "wrong_format":
        a["format"] = np.array("something-else")
        write_npz(path, a)
    elif how == "bad_config_json":
        a["config"] = np.array("{not json")
        write_npz(path, a)
    elif how == "invalid_config":
        cfg = json.loads(str(a["config"]))
        cfg["gamma"] = 7.0
        a["config"] = np.array(json.dumps(cfg))
        write_npz(path, a)
    elif how == "unknown_config_field":
        cfg = json.loads(str(a["config"]))
        cfg["colour"] = "red"
        a["config"] = np.array(json.dumps(cfg))
        write_npz(path, a)
    elif how == "config_not_a_dict":
        a["config"] = np.array("[1, 2]")
        write_npz(path, a)
    elif how == "pickled_object":
        a["q"] = np.array([{"evil": 1}], dtype=object)
        with open(path, "wb") as fh:
            np.savez(fh, **a)  # an object array is stored as a pickle
    elif how == "zip_without_npy":
        with zipfile.ZipFile(path, "w") as zf:
            zf.writestr("readme.txt", "hello")
    elif how in FOREIGN:  # arrays numpy reads that no fql model holds
        name, kind = FOREIGN[how]
        a[name] = a[name].astype(kind)
        write_npz(path, a)
    elif how == "sizes_2d":
        a["sizes"] = a["sizes"].reshape(1, -1)
        write_npz(path, a)
    elif how == "one_array_npy":  # np.save's format, not a zip archive of arrays
        with open(path, "wb") as fh:
            np.save(fh, a["q"])
    else:
        raise AssertionError(how)
    return path


FOREIGN = {"q_strings": ("q", str), "q_complex": ("q", complex), "q_bool": ("q", bool),
           "sizes_strings": ("sizes", str), "seeds_floats": ("seeds", float),
           "snapshots_complex": ("snapshots", complex)}
DAMAGES = [*FOREIGN, "sizes_2d", "truncated", "few_bytes", "empty", "random_bytes", "text", "missing_format",
           "missing_config", "missing_q", "missing_sizes", "missing_seeds", "missing_snapshot_every",
           "missing_snapshots", "missing_td_abs", "nan", "nan_snapshot", "nan_td", "inf",
           "wrong_shape", "wrong_sizes",
           "wrong_snapshots", "wrong_format", "bad_config_json", "invalid_config",
           "unknown_config_field", "config_not_a_dict", "pickled_object", "zip_without_npy",
           "one_array_npy"]


@pytest.mark.parametrize("how", DAMAGES)
def test_damaged_file_raises_a_clear_value_error(tmp_path, how):
    path = damage(tmp_path, how)
    with pytest.raises(ValueError, match=str(path.name)):
        load_models(path)
    with pytest.raises(ValueError):
        load_models(path, expected=CFG)


@pytest.mark.parametrize("how", DAMAGES)
def test_every_damage_message_names_the_file_and_says_to_delete_it(tmp_path, how):
    path = damage(tmp_path, how)
    with pytest.raises(ValueError) as err:
        load_models(path)
    assert str(path) in str(err.value) and "delete it to train anew" in str(err.value)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_models(tmp_path / "absent.npz")


def test_loading_never_unpickles(tmp_path, monkeypatch):
    path = tmp_path / "m.npz"
    save_models(path, models(True))

    def refuse(*args, **kwargs):
        raise AssertionError("pickle used")

    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "Unpickler", refuse)
    assert load_models(path, expected=CFG).q.shape == (2, 3, 66, 5)
    # every array in the file is plain data (no object arrays)
    with zipfile.ZipFile(path) as zf:
        for name in zf.namelist():
            arr = np.lib.format.read_array(io.BytesIO(zf.read(name)), allow_pickle=False)
            assert arr.dtype != object
    assert FORMAT in str(arrays_of(path)["format"])


def test_save_rejects_snapshot_every_without_matching_snapshots(tmp_path):
    m = models()
    m.snapshot_every = 10  # but no snapshots: would store an object (pickled) array
    with pytest.raises(ValueError, match="snapshot_every=10 needs snapshots"):
        save_models(tmp_path / "m.npz", m)
    m = models(snapshots=True)
    m.td_abs = m.td_abs[:, :1]
    with pytest.raises(ValueError, match="td_abs"):
        save_models(tmp_path / "m.npz", m)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(("how", "says"), [
    ("nan", r"q has non-finite values \(1 of 1980\): delete it to train anew"),
    ("inf", r"q has non-finite values \(1980 of 1980\)"),
    ("wrong_shape", r"q has shape \(2, 3, 60, 5\), expected \(2, 3, 66, 5\) for its sizes")])
def test_a_damaged_q_says_what_is_wrong_with_it(tmp_path, how, says):
    path = damage(tmp_path, how)
    with pytest.raises(ValueError, match=says) as err:
        load_models(path)
    assert str(path) in str(err.value)
