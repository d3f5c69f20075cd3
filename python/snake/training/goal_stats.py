"""What the training envs' goals were like: return, outcome and contact, per goal.

:class:`GoalStatsCallback` follows every training env step by step and closes a goal's
row when the goal ends (success, a failure, or the episode's end). It writes
``<run>/goals.csv`` and logs, per rollout:

* ``train/contact_share`` -- the share of the rollout's env steps in which a tactile sensor
  touched (the contact vector N is not 0), ``train/action_share`` -- of those in which
  R2's action reached the robot (``info["action_used"]`` on any link; 0 for the methods
  without R2);
* ``train/goal_success_rate`` and ``train/return_success_corr`` -- the success rate of the
  last ``window`` goals and the Pearson correlation of their returns with their success
  (point-biserial: does the return measure the task?). A goal cut by the episode's step
  limit (``"truncated"``, the paper's 60 s episodes) is neither and is left out of both.

:func:`return_success_correlation` and :func:`read_goals` compute the same from the CSV.
"""

from __future__ import annotations

import csv
import math
import os
from collections import deque
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["GOAL_COLUMNS", "GoalStatsCallback", "read_goals", "return_success_correlation"]

#: Columns of ``goals.csv``.
GOAL_COLUMNS = ("timesteps", "env", "return", "success", "outcome", "steps", "contact_steps",
                "action_steps")


def return_success_correlation(returns, successes) -> float:
    """Pearson correlation of goal returns with success (0/1); nan if either is constant."""
    r = np.asarray(returns, float)
    s = np.asarray(successes, float)
    if r.size < 2 or np.ptp(r) == 0 or np.ptp(s) == 0:
        return math.nan
    return float(np.corrcoef(r, s)[0, 1])


def read_goals(run_dir: str | os.PathLike) -> list[dict]:
    """Rows of ``<run_dir>/goals.csv`` (numbers parsed; ``outcome`` a string)."""
    path = Path(run_dir) / "goals.csv"
    if not path.is_file():
        return []
    with path.open() as f:
        return [{k: (v if k == "outcome" else float(v)) for k, v in row.items()}
                for row in csv.DictReader(f)]


class GoalStatsCallback(BaseCallback):
    """Per-goal returns and outcomes, and the contact shares of the training steps.

    Parameters
    ----------
    run_dir : str or os.PathLike
        ``goals.csv`` goes here (appended to on a resume).
    window : int
        Goals behind ``train/goal_success_rate`` and ``train/return_success_corr``.
    """

    def __init__(self, run_dir: str | os.PathLike, window: int = 200) -> None:
        super().__init__()
        self.path = Path(run_dir) / "goals.csv"
        self.recent: deque = deque(maxlen=int(window))
        self._file = None
        self._writer = None

    def _init_callback(self) -> None:
        n = self.training_env.num_envs
        self._ret = np.zeros(n)
        self._steps = np.zeros(n, int)
        self._contact = np.zeros(n, int)
        self._action = np.zeros(n, int)
        self._rollout = np.zeros(3, int)  # steps, with contact, with R2's action used
        new = not self.path.is_file()
        self._file = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, GOAL_COLUMNS)
        if new:
            self._writer.writeheader()

    def _on_rollout_start(self) -> None:
        self._rollout[:] = 0

    def _on_step(self) -> bool:
        rewards = self.locals["rewards"]
        dones = self.locals["dones"]
        for i, info in enumerate(self.locals["infos"]):
            contact = bool(np.any(np.asarray(info.get("contact", 0.0)) != 0))
            used = bool(np.any(info.get("action_used", False)))
            self._ret[i] += float(rewards[i])
            self._steps[i] += 1
            self._contact[i] += contact
            self._action[i] += used
            self._rollout += (1, contact, used)
            outcome = None
            if info.get("success"):
                outcome = "success"
            elif info.get("failure") is not None:
                outcome = str(info["failure"])
            elif dones[i]:
                outcome = "truncated" if info.get("TimeLimit.truncated") else "diverged"
            if outcome is not None:
                self._close(i, outcome)
        return True

    def _close(self, i: int, outcome: str) -> None:
        success = int(outcome == "success")
        self._writer.writerow({"timesteps": self.num_timesteps, "env": i,
                               "return": round(float(self._ret[i]), 6), "success": success,
                               "outcome": outcome, "steps": int(self._steps[i]),
                               "contact_steps": int(self._contact[i]),
                               "action_steps": int(self._action[i])})
        if outcome != "truncated":
            self.recent.append((float(self._ret[i]), success))
        self._ret[i] = 0.0
        self._steps[i] = self._contact[i] = self._action[i] = 0

    def _on_rollout_end(self) -> None:
        steps, contact, used = (int(v) for v in self._rollout)
        if steps:
            self.logger.record("train/contact_share", contact / steps)
            self.logger.record("train/action_share", used / steps)
        if self.recent:
            ret, ok = zip(*self.recent, strict=True)
            self.logger.record("train/goal_success_rate", float(np.mean(ok)))
            corr = return_success_correlation(ret, ok)
            if not math.isnan(corr):
                self.logger.record("train/return_success_corr", corr)
        self._file.flush()

    def _on_training_end(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
