"""C1's steering teacher on free-space curriculum goals, at each K_f option.

The measurement behind ``teacher_kf`` of the c1 recipe (docs/controllers.md, "The
teacher's K_f"): the steering law of :func:`snake.training.train_tasks.c1_teacher` at one
K_f drives C1's free-space env (the shipped C1's settings) through ``snake eval``'s trials
(one goal per trial, seeds ``seed .. seed + goals - 1``). Prints one JSON line per
(K_f, level): goals reached, the failures by kind, the mean time to goal.

Usage::

    python tools/c1_teacher_levels.py --kf 0.25 0.35 0.5 0.6 0.75 --levels 11 12 \\
        --goals 100 --seed 7100
"""

from __future__ import annotations

import argparse
import json
import logging
from collections import Counter

import numpy as np

from snake.argtypes import nonnegative_int, positive_int
from snake.control.controllers import TonicController
from snake.training.evaluate import run_trial
from snake.training.train_tasks import C1_OPTIONS, c1_teacher

log = logging.getLogger("c1_teacher_levels")


class TeacherController:
    """The teacher as a ``run_trial`` controller (``reset`` / ``act`` on the raw observation)."""

    def __init__(self, kf: float) -> None:
        self.teacher = c1_teacher(kf)
        self.method = f"teacher-kf{kf}"

    def reset(self, seed: int | None = None) -> None:
        """The law has no state."""

    def act(self, obs: np.ndarray, info: dict | None = None) -> dict:
        """``{"tonic", "option"}`` of the steering law."""
        tonic, option, _ = self.teacher(np.asarray(obs))
        return {"tonic": tonic.astype(np.float32), "option": int(option)}


def measure(kf: float, level: int, seed: int, goals: int) -> dict:
    """Outcomes of the K_f ``kf`` teacher on ``goals`` level-``level`` goals."""
    env = TonicController("c1").make_env("free", level=level)
    controller = TeacherController(kf)
    try:
        trials = [run_trial(env, controller, seed + i, None) for i in range(goals)]
    finally:
        env.close()
    times = [t.time for t in trials if t.outcome == "success"]
    return {"kf": kf, "level": level, "seed": seed, "goals": goals,
            "reached": len(times), "outcomes": dict(Counter(t.outcome for t in trials)),
            "mean_time_to_goal_s": round(float(np.mean(times)), 2) if times else None}


def main(argv: list[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--kf", type=float, nargs="+", default=list(C1_OPTIONS),
                   help="teacher K_f values, each one of C1's options (default: all)")
    p.add_argument("--levels", type=nonnegative_int, nargs="+", default=[11, 12])
    p.add_argument("--goals", type=positive_int, default=100)
    p.add_argument("--seed", type=nonnegative_int, default=7100)
    args = p.parse_args(argv)
    bad = [k for k in args.kf if k not in C1_OPTIONS]
    if bad:
        p.error(f"--kf {bad} not among C1's K_f options {list(C1_OPTIONS)}")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for kf in args.kf:
        for level in args.levels:
            print(json.dumps(measure(kf, level, args.seed, args.goals)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
