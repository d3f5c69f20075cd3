"""Maze success of a steering P-controller: what the sim allows without learning.

A reference for the learned controllers (``snake eval``): every link gets the same tonic
action ``a = clip(-gain * theta_g, -1, 1)`` (the heading error), at one constant K_f, with
no feedback, the local reflex on the AF network, or on the MPF network, each at several
feedback gains. One trial = one maze goal, as :func:`snake.training.evaluate_controller`.

Usage::

    python tools/maze_reference.py --episodes 50 --kf 0.35 --gains 0.05 0.1 0.2 1.0
"""

from __future__ import annotations

import argparse
import logging

import gymnasium as gym
import numpy as np

import snake.envs  # noqa: F401  (registers the ids)
from snake.envs.tonic import HeadingTonicPolicy
from snake.training.evaluate import EvalResult, evaluate_controller
from snake.training.train_tasks import C1_ENV_OVERRIDES

log = logging.getLogger("maze_reference")


class SteeringController:
    """:class:`HeadingTonicPolicy` behind the controller interface of ``evaluate_controller``.

    Parameters
    ----------
    feedback : {"af", "mpf"}
        CPG form.
    owner : {"none", "local"}
        ``feedback_owner`` of the maze env: no feedback or the local reflex.
    gain : float
        ``feedback_gain`` of the env.
    kf : float
        The one K_f option.
    steer_gain : float
        Steering gain [1/rad].
    """

    def __init__(self, feedback: str, owner: str, gain: float, kf: float,
                 steer_gain: float) -> None:
        self.method = f"steering ({feedback}, {owner})"
        self.env_kwargs = {**C1_ENV_OVERRIDES, "options": (kf,), "feedback_gain": gain,
                           "feedback": feedback, "feedback_owner": owner, "action_space": "dict"}
        self.policy = HeadingTonicPolicy(gain=steer_gain, option=0)
        self._base = None
        self._term = np.zeros(1, np.float32)

    def make_env(self, task: str = "maze") -> gym.Env:
        """The maze env of this setting (only ``task="maze"``)."""
        if task != "maze":
            raise ValueError(f"only the maze task is supported, got {task!r}")
        env = gym.make("snake/ContactMaze-v0", **self.env_kwargs)
        self._base = env.unwrapped
        return env

    def reset(self, seed: int | None = None) -> None:
        """Stateless: nothing to reset."""

    def act(self, obs, info) -> dict:
        """The env's action: the same steering bias on every link, option 0."""
        tonic, option, _ = self.policy(self._base.c1_observation())
        return {"tonic": tonic.astype(np.float32), "option": option, "termination": self._term}


def steering_trials(feedback: str, owner: str, gain: float, kf: float, steer_gain: float,
                    episodes: int, seed: int) -> EvalResult:
    """First-goal trials of the steering controller (:func:`evaluate_controller`)."""
    return evaluate_controller(SteeringController(feedback, owner, gain, kf, steer_gain),
                               episodes, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kf", type=float, default=0.35, help="constant frequency ratio K_f")
    parser.add_argument("--steer-gain", type=float, default=2.0, help="[1/rad]")
    parser.add_argument("--gains", type=float, nargs="+", default=[0.05, 0.1, 0.2, 1.0],
                        help="feedback gains of the reflex rows")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    rows = [("no feedback", "af", "none", 1.0)]
    rows += [(f"{form.upper()}-local, gain {g:g}", form, "local", g)
             for g in args.gains for form in ("af", "mpf")]
    log.info("steering P-controller, K_f = %g, %d maze goals (seeds %d-%d)", args.kf,
             args.episodes, args.seed, args.seed + args.episodes - 1)
    log.info("%-24s %8s  %s", "feedback", "success", "outcomes")
    for name, form, owner, gain in rows:
        res = steering_trials(form, owner, gain, args.kf, args.steer_gain, args.episodes,
                              args.seed)
        outcomes = {k: res.count(k) for k in ("success", "jammed", "backward", "timeout",
                                              "diverged") if res.count(k)}
        log.info("%-24s %7.0f%%  %s", name, 100 * res.success_rate, outcomes)


if __name__ == "__main__":
    main()
