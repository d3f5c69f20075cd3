"""Evaluation during training on validation goals, the best checkpoint, goal statistics."""

from __future__ import annotations

import copy
import csv
import json

import pytest

pytest.importorskip("pybullet")

from snake.control.controllers import load_controller
from snake.training import ship
from snake.training.evaluate import evaluate_controller
from snake.training.goal_stats import read_goals
from snake.training.train_tasks import RECIPES, run_recipe
from snake.training.validation import (
    EVALUATION_COLUMNS,
    VALIDATION_SEED,
    best_checkpoint,
    read_evaluations,
)


@pytest.fixture(scope="module")
def c1plus_run(tmp_path_factory):
    """A tiny C1+ run (1024 steps, 2 envs) validated every 512 steps on 3 goals."""
    run = tmp_path_factory.mktemp("c1plus")
    recipe = copy.deepcopy(RECIPES["c1+"])
    recipe["ppoc"].update(n_steps=128, batch_size=128, n_epochs=1)
    run_recipe("c1+", run, total_timesteps=1024, n_envs=2, vec_env="dummy", progress=False,
               recipe=recipe, eval_every=512, eval_goals=3)
    return run


def test_validation_writes_evaluations_and_the_best_checkpoint(c1plus_run):
    rows = read_evaluations(c1plus_run)
    with (c1plus_run / "evaluations.csv").open() as f:
        assert tuple(csv.DictReader(f).fieldnames) == EVALUATION_COLUMNS
    # at the start (the warm start), every 512 steps and at the end
    assert [int(r["timesteps"]) for r in rows] == [0, 512, 1024]
    for r in rows:
        assert r["goals"] == 3 and r["seed"] == VALIDATION_SEED
        assert r["success_rate"] == pytest.approx(r["successes"] / 3)
        assert r["wilson_low"] <= r["success_rate"] <= r["wilson_high"]
        assert (c1plus_run / "checkpoints" / r["checkpoint"]).is_file()
    best = best_checkpoint(c1plus_run)
    top = max(r["success_rate"] for r in rows)
    first_top = next(r for r in rows if r["success_rate"] == top)
    assert best["checkpoint"] == first_top["checkpoint"]
    assert best["validation_seeds"] == [VALIDATION_SEED, VALIDATION_SEED + 2]
    # the row is the checkpoint's deterministic success, as snake eval measures it
    ctrl = load_controller("c1+", model_path=c1plus_run / "checkpoints" / rows[1]["checkpoint"])
    again = evaluate_controller(ctrl, 3, VALIDATION_SEED)
    assert again.count("success") == rows[1]["successes"]
    assert again.count("jammed") == rows[1]["jammed"]


def test_validation_scores_reach_the_logger(c1plus_run):
    with (c1plus_run / "logs" / "run_0" / "progress.csv").open() as f:
        logged = [row for row in csv.DictReader(f) if row.get("eval/success_rate")]
    assert logged, "eval/success_rate is in progress.csv (and TensorBoard when installed)"
    rates = {round(float(r["success_rate"]), 6) for r in read_evaluations(c1plus_run)}
    assert {round(float(r["eval/success_rate"]), 6) for r in logged} <= rates
    from snake.learning.train import has_tensorboard

    if has_tensorboard():
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        events = EventAccumulator(str(c1plus_run / "logs" / "run_0")).Reload()
        assert "eval/success_rate" in events.Tags()["scalars"]
        assert "train/contact_share" in events.Tags()["scalars"]


def test_goal_statistics_and_contact_share(c1plus_run):
    goals = read_goals(c1plus_run)
    assert goals, "1024 steps of one-goal episodes end some goals"
    for g in goals:
        assert 0 <= g["contact_steps"] <= g["steps"] and g["action_steps"] == 0  # no R2
        assert g["success"] == (g["outcome"] == "success")
    with (c1plus_run / "logs" / "run_0" / "progress.csv").open() as f:
        shares = [float(r["train/contact_share"]) for r in csv.DictReader(f)
                  if r.get("train/contact_share")]
    assert shares and all(0.0 <= s <= 1.0 for s in shares)


def test_ship_best_records_the_validation(c1plus_run, tmp_path):
    ship.ship_policy("c1+", c1plus_run, "best", "snake train c1+ --eval-every 512",
                     dest=tmp_path)
    meta = json.loads((tmp_path / "c1plus.json").read_text())
    best = best_checkpoint(c1plus_run)
    assert meta["checkpoint"] == best["checkpoint"]
    assert meta["validation"]["chosen"] == "validation-best"
    assert meta["validation"]["validation_seeds"] == best["validation_seeds"]
    assert meta["validation"]["score"]["success_rate"] == best["success_rate"]
    # the recorded hyperparameters are the ones the run used (log std of the recipe)
    assert meta["recipe"]["ppoc"]["policy_kwargs"]["log_std_init"] == -0.5


def test_best_needs_a_validated_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="--eval-every"):
        best_checkpoint(tmp_path)


def test_training_experiment_plots_validation_success_and_goal_statistics(c1plus_run,
                                                                          tmp_path):
    from snake.experiments.training import run_training

    res = run_training(tmp_path, runs=[f"c1+={c1plus_run}"], eval_episodes=1)
    rows = read_evaluations(c1plus_run)
    assert [r["steps"] for r in res["success"]] == [int(r["timesteps"]) for r in rows]
    summary = {r["method"]: r for r in res["summary"]}
    plus = summary["c1+"]
    assert plus["final_success_mean"] == rows[-1]["success_rate"]
    goals = read_goals(c1plus_run)
    assert plus["training_goals"] == sum(g["outcome"] != "truncated" for g in goals)
    steps = sum(g["steps"] for g in goals)
    assert plus["contact_share"] == pytest.approx(
        sum(g["contact_steps"] for g in goals) / steps, abs=1e-4)
    # the local methods are scored in the runs' task (one goal, task reward): |return| < 3
    assert abs(summary["af-local"]["final_score_mean"]) < 3
    assert (tmp_path / "training_success.csv").is_file()
    assert (tmp_path / "training_scores.png").stat().st_size > 0


def test_snake_train_takes_the_eval_flags(monkeypatch, tmp_path):
    from snake.cli import main
    from snake.training import train_tasks

    seen = {}

    class _Model:
        num_timesteps = 0

    def fake_run_recipe(task, run_dir, **kwargs):  # records the call, trains nothing
        seen.update(kwargs, task=task)
        return _Model()

    monkeypatch.setattr(train_tasks, "run_recipe", fake_run_recipe)
    assert main(["train", "r2", "--run-dir", str(tmp_path / "r"), "--eval-every", "4096",
                 "--eval-goals", "7"]) == 0
    assert seen["task"] == "r2" and seen["eval_every"] == 4096 and seen["eval_goals"] == 7


def test_validation_in_worker_processes_gives_the_same_scores(c1plus_run, tmp_path):
    import shutil

    from stable_baselines3.common.logger import Logger

    from snake.learning.ppoc import PPOC
    from snake.training.validation import ValidationCallback

    run = tmp_path / "run"
    shutil.copytree(c1plus_run, run)
    serial = read_evaluations(run)[-1]
    model = PPOC.load(run / "checkpoints" / serial["checkpoint"], device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))
    callback = ValidationCallback(run, 1, 3, "c1+", workers=2)
    callback.init_callback(model)
    row = callback.evaluate()
    assert row["timesteps"] == serial["timesteps"]
    for key in ("successes", "jammed", "backward", "timeout", "mean_time_to_goal_s"):
        assert row[key] == pytest.approx(serial[key], nan_ok=True), key  # nan: no success
