"""Maze success of a steering P-controller: what the sim allows without learning.

A reference for the learned controllers (``snake eval``): every link gets the same tonic
action ``a = clip(-gain * theta_g, -1, 1)`` (the heading error), at one constant K_f, with
no feedback, the local reflex on the AF network, or on the MPF network, each at several
feedback gains. One trial = one maze goal, as :func:`snake.learning.evaluate_controller`.

Usage::

    python tools/maze_reference.py --episodes 50 --kf 0.35 --gains 0.05 0.1 0.2 1.0
"""

from __future__ import annotations

import argparse
import logging

import gymnasium as gym
import numpy as np

import snake.envs  # noqa: F401  (registers the ids)
from snake.learning.evaluate import step_outcome
from snake.learning.train_tasks import C1_ENV_OVERRIDES

log = logging.getLogger("maze_reference")


def success_rate(feedback: str, owner: str, gain: float, kf: float, steer_gain: float,
                 episodes: int, seed: int) -> tuple[float, dict[str, int]]:
    """Fraction of ``episodes`` first goals reached, and the count of every outcome."""
    overrides = {**C1_ENV_OVERRIDES, "options": (kf,), "feedback_gain": gain}
    env = gym.make("snake/ContactMaze-v0", feedback=feedback, feedback_owner=owner, **overrides)
    base = env.unwrapped
    outcomes: dict[str, int] = {}
    term = np.zeros(1, np.float32)
    try:
        for i in range(episodes):
            env.reset(seed=seed + i)
            outcome = "timeout"
            for _ in range(env.spec.max_episode_steps):
                a = float(np.clip(-steer_gain * base.theta_g, -1.0, 1.0))
                act = {"tonic": np.full(4, a, np.float32), "option": 0, "termination": term}
                _, _, terminated, truncated, info = env.step(act)
                outcome = step_outcome(info, terminated)
                if outcome != "timeout" or truncated:
                    break
            outcomes[outcome] = outcomes.get(outcome, 0) + 1
    finally:
        env.close()
    return outcomes.get("success", 0) / episodes, outcomes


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
        rate, outcomes = success_rate(form, owner, gain, args.kf, args.steer_gain,
                                      args.episodes, args.seed)
        log.info("%-24s %7.0f%%  %s", name, 100 * rate, outcomes)


if __name__ == "__main__":
    main()
