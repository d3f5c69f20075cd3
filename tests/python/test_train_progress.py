"""The training progress bar counts the run's total env steps, also on resume (issue 44,
point 4)."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("tqdm")
pytest.importorskip("rich")


#: Every bar made by the training runs of a test.
BARS: list = []


class RecordingBar:
    """Stands in for tqdm.rich.tqdm: records what the bar was asked to show."""

    def __init__(self, total, initial=0, **_kwargs) -> None:
        self.total, self.initial, self.n, self.closed = total, initial, initial, False
        BARS.append(self)

    def update(self, k) -> None:
        self.n += k

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True


def test_a_resumed_run_bar_starts_at_the_checkpoint_and_counts_to_the_total(tmp_path,
                                                                          monkeypatch):
    import tqdm.rich

    from snake.learning.train import TrainConfig, train

    monkeypatch.setattr(tqdm.rich, "tqdm", RecordingBar)
    config = TrainConfig(algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                      "device": "cpu"})
    kw = {"n_envs": 1, "seed": 0, "log_dir": tmp_path, "checkpoint_every": 32,
          "vec_env": "dummy", "progress": True}
    env = "support.toy_envs:RegimeGear-v0"
    train(config, env, 64, **kw)
    train(config, env, 128, **kw)  # resumes at 64
    first, resumed = BARS[-2:]
    assert (first.total, first.initial, first.n) == (64, 0, 64)
    # was SB3's bar: total 64 (this call's steps), starting at 0
    assert (resumed.total, resumed.initial, resumed.n) == (128, 64, 128) and resumed.closed
