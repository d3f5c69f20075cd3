"""The one episode loop of the controllers: eval, experiments, demo and training evaluation.

An episode is ``env.reset(seed)``, ``controller.reset(seed)`` and then
``env.step(controller.act(obs, info))`` until its stop rule. Outcome bookkeeping follows
the env's task rules (``snake.envs.base``): ``"success"`` (head in the accepting circle),
a failure name (``"jammed"``, ``"backward"``), ``"diverged"`` (the env terminated without
either) or ``"timeout"`` (step limit, goal still open).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["STOP_RULES", "EpisodeResult", "run_episode", "step_outcome"]

#: When :func:`run_episode` stops (besides the step limit and termination/truncation):
#: ``"goal"`` at the first success or failure (one trial per goal), ``"success"`` at the
#: first success (failures resample the goal and go on), ``"end"`` never.
STOP_RULES = ("goal", "success", "end")


def step_outcome(info: dict, terminated: bool) -> str:
    """Outcome after one env step: ``"success"``, the failure name, ``"diverged"`` or ``"timeout"``.

    ``"timeout"`` means the goal is still open (keep stepping unless truncated).
    """
    if info["success"]:
        return "success"
    if info["failure"] is not None:
        return str(info["failure"])
    return "diverged" if terminated else "timeout"


@dataclass
class EpisodeResult:
    """Bookkeeping of one episode.

    Attributes
    ----------
    seed : int
    outcome : str
        First non-``"timeout"`` outcome (:func:`step_outcome`), else ``"timeout"``.
    outcome_time : float
        Simulated time of that outcome [s] (nan if none).
    time : float
        Simulated time at the end [s].
    steps : int
        Control steps run.
    total_reward : float
        Undiscounted return.
    path_length : float
        Length of the path of the robot's centre of mass [m] (``info["com"]``, summed over
        the control steps).
    kf_steps : dict
        K_f -> control steps run at it (``info["kf"]``: the option C1 chose).
    kf_switches : int
        Changes of K_f between consecutive control steps.
    n_success, n_failure : int
        The env's goal counters at the end.
    terminated, truncated : bool
        How the last step ended.
    info : dict
        Last step's info.
    """

    seed: int
    outcome: str = "timeout"
    outcome_time: float = math.nan
    time: float = 0.0
    steps: int = 0
    total_reward: float = 0.0
    path_length: float = 0.0
    kf_steps: dict = field(default_factory=dict)
    kf_switches: int = 0
    n_success: int = 0
    n_failure: int = 0
    terminated: bool = False
    truncated: bool = False
    info: dict = field(default_factory=dict, repr=False)


def run_episode(env, controller, seed: int, max_steps: int | None = None, until: str = "goal",
                on_step: Callable[[dict, float], None] | None = None,
                on_reset: Callable[[dict], None] | None = None) -> EpisodeResult:
    """Run one episode of ``controller`` in ``env``.

    Parameters
    ----------
    env : gymnasium.Env
        The controller's env (``controller.make_env``).
    controller : snake.control.controllers.Controller
        ``reset(seed)`` and ``act(obs, info)``.
    seed : int
        Seed of ``env.reset`` and ``controller.reset``.
    max_steps : int, optional
        Step limit (default: the env spec's ``max_episode_steps``, else unlimited).
    until : {"goal", "success", "end"}
        Stop rule, see :data:`STOP_RULES`.
    on_step : callable, optional
        ``on_step(info, reward)`` after every step (traces, frames).
    on_reset : callable, optional
        ``on_reset(info)`` after the reset.

    Returns
    -------
    EpisodeResult
    """
    if until not in STOP_RULES:
        raise ValueError(f"until must be one of {STOP_RULES}, got {until!r}")
    if max_steps is None:
        spec = getattr(env, "spec", None)
        max_steps = getattr(spec, "max_episode_steps", None)
    limit = math.inf if max_steps is None else int(max_steps)
    obs, info = env.reset(seed=seed)
    controller.reset(seed)
    if on_reset is not None:
        on_reset(info)
    result = EpisodeResult(seed=seed)
    com = np.asarray(info["com"], float)
    kf = info.get("kf")
    while result.steps < limit:
        obs, reward, terminated, truncated, info = env.step(controller.act(obs, info))
        result.steps += 1
        com_next = np.asarray(info["com"], float)
        result.path_length += float(np.hypot(*(com_next - com)))
        com = com_next
        if "kf" in info:
            result.kf_steps[info["kf"]] = result.kf_steps.get(info["kf"], 0) + 1
            result.kf_switches += result.steps > 1 and info["kf"] != kf
            kf = info["kf"]
        result.terminated, result.truncated = bool(terminated), bool(truncated)
        result.total_reward += float(reward)
        if on_step is not None:
            on_step(info, float(reward))
        outcome = step_outcome(info, terminated)
        if outcome != "timeout" and result.outcome == "timeout":
            result.outcome, result.outcome_time = outcome, float(info["time"])
        if (terminated or truncated or (until == "goal" and outcome != "timeout")
                or (until == "success" and outcome == "success")):
            break
    result.time = float(info["time"])
    result.n_success = int(info.get("n_success", 0))
    result.n_failure = int(info.get("n_failure", 0))
    result.info = info
    return result
