"""Re-run waypoint runs at another physics step: does the divergence defect go with it?

A diagnosis for docs/sim.md's known defect, not a model change (the frozen model keeps
its 13 sub-steps per 1/30 s control step). Takes the ``waypoints.csv`` of randomized
``snake experiment waypoints --dr`` runs, picks the runs that ended before 120 s without
completing their figure (the diverged ones), and re-runs each at the model's step and at
``--substeps``; with ``--method`` and ``--run`` it also re-runs that method's policies on
every scene of ``--seed .. --seed + --trials - 1`` at ``--substeps``, for the rate over a
whole set. Writes one CSV row per run.

Usage::

    python tools/waypoint_physics_step.py docs/results/waypoints-seeds-dr/waypoints.csv \\
        docs/results/waypoints-replication-dr/waypoints.csv \\
        docs/results/waypoints-replication-seeds-dr/waypoints.csv --substeps 26 \\
        --method mpf-learning --run shipped --run runs/r2_mpf_seed1/...zip \\
        --seed 6100 --trials 100 --csv docs/results/physics-step/runs.csv
"""

from __future__ import annotations

import argparse
import csv
import logging
from pathlib import Path

from snake.argtypes import nonnegative_int, positive_int
from snake.control.controllers import METHODS
from snake.control.settings import ControllerSettings
from snake.experiments.config import shipped_config
from snake.experiments.runner import TASK_SECONDS, load_policy_runs, task_step_limit
from snake.experiments.waypoints import TASKS, WaypointSetup, run_one
from snake.training.parallel import run_in_processes

log = logging.getLogger("waypoint_physics_step")

#: The frozen model's physics steps per control step (13 at the policies' 1/30 s).
DEFAULT_SUBSTEPS = ControllerSettings().sim_config().physics_substeps

COLUMNS = ("method", "policy", "task", "seed", "substeps", "ended_early", "completed",
           "time_s", "n_failures")


def _ended_early(task: str, completed: bool, time_s: float) -> bool:
    """Ended before the task's time limit without completing: the env terminated it."""
    return not completed and time_s < TASK_SECONDS[task] - 0.1


def run(method: str, policy: str, task: str, seed: int, substeps: int | None) -> dict:
    """One randomized waypoint run, :func:`snake.experiments.waypoints.run_one` as
    ``snake experiment waypoints --dr`` runs it, at ``substeps`` physics steps per control
    step (None: the model's own)."""
    shipped, _ = shipped_config("waypoints")  # the experiment's figure size and c
    setup = WaypointSetup(size=float(shipped["size"]), c=float(shipped["c"]),
                          max_steps=task_step_limit(task), cans="dense", dr=True,
                          physics_substeps=substeps)
    row, _ = run_one(method, None if policy == "shipped" else policy, task, seed, setup)
    return {"method": method, "policy": policy, "task": task, "seed": seed,
            "substeps": substeps or DEFAULT_SUBSTEPS,
            "ended_early": int(_ended_early(task, row["completed"], row["time_s"])),
            "completed": int(row["completed"]), "time_s": round(row["time_s"], 3),
            "n_failures": row["n_failures"]}


def ended_early(paths: list[Path]) -> list[tuple[str, str, str, int]]:
    """``(method, policy, task, seed)`` of every run in ``paths`` that ended before its
    time limit without completing (once each; a shipped policy file counts as "shipped")."""
    found: dict[tuple, None] = {}
    for path in paths:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = {"task", "method", "seed", "status", "completed", "time_s",
                       "policy"} - set(reader.fieldnames or ())
            if missing:
                raise ValueError(f"{path}: not a waypoints.csv (no {', '.join(sorted(missing))})")
            for row in reader:
                if row["status"] != "ok" or not _ended_early(
                        row["task"], row["completed"] == "1", float(row["time_s"])):
                    continue
                policy = row["policy"]
                if policy.startswith("python/snake/policies/"):
                    policy = "shipped"
                found[(row["method"], policy, row["task"], int(row["seed"]))] = None
    return list(found)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csvs", nargs="+", type=Path, help="waypoints.csv of --dr runs")
    parser.add_argument("--substeps", type=positive_int, default=26,
                        help="physics steps per control step to compare (model: 13)")
    parser.add_argument("--method", choices=METHODS,
                        help="also re-run this method's --run policies on every scene")
    parser.add_argument("--run", action="append", default=[], metavar="POLICY",
                        help="a policy of --method: 'shipped' or a file (repeatable)")
    parser.add_argument("--seed", type=nonnegative_int, default=6100,
                        help="first scene for --method")
    parser.add_argument("--trials", type=nonnegative_int, default=0,
                        help="scenes per task for --method (0: only the early-ended runs)")
    parser.add_argument("--workers", type=positive_int, default=2)
    parser.add_argument("--csv", type=Path, required=True, help="output CSV")
    args = parser.parse_args(argv)
    if bool(args.method) != bool(args.run):
        parser.error("--method and --run go together")
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return _main(args)
    except (OSError, ValueError) as err:  # a missing or foreign file: one line, nothing written
        log.error("%s", err)
        return 1


def _main(args: argparse.Namespace) -> int:
    early = ended_early(args.csvs)
    # a missing or foreign --run file: its error before any run, not from the first worker
    load_policy_runs([f"{args.method}={p}" for p in args.run if p != "shipped"])
    calls = [(*k, s) for k in early for s in (None, args.substeps)]
    if args.method:
        calls += [(args.method, p, task, args.seed + k, args.substeps) for p in args.run
                  for task in TASKS for k in range(args.trials)]
    log.info("%d runs ended early in %d files; %d runs to do", len(early), len(args.csvs),
             len(calls))
    rows = run_in_processes(run, calls, args.workers)
    args.csv.parent.mkdir(parents=True, exist_ok=True)
    with open(args.csv, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    for substeps in sorted({r["substeps"] for r in rows}):
        again = [r for r in rows[:2 * len(early)] if r["substeps"] == substeps]
        log.info("the %d early-ended runs at %d substeps: %d end early again", len(again),
                 substeps, sum(r["ended_early"] for r in again))
    whole = rows[2 * len(early):]
    if whole:
        log.info("%s on %d scenes at %d substeps: %d end early, %d completed", args.method,
                 len(whole), args.substeps, sum(r["ended_early"] for r in whole),
                 sum(r["completed"] for r in whole))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
