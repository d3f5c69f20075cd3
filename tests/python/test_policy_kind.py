"""Policy files checked against the method before use (issue 44, point 5)."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import snake.envs  # noqa: F401  (registers the env ids)
from snake.control.controllers import load_controller
from snake.control.registry import policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.learning.policy_file import is_run_checkpoint


@pytest.fixture(scope="module")
def c1_run(tmp_path_factory) -> Path:
    """A run directory of a (one-update) C1: recipe.json with its task and settings, the
    run's final_model.zip."""
    from snake.control.adapters import ScaledObservation
    from snake.learning.ppoc import PPOC
    from snake.training.train_tasks import C1_OBS_SCALE

    run = tmp_path_factory.mktemp("run")
    env = ScaledObservation(gym.make("snake/GoalTracking-v0"), C1_OBS_SCALE)
    model = PPOC("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=3,
                 policy_kwargs={"net_arch": [16, 16]}, device="cpu")
    model.learn(16)
    env.close()
    settings = ControllerSettings(feedback_gain=0.3)  # not the default: read from the run
    (run / "recipe.json").write_text(json.dumps({"task": "c1", "feedback": None,
                                                 "settings": settings.to_dict()}))
    model.save(run / "final_model.zip")
    return run


@pytest.mark.parametrize(("method", "flag", "name", "message"), [
    ("c1", "model_path", "r2_af", "--model r2_af.safetensors is an R2 (AF) policy; "
                                  "use --method af-learning"),
    ("mpf-learning", "model_path", "r2_af", "is an R2 (AF) policy; use --method af-learning"),
    ("af-learning", "model_path", "c1", "is a C1 policy; use --method c1, af-local or "
                                        "mpf-local"),
    ("c1+", "model_path", "c1", "is a C1 policy"),
    ("af-local", "model_path", "c1+", "is a C1+ policy; use --method c1+"),
    ("af-learning", "c1_path", "c1+", "--c1 c1plus.safetensors is a C1+ policy; --c1 takes "
                                         "a C1 policy"),
])
def test_a_policy_of_another_kind_is_refused_with_the_method_to_use(method, flag, name,
                                                                      message):
    with pytest.raises(ValueError) as err:
        load_controller(method, **{flag: policy_path(name)})
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_cli_prints_one_line_not_a_traceback():
    # the reshape error of issue 44: an R2 method given the C1 file
    res = subprocess.run([sys.executable, "-m", "snake.cli", "eval", "--method", "af-learning",
                          "--model", str(policy_path("c1")), "--episodes", "1",
                          "--workers", "1", "--no-progress"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode != 0
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "use --method c1, af-local or mpf-local" in lines[0], res.stderr
    assert "Traceback" not in res.stderr and "reshape" not in res.stderr


def test_a_runs_own_final_model_is_trusted_and_its_recipe_read(c1_run, caplog):
    final = c1_run / "final_model.zip"
    assert is_run_checkpoint(final)
    with caplog.at_level(logging.WARNING):
        ctrl = load_controller("af-local", model_path=final)  # no --trust needed
    assert ctrl.settings.feedback_gain == pytest.approx(0.3)  # the run's, not the default
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    with pytest.raises(ValueError, match="is a C1 policy; use --method c1"):
        load_controller("c1+", model_path=final)


def test_a_record_contradicting_the_network_is_refused(c1_run, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "final_model.zip").write_bytes((c1_run / "final_model.zip").read_bytes())
    (run / "recipe.json").write_text(json.dumps({"task": "r2", "feedback": "af"}))
    with pytest.raises(ValueError, match=r"recorded as an R2 \(AF\) policy but its network "
                                         r"\(13 observations"):
        load_controller("af-learning", model_path=run / "final_model.zip")


def test_the_no_settings_warning_is_one_line(c1_run, tmp_path, caplog):
    lone = tmp_path / "mine.zip"  # a zip with no record next to it
    lone.write_bytes((c1_run / "final_model.zip").read_bytes())
    with caplog.at_level(logging.WARNING):
        assert policy_settings(lone) == ControllerSettings()
    (msg,) = [r.getMessage() for r in caplog.records]
    assert "ControllerSettings(" not in msg and "\n" not in msg and len(msg) < 200
    assert "mine.json" in msg
