"""Evaluation during training on a fixed validation goal set, as SB3's ``EvalCallback``.

Every ``every`` env steps (at a rollout boundary, after the policy update; also when a
fresh run starts and when training ends) :class:`ValidationCallback` writes the model as
the run's checkpoint of that step count, loads it as the method's controller
(:func:`snake.control.load_controller`, the same path ``snake eval`` takes) and runs
``goals`` deterministic one-goal trials (:func:`snake.training.evaluate.evaluate_controller`)
seeded ``seed .. seed + goals - 1``. Results:

* ``<run>/evaluations.csv`` -- one row per evaluation (:data:`EVALUATION_COLUMNS`):
  ``timesteps``, ``checkpoint``, ``goals``, ``success_rate`` with its Wilson 95 % bounds,
  the failure counts (``jammed``, ``backward``, ``timeout``, ``diverged``) and
  ``mean_time_to_goal_s``;
* ``eval/success_rate``, ``eval/wilson_low``, ``eval/wilson_high``, ``eval/jammed``,
  ``eval/mean_time_to_goal_s`` in the run's logger (``progress.csv``; TensorBoard when
  installed);
* ``<run>/best_checkpoint.json`` -- the validation-best checkpoint so far (highest success
  rate; the earlier one on a tie) with its score and the validation seeds; shipping uses it
  (``python -m snake.training.ship ... --checkpoint best``).

**Validation seeds**: :data:`VALIDATION_SEED` = 10^9 onwards. The results in docs/results
use seeds below 10^4 (maze 2000-2199, waypoints 5000-6199, teacher 7100-7199), and the
training envs' seeded resets are ``seed + resumed step count + env index``, below 10^9 for
any run of fewer than 10^9 steps: the three sets are disjoint.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from snake.analysis.stats import wilson_interval
from snake.control.controllers import load_controller
from snake.fileio import atomic_write_text
from snake.learning.train import _atomic_save, checkpoint_path
from snake.training.evaluate import EvalResult, evaluate_controller
from snake.training.parallel import EvalJob, evaluate_jobs

log = logging.getLogger(__name__)

__all__ = [
    "BEST_FILE",
    "EVALUATIONS_FILE",
    "EVALUATION_COLUMNS",
    "VALIDATION_SEED",
    "ValidationCallback",
    "best_checkpoint",
    "evaluation_row",
    "read_evaluations",
]

#: First validation seed (goal ``i`` uses ``VALIDATION_SEED + i``).
VALIDATION_SEED = 1_000_000_000
EVALUATIONS_FILE = "evaluations.csv"
BEST_FILE = "best_checkpoint.json"
EVALUATION_COLUMNS = ("timesteps", "checkpoint", "goals", "successes", "success_rate",
                      "wilson_low", "wilson_high", "jammed", "backward", "timeout", "diverged",
                      "mean_time_to_goal_s", "seed", "wall_s")


def evaluation_row(result: EvalResult, timesteps: int, checkpoint: str, seed: int,
                   wall_s: float) -> dict[str, Any]:
    """One ``evaluations.csv`` row of an evaluation result."""
    lo, hi = wilson_interval(result.count("success"), result.n)
    return {"timesteps": int(timesteps), "checkpoint": checkpoint, "goals": result.n,
            "successes": result.count("success"), "success_rate": result.success_rate,
            "wilson_low": round(lo, 4), "wilson_high": round(hi, 4),
            "jammed": result.count("jammed"), "backward": result.count("backward"),
            "timeout": result.count("timeout"), "diverged": result.count("diverged"),
            "mean_time_to_goal_s": round(result.mean_time_to_goal, 3), "seed": int(seed),
            "wall_s": round(wall_s, 1)}


def read_evaluations(run_dir: str | os.PathLike) -> list[dict[str, Any]]:
    """Rows of ``<run_dir>/evaluations.csv`` in file order (numbers parsed)."""
    path = Path(run_dir) / EVALUATIONS_FILE
    if not path.is_file():
        return []
    with path.open() as f:
        return [{k: (v if k == "checkpoint" else float(v)) for k, v in row.items()}
                for row in csv.DictReader(f)]


def best_checkpoint(run_dir: str | os.PathLike) -> dict[str, Any]:
    """The run's validation-best checkpoint record (``best_checkpoint.json``).

    Raises
    ------
    FileNotFoundError
        If the run was trained without ``--eval-every``.
    """
    path = Path(run_dir) / BEST_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the run has no validation record (train it with "
                                "--eval-every STEPS)")
    return json.loads(path.read_text())


class ValidationCallback(BaseCallback):
    """Deterministic success on the validation goals during training (module docstring).

    Parameters
    ----------
    run_dir : str or os.PathLike
        The run directory (``checkpoints/``, ``recipe.json``).
    every : int
        Env steps between evaluations, > 0.
    goals : int
        Validation goals per evaluation, > 0.
    method : str
        The controller the run trains (:data:`snake.control.controllers.METHODS`): ``"c1"``,
        ``"af-learning"``, ``"mpf-learning"`` or ``"c1+"``.
    c1_path : str, optional
        The frozen C1 of the learned regulators.
    task : {"maze", "free"}
    env_kwargs : dict, optional
        Arguments of the controller's ``make_env`` (e.g. ``level`` of the free task, ``maze``).
    seed : int
        First validation seed.
    workers : int
        Processes running the trials (1: in the training process); the training envs'
        workers idle meanwhile. The trials, and so the scores, are the same either way.
    """

    def __init__(self, run_dir: str | os.PathLike, every: int, goals: int, method: str,
                 c1_path: str | None = None, task: str = "maze",
                 env_kwargs: dict[str, Any] | None = None, seed: int = VALIDATION_SEED,
                 workers: int = 1) -> None:
        super().__init__()
        if every <= 0 or goals <= 0:
            raise ValueError(f"need eval every > 0 steps and goals > 0, got {every}, {goals}")
        self.run_dir = Path(run_dir)
        self.every = int(every)
        self.goals = int(goals)
        self.method = method
        self.c1_path = c1_path
        self.task = task
        self.env_kwargs = dict(env_kwargs or {})
        self.seed = int(seed)
        self.workers = max(1, int(workers))
        self.best: dict[str, Any] | None = None
        self._last = -1

    def _on_training_start(self) -> None:
        rows = read_evaluations(self.run_dir)
        if rows:
            self._last = int(rows[-1]["timesteps"])
            path = self.run_dir / BEST_FILE
            self.best = json.loads(path.read_text()) if path.is_file() else None
        if self._last < 0 or self.model.num_timesteps - self._last >= self.every:
            self.evaluate()

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps - self._last >= self.every:
            self.evaluate()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self.model.num_timesteps > self._last:
            self.evaluate()

    def evaluate(self) -> dict[str, Any]:
        """Evaluate the current model now; returns its ``evaluations.csv`` row."""
        n = int(self.model.num_timesteps)
        ckpt = checkpoint_path(self.run_dir / "checkpoints", n)
        if not ckpt.is_file():
            _atomic_save(self.model, ckpt)
        start = time.perf_counter()
        extra = {}
        if self.method in ("af-learning", "mpf-learning"):
            extra["c1_path"] = self.c1_path
        if self.workers > 1:
            job = EvalJob(self.method, self.goals, self.seed, self.task, None,
                          self.env_kwargs, {"model_path": ckpt, **extra})
            result = evaluate_jobs([job], self.workers)[0]
        else:
            ctrl = load_controller(self.method, model_path=ckpt, deterministic=True, **extra)
            result = evaluate_controller(ctrl, self.goals, self.seed, self.task,
                                         env_kwargs=self.env_kwargs)
        row = evaluation_row(result, n, ckpt.name, self.seed, time.perf_counter() - start)
        path = self.run_dir / EVALUATIONS_FILE
        new = not path.is_file()
        with path.open("a", newline="") as f:
            writer = csv.DictWriter(f, EVALUATION_COLUMNS)
            if new:
                writer.writeheader()
            writer.writerow(row)
        for key in ("success_rate", "wilson_low", "wilson_high", "jammed",
                    "mean_time_to_goal_s"):
            self.logger.record(f"eval/{key}", row[key])
        if self.best is None or row["success_rate"] > self.best["success_rate"]:
            self.best = {**row, "validation_seeds": [self.seed, self.seed + self.goals - 1],
                         "task": self.task, "method": self.method,
                         "env_kwargs": json.loads(json.dumps(self.env_kwargs, default=str))}
            atomic_write_text(self.run_dir / BEST_FILE, json.dumps(self.best, indent=2) + "\n")
        self._last = n
        log.info("validation at %d steps: %d / %d goals (%.0f %%, Wilson %.2f-%.2f), %d "
                 "jammed; best %s", n, row["successes"], row["goals"], 100 * row["success_rate"],
                 row["wilson_low"], row["wilson_high"], row["jammed"], self.best["checkpoint"])
        return row
