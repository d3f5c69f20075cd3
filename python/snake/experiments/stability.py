"""``snake experiment stability``: does the simulation ever blow up? A scan over tasks and methods.

Every method runs ``trials`` seeded trials (seeds ``seed .. seed + trials - 1``) of every
task (``maze``: one goal of the random maze; ``escape``: the escape pocket at c = 0.5;
``square`` / ``triangle``: the waypoint figures in the dense can grid of
``snake experiment waypoints``), with nominal physics and with Table II randomization,
and records each trial's largest rigid-body speed, read after every control step. A trial
whose speed ever exceeds ``speed_limit`` (2 m/s, ten times the gait's) counts as a blow-up.

``seconds`` caps a trial's simulated time (null: the task's own limit, 120 s for escape and
waypoints); a maze trial also ends at its goal's outcome (reached, jammed, moving away), an
escape trial at its success. ``contact: rigid`` runs the model with PyBullet's rigid
contact instead of the compliant one (:class:`snake.sim.robot.RobotParams`), for a
before/after count in one command.

Outputs in ``--out``: ``stability_trials.csv`` (one row per trial), ``stability_summary.csv``
(blow-ups per task, physics and method) and ``config.yml``.
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from snake.analysis.stats import wilson_interval
from snake.argtypes import positive_float, positive_int
from snake.control.controllers import METHODS, load_controller
from snake.control.episodes import run_episode
from snake.experiments.config import settle, write_config
from snake.experiments.runner import (
    TASK_SECONDS,
    dr_env_kwargs,
    format_rows,
    make_task_env,
    write_csv,
)
from snake.experiments.waypoints import DenseWaypointEnv
from snake.progress import progress_bar
from snake.sim.randomization import PhysicsParams
from snake.sim.robot import CONTACT_MODELS, robot_with_contact
from snake.training.parallel import run_in_processes, worker_env

log = logging.getLogger(__name__)

__all__ = ["PHYSICS", "SUMMARY_COLUMNS", "TASKS", "TRIAL_COLUMNS", "add_arguments", "main",
           "run_stability", "stability_trial", "summarize"]

#: Tasks of the scan.
TASKS = ("maze", "escape", "square", "triangle")
#: Physics settings: nominal constants, or a Table II draw per trial.
PHYSICS = ("nominal", "dr")
TRIAL_COLUMNS = ("task", "physics", "method", "seed", "max_body_speed_mps", "blew_up",
                 "max_joint_rate_rad_s", "outcome", "sim_time_s", "steps")
SUMMARY_COLUMNS = ("task", "physics", "method", "trials", "blow_ups", "blow_up_rate",
                   "wilson_high", "max_body_speed_mps", "median_max_body_speed_mps")
_STOP = {"maze": "goal", "escape": "success", "square": "end", "triangle": "end"}
#: A task's own time limit [s]: the maze env's 3000 steps of the paper's 20 ms, and
#: :data:`snake.experiments.runner.TASK_SECONDS` for the others.
_LIMIT_S = {"maze": 60.0, **TASK_SECONDS}
#: Free-response input c of the escape trials (the paper's larger one).
ESCAPE_C = 0.5


def stability_trial(method: str, task: str, physics: str, contact: str, seed: int,
                    seconds: float | None, speed_limit: float) -> dict:
    """One trial of the scan: a row of :data:`TRIAL_COLUMNS`.

    The controller and env of each (method, task, physics, contact) are built once per
    process and kept (:func:`snake.training.parallel.worker_env`); every trial resets both
    from its seed.
    """
    def build() -> tuple:
        ctrl = load_controller(method)
        extra = {**dr_env_kwargs(physics == "dr"),
                 "physics": PhysicsParams(robot=robot_with_contact(contact))}
        if task == "escape":
            extra["c"] = ESCAPE_C
        env_cls = DenseWaypointEnv if task in ("square", "triangle") else None
        return ctrl, make_task_env(ctrl, task, env_cls=env_cls, **extra)

    ctrl, env = worker_env(("stability", method, task, physics, contact), build)
    dt = env.config.sim.control_dt
    limit = _LIMIT_S[task] if seconds is None else min(seconds, _LIMIT_S[task])
    top = rate = 0.0

    def on_step(_info: dict, _reward: float) -> None:
        nonlocal top, rate
        vel = env.sim.robot.state.vel
        speed = float(np.sqrt((vel * vel).sum(axis=1)).max())
        top = max(top, speed if math.isfinite(speed) else math.inf)
        # PyBullet clamps joint rates at 100 rad/s: a diverging chain sits there
        rate = max(rate, float(np.abs(env.sim.robot.joint_rates).max()))

    res = run_episode(env, ctrl, seed, round(limit / dt), until=_STOP[task], on_step=on_step)
    return {"task": task, "physics": physics, "method": method, "seed": seed,
            "max_body_speed_mps": round(top, 4), "blew_up": top > speed_limit,
            "max_joint_rate_rad_s": round(rate, 2),
            "outcome": res.outcome, "sim_time_s": round(res.time, 3), "steps": res.steps}


def summarize(rows: Sequence[dict]) -> list[dict]:
    """Blow-ups per (task, physics, method), in the rows' order of first appearance."""
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault((row["task"], row["physics"], row["method"]), []).append(row)
    out = []
    for (task, physics, method), group in cells.items():
        n, k = len(group), sum(r["blew_up"] for r in group)
        speeds = np.array([r["max_body_speed_mps"] for r in group], float)
        out.append({"task": task, "physics": physics, "method": method, "trials": n,
                    "blow_ups": k, "blow_up_rate": k / n,
                    "wilson_high": wilson_interval(k, n)[1],
                    "max_body_speed_mps": float(speeds.max()),
                    "median_max_body_speed_mps": float(np.median(speeds))})
    return out


def _read_partial(path: Path, calls: list[tuple]) -> list[dict]:
    """The rows of a stopped scan's ``stability_trials.partial.csv``, checked strictly."""
    wanted = {(c[0], c[1], c[2], c[4]) for c in calls}
    rows = []
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        if tuple(next(reader, ())) != TRIAL_COLUMNS:
            raise ValueError(f"{path}: not a stability scan's trials (header)")
        for line, values in enumerate(reader, start=2):
            if len(values) != len(TRIAL_COLUMNS):
                if line > 2 and not any(values):
                    continue
                raise ValueError(f"{path}:{line}: expected {len(TRIAL_COLUMNS)} fields")
            r = dict(zip(TRIAL_COLUMNS, values, strict=True))
            try:
                row = {"task": r["task"], "physics": r["physics"], "method": r["method"],
                       "seed": int(r["seed"]),
                       "max_body_speed_mps": float(r["max_body_speed_mps"]),
                       "blew_up": {"True": True, "False": False}[r["blew_up"]],
                       "max_joint_rate_rad_s": float(r["max_joint_rate_rad_s"]),
                       "outcome": r["outcome"], "sim_time_s": float(r["sim_time_s"]),
                       "steps": int(r["steps"])}
            except (KeyError, ValueError):
                raise ValueError(f"{path}:{line}: not a trial row") from None
            if (row["method"], row["task"], row["physics"], row["seed"]) not in wanted:
                raise ValueError(f"{path}:{line}: a trial this scan's settings do not run")
            rows.append(row)
    return rows


def run_stability(out: str | Path, seed: int | None = None, quick: bool = False,
                  methods: Sequence[str] | None = None, tasks: Sequence[str] | None = None,
                  physics: Sequence[str] | None = None, trials: int | None = None,
                  seconds: float | None = None, speed_limit: float | None = None,
                  contact: str | None = None, workers: int | None = None,
                  resume: bool = False) -> dict:
    """Run the scan and write its CSVs.

    Parameters
    ----------
    out : str or pathlib.Path
        Output directory.
    seed, methods, tasks, physics, trials, seconds, speed_limit, contact, workers : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/stability.yml``).
    quick : bool
        The config's ``quick`` values (a smoke test: one short trial per cell).
    resume : bool
        Go on with the stopped scan in ``out`` (its ``stability_trials.partial.csv``): the
        settings must be its ``config.yml``'s; the trials it has are not run again.

    Returns
    -------
    dict
        ``{"trials": [row, ...], "summary": [row, ...], "blow_ups": int}``.
    """
    given = {"seed": seed, "methods": methods, "tasks": tasks, "physics": physics,
             "trials": trials, "seconds": seconds, "speed_limit": speed_limit,
             "contact": contact, "workers": workers}
    settings = settle("stability", quick, given)
    out = Path(out)
    partial = out / "stability_trials.partial.csv"
    # seed-major order: a scan stopped early has covered every cell alike
    calls = [(m, t, p, settings["contact"], settings["seed"] + k, settings["seconds"],
              float(settings["speed_limit"]))
             for k in range(settings["trials"]) for t in settings["tasks"]
             for p in settings["physics"] for m in settings["methods"]]
    done_rows: list[dict] = []
    if resume:
        if not partial.exists():
            raise ValueError(f"nothing to resume: no {partial}")
        stored = yaml.safe_load((out / "config.yml").read_text())
        if not isinstance(stored, dict) or stored.get("stability") != settings:
            raise ValueError(f"the settings differ from the stopped scan's {out / 'config.yml'}")
        done_rows = _read_partial(partial, calls)
        have = {(r["method"], r["task"], r["physics"], r["seed"]) for r in done_rows}
        calls = [c for c in calls if (c[0], c[1], c[2], c[4]) not in have]
        log.info("resuming: %d trials done, %d to run", len(done_rows), len(calls))
    for method in settings["methods"]:
        load_controller(method)  # a missing policy: one error before anything is written
    if not resume:
        write_config(out, "stability", settings, quick)
    # rows as they finish, so that a stopped scan keeps what it measured
    with partial.open("a" if resume else "w", newline="") as fh, \
            progress_bar(len(calls), "stability", unit="trials") as bar:
        writer = csv.DictWriter(fh, TRIAL_COLUMNS)
        if not resume:
            writer.writeheader()

        def done(_i: int, row: dict) -> None:
            writer.writerow(row)
            fh.flush()
            bar.advance(1)

        if settings["workers"] > 1:
            rows = run_in_processes(stability_trial, calls, settings["workers"], done)
        else:
            rows = []
            for i, call in enumerate(calls):
                rows.append(stability_trial(*call))
                done(i, rows[-1])
    rows = done_rows + rows
    rows.sort(key=lambda r: (settings["tasks"].index(r["task"]),
                             settings["physics"].index(r["physics"]),
                             settings["methods"].index(r["method"]), r["seed"]))
    summary = summarize(rows)
    write_csv(out / "stability_trials.csv", rows, TRIAL_COLUMNS)
    write_csv(out / "stability_summary.csv", summary, SUMMARY_COLUMNS)
    blow_ups = sum(r["blew_up"] for r in rows)
    print(format_rows([{k: s[k] for k in ("task", "physics", "method", "trials", "blow_ups",
                                          "max_body_speed_mps")} for s in summary]))
    print(f"{blow_ups} of {len(rows)} trials exceeded {settings['speed_limit']:g} m/s "
          f"({settings['contact']} contact)")
    partial.unlink()
    return {"trials": rows, "summary": summary, "blow_ups": blow_ups}


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment stability`` with its effective settings; returns the exit code."""
    run_stability(args.out, quick=args.quick, resume=args.resume, **settings)
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment stability``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help=f"methods to run: {', '.join(METHODS)}")
    p.add_argument("--tasks", nargs="+", choices=TASKS, metavar="TASK",
                   help=f"tasks: {', '.join(TASKS)}")
    p.add_argument("--physics", nargs="+", choices=PHYSICS, metavar="PHYSICS",
                   help="nominal and/or dr (a Table II draw per trial)")
    p.add_argument("--trials", type=positive_int, help="trials per task, physics and method")
    p.add_argument("--seconds", type=positive_float,
                   help="cap on a trial's simulated time [s]")
    p.add_argument("--speed-limit", type=positive_float,
                   help="a body faster than this [m/s] is a blow-up")
    p.add_argument("--contact", choices=CONTACT_MODELS, help="robot-can contact model")
    p.add_argument("--workers", type=positive_int, help="parallel worker processes")
    p.add_argument("--resume", action="store_true",
                   help="go on with the stopped scan in --out (same settings)")
