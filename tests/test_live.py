"""The runner's live status (fql.pipeline.live) and the trainer's progress file
(fql.runtime.progress): line rate off a terminal, redraw in place on one, the training text."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fql.model.config import FQLConfig
from fql.model.train import train_batch
from fql.pipeline.live import PLAIN_INTERVAL, Live, training_text
from fql.runtime import progress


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


def code_cell(source: str) -> dict:
    return {"cell_type": "code", "source": source}


def test_off_a_terminal_a_plain_line_at_most_every_ten_seconds(tmp_path):
    clock, out = Clock(), Written()
    live = Live(out, tty=False, progress_file=tmp_path / "p.json", clock=clock)
    live.start("[2/3] 02_train", "02_train", 5)
    live.on_cell_start(code_cell("# train\nagents = train(cfg)\nmore"), 3)
    for _ in range(1000):  # 100 s, ticked every 0.1 s
        clock.t += 0.1
        live.tick()
    live.finish("ran (100.0 s)")
    lines = out.text.splitlines()
    assert "\r" not in out.text
    status = [line for line in lines if line.startswith("  02_train: ")]
    assert 9 <= len(status) <= 100 / PLAIN_INTERVAL
    assert status[0] == "  02_train: [10 s] cell 4/5: agents = train(cfg)"  # first code line
    assert lines[0].rstrip() == "[2/3] 02_train ..." and lines[-1] == "[2/3] 02_train ran (100.0 s)"


def test_a_short_notebook_off_a_terminal_prints_one_line(tmp_path):
    clock, out = Clock(), Written()
    live = Live(out, tty=False, progress_file=tmp_path / "p.json", clock=clock)
    live.start("[1/3] 01_a", "01_a", 4)
    clock.t += 9.0
    live.tick()
    live.finish("ran (9.0 s)")
    assert out.text == "[1/3] 01_a ... ran (9.0 s)\n"


def test_on_a_terminal_the_line_is_redrawn_in_place_every_second(tmp_path):
    clock, out = Clock(), Written()
    live = Live(out, tty=True, progress_file=tmp_path / "p.json", clock=clock, width=200)
    live.start("[2/3] 02_train", "02_train", 5)
    live.on_cell_start({"cell_type": "markdown", "source": "# title"}, 0)  # not shown
    live.on_cell_start(code_cell("x = 1"), 1)
    for _ in range(50):
        clock.t += 0.1
        live.tick()
    assert "\n" not in out.text  # one line, redrawn
    redraws = out.text.split("\r")[1:]
    assert 4 <= len(redraws) <= 5
    assert redraws[-1] == "[2/3] 02_train ... [5 s] cell 2/5: x = 1\x1b[K"
    live.finish("ran (5.0 s)")
    assert out.text.endswith("\r[2/3] 02_train ... ran (5.0 s)\x1b[K\n")


def test_a_long_line_is_cut_to_the_terminal_width(tmp_path):
    clock, out = Clock(), Written()
    live = Live(out, tty=True, clock=clock, width=40)
    live.start("[1/1] 01_a", "01_a", 2)
    live.on_cell_start(code_cell("y = " + "x" * 200), 1)
    clock.t += 2
    live.tick()
    assert len(out.text.split("\r")[-1].removesuffix("\x1b[K")) < 40


def test_the_status_shows_the_training_progress_the_trainer_writes(tmp_path, monkeypatch):
    clock, out = Clock(), Written()
    target = tmp_path / "p.json"
    live = Live(out, tty=False, progress_file=target, clock=clock)
    live.start("[1/1] 02_train", "02_train", 3)
    fake = Clock()
    bar = progress.FileProgress(target, total=1_200_000, clock=fake)
    fake.t += 4.0
    bar.update(300_000)  # 75k agent-episodes/s: 12 s to go
    clock.t += PLAIN_INTERVAL
    live.tick()
    assert out.text.splitlines()[-1] == ("  02_train: [10 s], training 25% 300.0k/1.2M agent-episodes, "
                                         "75.0k/s, ETA 12 s")
    live.on_cell_start(code_cell("agents = train(cfg)"), 1)
    clock.t += PLAIN_INTERVAL
    live.tick()
    assert out.text.splitlines()[-1] == ("  02_train: [20 s] cell 2/3, training 25% 300.0k/1.2M "
                                         "agent-episodes, 75.0k/s, ETA 12 s: agents = train(cfg)")
    bar.close()
    assert training_text(progress.read(target)) == ""  # the training has ended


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
