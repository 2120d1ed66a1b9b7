"""What a running job says (fql.pipeline.job.Live: its cell, its time, its training) and the
trainer's progress file it reads (fql.runtime.progress): the text, a line per interval, the file's
rate of writes, results unchanged by it."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from fql.model.config import FQLConfig
from fql.model.train import train_batch
from fql.pipeline import job
from fql.runtime import progress


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_a_running_job_says_its_cell_its_time_and_its_training(tmp_path):
    clock = Clock()
    live = job.Live("02_train", tmp_path / "t.json", clock=clock)
    live.cells = 5
    clock.t += 9.6
    assert live.text() == "[10 s]"
    live.on_cell_start({"cell_type": "markdown", "source": "# a title"}, 1)
    live.on_cell_start({"cell_type": "code", "source": "# train\nagents = train(cfg)\nmore"}, 3)
    fake = Clock()
    bar = progress.FileProgress(tmp_path / "t.json", total=1_200_000, clock=fake)
    fake.t += 4.0
    bar.update(300_000)  # 75k agent-episodes/s: 12 s to go
    clock.t += 70
    assert live.text() == ("[1:20] cell 4/5, training 25% 300.0k/1.2M agent-episodes, 75.0k/s, "
                           "ETA 12 s: agents = train(cfg)")  # the cell's first line of code last
    bar.close()
    assert live.text() == "[1:20] cell 4/5: agents = train(cfg)"  # the training has ended
    assert progress.describe({"n": 0, "total": 10, "elapsed": 0.0}) == "training 0% 0/10 agent-episodes"


def test_a_running_job_writes_a_line_every_interval_and_none_once_done(tmp_path, capsys,
                                                                       monkeypatch):
    monkeypatch.setattr(job, "INTERVAL", 0.05)
    live, done = job.Live("01_a", tmp_path / "none.json"), threading.Event()
    thread = threading.Thread(target=live.loop, args=(done,))
    thread.start()
    time.sleep(0.4)
    done.set()
    thread.join()
    lines = capsys.readouterr().out.splitlines()
    assert 3 <= len(lines) <= 8 and all(line == "  01_a: [0 s]" for line in lines)
    time.sleep(0.1)
    assert capsys.readouterr().out == ""


def test_a_stopping_job_starts_no_further_cell(tmp_path, monkeypatch):
    monkeypatch.setattr(job, "stopping", threading.Event())
    live = job.Live("01_a", tmp_path / "t.json")
    job.stopping.set()
    with pytest.raises(KeyboardInterrupt):
        live.on_cell_start({"cell_type": "code", "source": "x = 1"}, 0)


def test_a_progress_report_is_written_at_most_every_half_second(tmp_path):
    fake, target = Clock(), tmp_path / "p.json"
    bar = progress.FileProgress(target, total=100, clock=fake)
    bar.update(10)
    assert json.loads(target.read_text())["n"] == 0  # too soon
    fake.t += progress.INTERVAL
    bar.update(10)
    assert json.loads(target.read_text()) == {"desc": "training", "n": 20, "total": 100,
                                              "unit": "agent-episode", "elapsed": 0.5,
                                              "done": False}
    bar.close()
    assert progress.read(target)["done"] is True
    assert progress.read(tmp_path / "missing.json") is None


def test_the_trainer_reports_to_the_file_and_its_results_do_not_change(tmp_path, monkeypatch):
    cfg = FQLConfig(episodes=20, n_seeds=2, obstacle_sizes=(0.2,))
    sizes, seeds = np.array([0.2, 0.2]), np.array([0, 1])
    plain = train_batch(cfg, sizes, seeds, progress=False)
    target = tmp_path / "p.json"
    unregister = progress.register(progress.file_reporter(target))
    try:
        watched = train_batch(cfg, sizes, seeds, progress=False)
        state = progress.read(target)
        assert state["n"] == state["total"] == 40 and state["done"] is True
        target.unlink()
        with progress.silenced():  # a block whose runs no registered reporter hears of
            train_batch(cfg, sizes, seeds, progress=False)
        assert not target.exists()
        timed = cfg.replace(durations=(0.6, 1.4), duration_choice="independent")
        train_batch(timed, sizes, seeds, progress=False)
        assert progress.read(target)["desc"] == "training (T in {0.6, 1.4} s, independent)"
    finally:
        unregister()
    np.testing.assert_array_equal(plain.q, watched.q)
    np.testing.assert_array_equal(plain.steps, watched.steps)
    with pytest.raises(ValueError, match="reporter=1 is invalid"):
        progress.register(1)
