"""Training driver: checkpoints, resume after interruption, logging fallbacks."""

from __future__ import annotations

import logging

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from support.toy_envs import make_regime_gear_env  # noqa: E402

from snake.learning import train as train_mod  # noqa: E402
from snake.learning.ppoc import PPOC  # noqa: E402
from snake.learning.train import TrainConfig, list_checkpoints, train  # noqa: E402

torch.set_num_threads(1)

# train(progress=True) uses SB3's progress bar, i.e. tqdm.rich, which always warns that it
# is experimental (SB3 silences this at import; pytest's filterwarnings=error re-enables
# it). Unavoidable in the third-party code, so ignore exactly that message here. Matched
# by message, not by tqdm's warning class, so the filter still parses without tqdm.
pytestmark = pytest.mark.filterwarnings("ignore:rich is experimental/alpha")

# 2 envs x 32 steps = 64 env steps per rollout; checkpoints every 256 steps.
CONFIG = TrainConfig(algo_kwargs={"n_steps": 32, "batch_size": 64, "n_epochs": 1, "device": "cpu"})
ENV_ID = "support.toy_envs:RegimeGear-v0"


class StopAfter(BaseCallback):
    """Simulate an interruption: stop learning once ``num_timesteps >= n``."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n

    def _on_step(self) -> bool:
        return self.model.num_timesteps < self.n


class RecordStart(BaseCallback):
    """Remember ``num_timesteps`` when training starts."""

    def __init__(self) -> None:
        super().__init__()
        self.start: int | None = None

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True


def test_interrupt_and_resume(tmp_path) -> None:
    kw = {"n_envs": 2, "seed": 0, "log_dir": tmp_path, "checkpoint_every": 256, "vec_env": "dummy"}
    model = train(CONFIG, ENV_ID, 1024, callbacks=[StopAfter(600)], **kw)
    assert 600 <= model.num_timesteps < 1024
    ckpts = list_checkpoints(tmp_path / "checkpoints")
    assert [s for s, _ in ckpts] == [256, 512]
    assert not (tmp_path / "final_model.zip").exists()
    # lost work is less than one checkpoint interval
    assert model.num_timesteps - ckpts[-1][0] < 256

    start = RecordStart()
    resumed = train(CONFIG, ENV_ID, 1024, callbacks=[start], **kw)
    assert start.start == 512  # continues from the newest checkpoint, not from 0
    assert resumed.num_timesteps == 1024
    assert [s for s, _ in list_checkpoints(tmp_path / "checkpoints")][-1] == 1024
    final = PPOC.load(tmp_path / "final_model.zip", device="cpu")
    assert final.num_timesteps == 1024
    obs = np.array([[1.0, 0.5]], dtype=np.float32)
    np.testing.assert_array_equal(
        final.predict(obs, deterministic=True)[0], resumed.predict(obs, deterministic=True)[0]
    )
    # two log folders (one per start), each with a csv of rollouts
    runs = sorted((tmp_path / "logs").glob("run_*"))
    assert len(runs) == 2
    assert all((r / "progress.csv").stat().st_size > 0 for r in runs)
    # already finished: a third call trains nothing
    again = train(CONFIG, ENV_ID, 1024, **kw)
    assert again.num_timesteps == 1024


def test_resume_skips_corrupt_checkpoint(tmp_path) -> None:
    kw = {"n_envs": 2, "seed": 1, "log_dir": tmp_path, "checkpoint_every": 128, "vec_env": "dummy"}
    train(CONFIG, ENV_ID, 256, **kw)
    # a truncated newer file (as a crash during a non-atomic write would leave)
    (tmp_path / "checkpoints" / "ckpt_000000000999.zip").write_bytes(b"PK\x03\x04broken")
    start = RecordStart()
    model = train(CONFIG, ENV_ID, 384, callbacks=[start], **kw)
    assert start.start == 256 and model.num_timesteps == 384


def test_logging_fallbacks(tmp_path, monkeypatch, caplog) -> None:
    monkeypatch.setattr(train_mod, "has_tensorboard", lambda: False)
    monkeypatch.setattr(train_mod, "has_progress_bar", lambda: False)
    with caplog.at_level(logging.INFO, logger="snake.learning.train"):
        train(
            CONFIG,
            make_regime_gear_env,
            640,
            n_envs=2,
            log_dir=tmp_path,
            checkpoint_every=10_000,
            vec_env="dummy",
        )
    assert any("progress" in r.getMessage() for r in caplog.records)
    run = tmp_path / "logs" / "run_0"
    assert (run / "progress.csv").exists()
    assert not list(run.glob("events.out.tfevents*"))


@pytest.mark.skipif(not train_mod.has_tensorboard(), reason="tensorboard not installed")
def test_tensorboard_and_progress_bar(tmp_path) -> None:
    # SubprocVecEnv is covered in test_ppoc.py; dummy keeps this test fast
    train(CONFIG, ENV_ID, 128, n_envs=2, log_dir=tmp_path, vec_env="dummy", progress=True)
    assert list((tmp_path / "logs" / "run_0").glob("events.out.tfevents*"))
