"""Evaluation of the controllers: success rate, time to goal, jams.

One **trial** is one goal: the episode runs from ``reset(seed)`` until the first of

* success -- the head enters the accepting circle (``info["success"]``),
* failure -- jammed for 900 ms (``"jammed"``) or moving away from the goal for 7.2 s
  (``"backward"``), as the env's task rules define,
* ``"diverged"`` -- the env terminated (simulation diverged),
* ``"timeout"`` -- ``max_steps`` control steps (default: the env's time limit).

Start-up: the controllers' envs set the ``jam_grace`` of their policy's settings (3 s,
:class:`snake.control.settings.ControllerSettings`), so that no trial counts as jammed while
the robot gets going from rest (docs/controllers.md, "Jam grace").

Trial ``i`` uses seed ``seed + i`` for the env (maze layout, start pose, domain
randomization) and the controller.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from snake.control.controllers import METHODS, load_controller
from snake.control.episodes import run_episode
from snake.progress import tick

log = logging.getLogger(__name__)

#: Table cell of a mean over no trials (an en dash).
NO_VALUE = "\u2013"

__all__ = [
    "EvalResult",
    "Trial",
    "episode_scores",
    "evaluate",
    "evaluate_controller",
    "format_mean",
    "format_table",
    "run_trial",
]


@dataclass
class Trial:
    """Outcome of one goal: ``outcome`` in {"success", "jammed", "backward", "diverged",
    "timeout"}, ``time`` [s] at the end of the trial, ``path_length_m`` the length of the
    centre of mass's path [m] and ``mean_speed_mps`` that length over the time [m/s];
    ``kf_steps`` the control steps at each K_f (``"0.5": 212``) and ``kf_switches`` the K_f
    changes between steps (how C1 used its options)."""

    seed: int
    outcome: str
    time: float
    path_length_m: float = float("nan")
    kf_steps: dict = field(default_factory=dict)
    kf_switches: int = 0

    @property
    def mean_speed_mps(self) -> float:
        """Mean speed along the path [m/s] (nan for a trial of no time)."""
        return self.path_length_m / self.time if self.time > 0 else float("nan")


@dataclass
class EvalResult:
    """Trials of one method on one task, with summary properties."""

    method: str
    task: str
    trials: list[Trial] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Number of trials."""
        return len(self.trials)

    def count(self, outcome: str) -> int:
        """Trials that ended with ``outcome``."""
        return sum(t.outcome == outcome for t in self.trials)

    @property
    def success_rate(self) -> float:
        """Fraction of trials that reached the goal."""
        return self.count("success") / max(self.n, 1)

    @property
    def mean_time_to_goal(self) -> float:
        """Mean time of the successful trials [s] (nan if none)."""
        times = [t.time for t in self.trials if t.outcome == "success"]
        return float(np.mean(times)) if times else float("nan")

    @property
    def mean_speed(self) -> float:
        """Mean over the trials of each trial's mean speed [m/s] (nan if none)."""
        speeds = [t.mean_speed_mps for t in self.trials if np.isfinite(t.mean_speed_mps)]
        return float(np.mean(speeds)) if speeds else float("nan")

    @property
    def kf_share(self) -> dict[str, float]:
        """Share of all the trials' control steps at each K_f (how C1 used its options)."""
        steps: dict[str, int] = {}
        for t in self.trials:
            for k, n in t.kf_steps.items():
                steps[k] = steps.get(k, 0) + n
        total = sum(steps.values())
        return {k: round(n / total, 4) for k, n in sorted(steps.items(), key=lambda kv:
                                                          float(kv[0]))} if total else {}

    @property
    def kf_switches_per_goal(self) -> float:
        """Mean K_f changes per trial (nan if none)."""
        return float(np.mean([t.kf_switches for t in self.trials])) if self.trials else math.nan

    def summary(self) -> dict:
        """Counts and rates as a JSON-friendly dict."""
        return {"method": self.method, "task": self.task, "episodes": self.n,
                "success_rate": self.success_rate, "mean_time_to_goal_s": self.mean_time_to_goal,
                "jammed": self.count("jammed"), "backward": self.count("backward"),
                "diverged": self.count("diverged"), "timeout": self.count("timeout"),
                "mean_speed_mps": self.mean_speed, "kf_share": self.kf_share,
                "kf_switches_per_goal": self.kf_switches_per_goal,
                "trials": [{**asdict(t), "mean_speed_mps": t.mean_speed_mps}
                           for t in self.trials]}


def run_trial(env, controller, seed: int, max_steps: int | None = None,
              on_step: Callable[[dict, float], None] | None = None,
              on_reset: Callable[[dict], None] | None = None) -> Trial:
    """One trial (the first goal) of ``controller`` in its ``env``, seeded ``seed``.

    The episode is independent of what ran in ``env`` before (``reset(seed)`` rebuilds the
    world and the controller's state), so trials may run in any order or process.
    ``on_step`` and ``on_reset`` are :func:`snake.control.episodes.run_episode`'s hooks (a
    viewer's).
    """
    ep = run_episode(env, controller, seed, max_steps, until="goal", on_step=on_step,
                     on_reset=on_reset)
    log.debug("%s trial %d: %s at %.2f s", controller.method, ep.seed, ep.outcome, ep.time)
    return Trial(ep.seed, ep.outcome, ep.time, ep.path_length,
                 {f"{k:g}": n for k, n in sorted(ep.kf_steps.items())}, ep.kf_switches)


def evaluate_controller(controller, episodes: int = 50, seed: int = 0, task: str = "maze",
                        max_steps: int | None = None, env_kwargs: dict | None = None,
                        on_trial: Callable[[Trial], None] | None = None) -> EvalResult:
    """Run ``episodes`` trials of ``controller`` (see the module docstring).

    Parameters
    ----------
    controller : snake.control.controllers.Controller
    episodes : int
    seed : int
        Trial ``i`` is seeded ``seed + i``.
    task : {"maze", "free"}
    max_steps : int, optional
        Step limit of a trial (default: the env's episode limit, 3000 maze / 1500 free).
    env_kwargs : dict, optional
        Extra arguments of :meth:`Controller.make_env`.
    on_trial : callable, optional
        ``on_trial(trial)`` after each trial (progress bars).

    Returns
    -------
    EvalResult
    """
    env = controller.make_env(task, **(env_kwargs or {}))
    result = EvalResult(controller.method, task)
    try:
        for i in range(episodes):
            result.trials.append(run_trial(env, controller, seed + i, max_steps))
            if on_trial is not None:
                on_trial(result.trials[-1])
    finally:
        env.close()
    return result


def episode_scores(controller, episodes: int = 10, seed: int = 0, task: str = "maze",
                   env_kwargs: dict | None = None) -> dict:
    """Training-style score: full episodes (60 s maze) with the env resampling goals.

    This is the quantity of the paper's training-score comparison (return of whole
    episodes in the training env), unlike the per-goal trials of :func:`evaluate_controller`.

    Returns
    -------
    dict
        ``method``, ``episodes``, ``mean_return``, ``std_return``, ``returns``,
        ``goals_reached`` and ``failures`` (per episode, the env's counters).
    """
    env = controller.make_env(task, **(env_kwargs or {}))
    returns, reached, failed = [], [], []
    try:
        for i in range(episodes):
            ep = run_episode(env, controller, seed + i, until="end")
            returns.append(ep.total_reward)
            reached.append(ep.n_success)
            failed.append(ep.n_failure)
            tick(text=f"score {controller.method}")  # the command's progress bar, if open
    finally:
        env.close()
    return {"method": controller.method, "episodes": episodes,
            "mean_return": float(np.mean(returns)), "std_return": float(np.std(returns)),
            "returns": returns, "goals_reached": reached, "failures": failed}


def evaluate(method: str, episodes: int = 50, seed: int = 0, task: str = "maze",
             max_steps: int | None = None, env_kwargs: dict | None = None,
             on_trial: Callable[[Trial], None] | None = None,
             **controller_kwargs) -> EvalResult:
    """:func:`evaluate_controller` of :func:`snake.control.load_controller` ``(method)``."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    ctrl = load_controller(method, **controller_kwargs)
    return evaluate_controller(ctrl, episodes, seed, task, max_steps, env_kwargs, on_trial)


def format_table(results: list[EvalResult]) -> str:
    """Plain-text table: method, task, episodes, success, mean time to goal, mean speed,
    failures; "–" where a mean has no trials (no success, no time)."""
    head = (f"{'method':<14}{'task':<6}{'episodes':>9}{'success':>9}{'time [s]':>10}"
            f"{'speed [m/s]':>12}{'jammed':>8}{'backward':>9}{'timeout':>8}{'diverged':>9}")
    rows = [head, "-" * len(head)]
    for r in results:
        rows.append(f"{r.method:<14}{r.task:<6}{r.n:>9d}{100 * r.success_rate:>8.0f}%"
                    f"{format_mean(r.mean_time_to_goal, '.1f'):>10}"
                    f"{format_mean(r.mean_speed, '.3f'):>12}{r.count('jammed'):>8d}"
                    f"{r.count('backward'):>9d}{r.count('timeout'):>8d}"
                    f"{r.count('diverged'):>9d}")
    return "\n".join(rows)


def format_mean(value: float, spec: str) -> str:
    """``value`` formatted with ``spec``, or "–" for the nan of a mean over no trials."""
    return NO_VALUE if math.isnan(value) else format(value, spec)
