"""The environment settings the package reads (fql.runtime.settings) are checked before any work,
small jobs too, naming the variable and what is allowed; an unreachable scheduler is named with
its address at once (a short connect time-out), not after dask's 30 s."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from fql.model.config import PAPER
from fql.model.train import train_batch
from fql.runtime import parallel, settings

SMALL = PAPER.replace(episodes=5)  # two agents, ten agent-episodes: run in this process


@pytest.fixture(autouse=True)
def clean(monkeypatch):
    for name in settings.SETTINGS:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(settings, "_REACHED", set())


def train_small():
    return train_batch(SMALL, np.array([0.1, 0.2]), np.array([0, 1]))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("raw", ["0", "abc", "-1", "1.5", " 2", "10000"])
def test_a_bad_worker_count_stops_even_a_small_job_before_it_runs(monkeypatch, raw):
    monkeypatch.setenv(settings.WORKERS_ENV, raw)
    with pytest.raises(ValueError, match=rf"^FQL_WORKERS={raw!r} is invalid: allowed an integer "
                                         r"in \[1, \d+\]"):
        train_small()
    with pytest.raises(ValueError, match="FQL_WORKERS="):
        settings.check_settings()


@pytest.mark.parametrize("raw", ["garbage", "tcp://host", "tcp://:8786", "http://host:8786",
                                 "tcp://host:99999", "tcp://host:8786/path", "host:8786"])
def test_a_malformed_scheduler_address_is_refused_naming_the_variable(monkeypatch, raw):
    pytest.importorskip("distributed")
    monkeypatch.setenv(settings.SCHEDULER_ENV, raw)
    with pytest.raises(ValueError, match=rf"^FQL_SCHEDULER={raw!r} is invalid: allowed a dask "
                                         r"scheduler address protocol://host:port"):
        train_small()


def test_an_unreachable_scheduler_is_named_with_its_address_at_once(monkeypatch):
    pytest.importorskip("distributed")
    port = free_port()  # nothing listens there: refused at once
    monkeypatch.setenv(settings.SCHEDULER_ENV, f"tcp://127.0.0.1:{port}")
    with pytest.raises(ValueError, match=rf"FQL_SCHEDULER='tcp://127.0.0.1:{port}' is invalid: "
                                         rf"allowed the address of a reachable dask scheduler "
                                         rf"\(no answer from 127.0.0.1:{port}"):
        train_small()


def test_a_scheduler_that_does_not_answer_is_given_the_short_connect_time_out(monkeypatch):
    pytest.importorskip("distributed")
    asked = []

    def silent(address, timeout):
        asked.append((address, timeout))
        raise TimeoutError("timed out")

    monkeypatch.setattr(settings.socket, "create_connection", silent)
    monkeypatch.setenv(settings.SCHEDULER_ENV, "tls://scheduler.example:8786")
    with pytest.raises(ValueError, match=r"no answer from scheduler.example:8786 within "
                                         rf"{settings.CONNECT_TIMEOUT:g} s"):
        parallel.default_executor()
    assert asked == [(("scheduler.example", 8786), settings.CONNECT_TIMEOUT)]
    assert settings.CONNECT_TIMEOUT <= 5


def test_a_reachable_address_is_accepted_and_looked_at_once(monkeypatch):
    pytest.importorskip("distributed")
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(4)
        address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
        monkeypatch.setenv(settings.SCHEDULER_ENV, address)
        assert settings.check_settings()[settings.SCHEDULER_ENV] == address
    settings.check_settings()  # closed since, but looked at already in this process


def test_the_other_settings_are_checked_too(monkeypatch, tmp_path):
    monkeypatch.setenv(settings.ROOT_ENV, str(tmp_path / "missing"))
    with pytest.raises(ValueError, match=r"^FQL_ROOT='.*missing' is invalid: allowed an existing "
                                         r"folder"):
        settings.check_settings()
    monkeypatch.setenv(settings.ROOT_ENV, str(tmp_path))
    monkeypatch.setenv(settings.WORKERS_ENV, "2")
    assert settings.check_settings() == {settings.WORKERS_ENV: "2", settings.ROOT_ENV: str(tmp_path)}


def test_empty_settings_mean_unset(monkeypatch):
    for name in settings.SETTINGS:
        monkeypatch.setenv(name, "")
    assert settings.check_settings() == {}
    assert parallel.local_workers() == (parallel.os.cpu_count() or 1)


def test_every_setting_the_package_reads_is_checked():
    import re

    from fql.storage.paths import ROOT

    named = set()
    for path in (ROOT / "fql").rglob("*.py"):
        if "pipeline" in path.parts:  # the runner's own settings are the runner's to check
            continue
        named |= set(re.findall(r"""["'](FQL_[A-Z_]+)["']""", path.read_text(encoding="utf-8")))
    assert named == set(settings.SETTINGS)
