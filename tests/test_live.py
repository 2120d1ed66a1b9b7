"""The runner's live status (fql.pipeline.live) from the states the jobs write
(fql.pipeline.job.Status) and the trainer's progress file (fql.model.progress): a line per job
as it ends, the status line redrawn in place on a terminal or a plain line every ten seconds
elsewhere, the training text."""

from __future__ import annotations

import json

import numpy as np

from fql.model import progress
from fql.model.config import FQLConfig
from fql.model.train import train_batch
from fql.pipeline import job
from fql.pipeline.live import PLAIN_INTERVAL, Live, training_text


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


class Written:
    """A ``print``-like log that keeps what it was given, as one string."""

    def __init__(self) -> None:
        self.text = ""

    def __call__(self, *args, end: str = "\n", flush: bool = False) -> None:
        self.text += " ".join(map(str, args)) + end


def started(folder, monkeypatch, name: str, at: float) -> job.Status:
    monkeypatch.setenv(job.STATUS_ENV, str(folder))
    monkeypatch.setattr(job.time, "time", lambda: at)
    return job.Status(name)


def test_off_a_terminal_a_plain_line_at_most_every_ten_seconds(tmp_path, monkeypatch):
    clock, out = Clock(), Written()
    live = Live(tmp_path, out, tty=False, clock=clock)
    status = started(tmp_path, monkeypatch, "02_train", clock.t)
    status.write(cells=5)
    status.on_cell_start({"cell_type": "code", "source": "# train\nagents = train(cfg)\nmore"}, 3)
    for _ in range(1000):  # 100 s, polled every 0.1 s
        clock.t += 0.1
        live.poll()
    status.write(state="ran", seconds=100.0)
    live.poll()
    lines = out.text.splitlines()
    assert "\r" not in out.text
    status_lines = [line for line in lines if line.startswith("  02_train: ")]
    assert 9 <= len(status_lines) <= 100 / PLAIN_INTERVAL
    assert status_lines[0] == "  02_train: [10 s] cell 4/5: agents = train(cfg)"  # first code line
    assert lines[-1] == "02_train ran (100.0 s)" and [e["name"] for e in live.ended] == ["02_train"]


def test_a_short_job_off_a_terminal_prints_one_line_and_an_interrupted_one_none(tmp_path,
                                                                                 monkeypatch):
    clock, out = Clock(), Written()
    live = Live(tmp_path, out, tty=False, clock=clock)
    a, b = (started(tmp_path, monkeypatch, n, clock.t) for n in ("01_a", "02_b"))
    clock.t += 9.0
    live.poll()
    a.write(state="ran", seconds=9.0)
    b.write(state="interrupted", seconds=9.0, message="KeyboardInterrupt")
    live.poll()
    live.poll()
    assert out.text == "01_a ran (9.0 s)\n"


def test_on_a_terminal_the_line_is_redrawn_in_place_every_second(tmp_path, monkeypatch):
    clock, out = Clock(), Written()
    live = Live(tmp_path, out, tty=True, clock=clock)
    a = started(tmp_path, monkeypatch, "12_long", clock.t)
    a.on_cell_start({"cell_type": "code", "source": "x = 1"}, 4)
    for _ in range(50):  # 5 s
        clock.t += 0.1
        live.poll()
    assert out.text.count("\r") in (4, 5) and "\n" not in out.text
    assert out.text.endswith("\rrunning: 12_long [5 s] cell 5/?: x = 1\x1b[K")
    started(tmp_path, monkeypatch, "13_other", clock.t - 2)
    clock.t += 1.0
    live.poll()  # two running: no cell line, each with its time
    assert out.text.endswith("\rrunning: 12_long [6 s] cell 5/?; 13_other [3 s]\x1b[K")
    a.write(state="failed", seconds=6.0, message="failed in cell [5]: ValueError: x")
    live.poll()
    assert out.text.endswith("\r\x1b[K12_long failed (6.0 s): failed in cell [5]: ValueError: x\n")


def test_the_status_shows_the_training_progress_the_trainer_writes(tmp_path, monkeypatch):
    clock, out = Clock(), Written()
    live = Live(tmp_path, out, tty=False, clock=clock)
    status = started(tmp_path, monkeypatch, "02_train", clock.t)
    status.write(cells=3)
    fake = Clock()
    bar = progress.FileProgress(tmp_path / "02_train.training", total=1_200_000, clock=fake)
    fake.t += 4.0
    bar.update(300_000)  # 75k agent-episodes/s: 12 s to go
    clock.t += PLAIN_INTERVAL
    live.poll()
    assert out.text.splitlines()[-1] == ("  02_train: [10 s], training 25% 300.0k/1.2M agent-episodes, "
                                         "75.0k/s, ETA 12 s")
    status.on_cell_start({"cell_type": "code", "source": "agents = train(cfg)"}, 1)
    clock.t += PLAIN_INTERVAL
    live.poll()
    assert out.text.splitlines()[-1] == ("  02_train: [20 s] cell 2/3, training 25% 300.0k/1.2M "
                                         "agent-episodes, 75.0k/s, ETA 12 s: agents = train(cfg)")
    bar.close()
    assert training_text(progress.read(tmp_path / "02_train.training")) == ""  # it has ended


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
    monkeypatch.setenv(progress.ENV, str(target))
    watched = train_batch(cfg, sizes, seeds, progress=False)
    state = progress.read(target)
    assert state["n"] == state["total"] == 40 and state["done"] is True
    np.testing.assert_array_equal(plain.q, watched.q)
    np.testing.assert_array_equal(plain.steps, watched.steps)
