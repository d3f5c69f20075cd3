"""Escape task with the way out given: is the pocket passable for this robot at all?

A reference for ``snake experiment escape``: C1's steering teacher (the steering law along
the CPG's steering pattern) steers at the waypoints of the way out instead of at the goal:
0.3 m beyond the pocket's exit (on the robot's left), then 0.25 m past the front wall's
end, then the goal (a waypoint counts as passed within 0.12 m). Same env as the
experiment's AF-local or C1 rows (their settings, the 120 s limit, c), same seeds. Reports
trials reaching the goal, the time of the pocket exit and of the goal.

Usage::

    python tools/escape_reference.py --trials 5 --c 0.2 0.5 --feedback local none
"""

from __future__ import annotations

import argparse
import logging
import math

import numpy as np

from snake.argtypes import finite_float, nonnegative_int, positive_int
from snake.control.controllers import maze_env_kwargs
from snake.envs.contact_maze import ContactMazeEnv
from snake.experiments.runner import load_method, task_step_limit
from snake.training.train_tasks import c1_teacher

log = logging.getLogger("escape_reference")


def route(env: ContactMazeEnv) -> list[np.ndarray]:
    """Waypoints of the way out of the pocket of ``env`` (after its reset)."""
    cans = env.sim.obstacles.centers
    head, exit_point = env.head.copy(), env.escape_exit
    out = exit_point + 0.3 * (exit_point - head) / np.linalg.norm(exit_point - head)
    wall = cans[6] - cans[4]  # the front wall, from beside the head to its far end
    past_wall = cans[6] + 0.25 * wall / np.linalg.norm(wall)
    return [out, past_wall, env.goal.copy()]


def trial(feedback_owner: str, c: float, seed: int) -> dict:
    """One escape trial along :func:`route` (AF network; the reflex if ``"local"``)."""
    method = "af-local" if feedback_owner == "local" else "c1"
    settings = load_method(method).settings  # the experiment's env for that row
    env = ContactMazeEnv(task="escape", **{**maze_env_kwargs(method, settings),
                                           "c": c})
    teacher = c1_teacher()
    env.reset(seed=seed)
    points, k = route(env), 0
    exit_time = goal_time = math.nan
    term = np.zeros(1, np.float32)
    for _ in range(task_step_limit("escape")):
        while k < len(points) - 1 and np.linalg.norm(points[k] - env.head) < 0.12:
            k += 1
        d = points[k] - env.head
        obs = env.c1_observation().copy()
        obs[2] = math.remainder(math.atan2(d[1], d[0]) - env.heading, math.tau)
        tonic, option, _ = teacher(obs)
        _, _, terminated, _, info = env.step({"tonic": tonic.astype(np.float32),
                                              "option": option, "termination": term})
        if not info["in_pocket"] and math.isnan(exit_time):
            exit_time = info["time"]
        if info["success"]:
            goal_time = info["time"]
            break
        if terminated:
            break
    env.close()
    return {"seed": seed, "c": c, "exit_s": exit_time, "goal_s": goal_time}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=positive_int, default=5)
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    parser.add_argument("--c", type=finite_float, nargs="+", default=[0.2, 0.5])
    parser.add_argument("--feedback", nargs="+", choices=("local", "none"),
                        default=["local", "none"])
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for owner in args.feedback:
        for c in args.c:
            rows = [trial(owner, c, args.seed + k) for k in range(args.trials)]
            done = [r["goal_s"] for r in rows if not math.isnan(r["goal_s"])]
            exits = [r["exit_s"] for r in rows if not math.isnan(r["exit_s"])]
            log.info("%-5s c=%.1f: goal %d/%d (mean %.1f s), pocket exit %d/%d (mean %.1f s)",
                     "AF-local" if owner == "local" else "none", c, len(done), len(rows),
                     np.mean(done) if done else math.nan, len(exits), len(rows),
                     np.mean(exits) if exits else math.nan)


if __name__ == "__main__":
    main()
