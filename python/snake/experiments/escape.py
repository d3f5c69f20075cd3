"""``snake experiment escape``: goal-oriented escaping task (paper Fig. snakeperformancecompare).

The robot starts bent to its left inside a pocket of cans (wall clearances
85..150 mm, exit on the left, the goal 540 mm beyond the exit on the right:
``ContactMazeEnv(task="escape")``). For each free-response input ``c`` in {0.2, 0.5}
and each method, ``trials`` episodes (seeds ``seed .. seed + trials - 1``, the same
pockets for every method) run until the head reaches the goal or the 120 s limit.
A failure (jammed 0.9 s, moving away 7.2 s) does not end a trial: the env keeps the
goal and the controller keeps trying, as the robot in the real experiment. ``--dr`` draws
Table II's randomization per trial (from the trial's seed, so every method meets the same
robot in the same pocket).

Outputs in ``--out``: ``escape_trials.csv`` (one row per trial; ``status`` is
``"not trained"`` for a method whose policy is missing; ``pocket_exit_time_s`` is when the
head left the pocket, nan if it never did), ``escape_summary.csv``
(per method and c) and ``escape_times.png`` (box plot of the finishing times).
"""

from __future__ import annotations

import argparse
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from snake.argtypes import finite_float, positive_int
from snake.control.controllers import METHODS
from snake.control.registry import policy_path
from snake.control.settings import policy_settings
from snake.experiments.config import settle
from snake.experiments.runner import (
    NOT_TRAINED,
    add_dr_argument,
    dr_env_kwargs,
    format_rows,
    load_method,
    make_task_env,
    method_label,
    run_traced_episode,
    save_figure,
    task_step_limit,
    write_csv,
)

log = logging.getLogger(__name__)

__all__ = ["SUMMARY_COLUMNS", "TRIAL_COLUMNS", "add_arguments", "main", "run_escape"]

TRIAL_COLUMNS = ("method", "c", "trial", "seed", "status", "success", "finish_time_s",
                 "sim_time_s", "n_failures", "min_distance_m", "final_distance_m",
                 "contact_fraction", "steps", "pocket_exit_time_s")
SUMMARY_COLUMNS = ("method", "c", "status", "trials", "successes", "success_rate",
                   "mean_finish_time_s", "median_finish_time_s", "mean_min_distance_m",
                   "pocket_exits", "mean_pocket_exit_time_s")


def run_escape(out: str | Path, seed: int | None = None, quick: bool = False,
               methods: Sequence[str] | None = None, c_values: Sequence[float] | None = None,
               trials: int | None = None, max_steps: int | None = None,
               dr: bool | None = None) -> dict:
    """Run the escaping experiment and write its CSVs and box plot.

    Parameters
    ----------
    out : str or pathlib.Path
        Output directory.
    seed, methods, c_values, trials, max_steps, dr : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/escape.yml``:
        trial ``k`` uses seed ``seed + k``; ``max_steps`` null is the task's 120 s; ``dr``
        turns Table II randomization on).
    quick : bool
        The config's ``quick`` values (1 trial of 150 control steps per method and c).

    Returns
    -------
    dict
        ``{"trials": [row, ...], "summary": [row, ...], "files": [path, ...]}``.
    """
    out = Path(out)
    settings = settle("escape", quick, {"seed": seed, "methods": methods, "c_values": c_values,
                                         "trials": trials, "max_steps": max_steps,
                                         "dr": dr}, out)
    seed, methods, c_values, trials = (settings[k] for k in
                                       ("seed", "methods", "c_values", "trials"))
    max_steps = settings["max_steps"] or task_step_limit("escape")
    extra = dr_env_kwargs(settings["dr"])
    rows, summary = [], []
    for method in methods:
        ctrl = load_method(method)
        for c in c_values:
            if ctrl is None:
                rows.append({"method": method, "c": c, "status": NOT_TRAINED})
                summary.append({"method": method, "c": c, "status": NOT_TRAINED, "trials": 0})
                continue
            env = make_task_env(ctrl, "escape", c=float(c), **extra)
            eps = []
            try:
                for k in range(trials):
                    ep = run_traced_episode(env, ctrl, seed + k, max_steps)
                    eps.append(ep)
                    log.info("escape %s c=%.1f trial %d/%d: %s at %.1f s (%d failures, "
                             "closest %.2f m)", method, c, k + 1, trials,
                             "success" if ep.success else "no success",
                             ep.finish_time if ep.success else ep.time, ep.n_failure,
                             ep.min_distance)
                    rows.append({"method": method, "c": c, "trial": k, "seed": ep.seed,
                                 "status": "diverged" if ep.diverged else "ok",
                                 "success": ep.success, "finish_time_s": ep.finish_time,
                                 "sim_time_s": ep.time, "n_failures": ep.n_failure,
                                 "min_distance_m": ep.min_distance,
                                 "final_distance_m": ep.final_distance,
                                 "contact_fraction": ep.contact_fraction, "steps": ep.steps,
                                 "pocket_exit_time_s": ep.pocket_exit_time})
            finally:
                env.close()
            times = [e.finish_time for e in eps if e.success]
            exits = [e.pocket_exit_time for e in eps if not math.isnan(e.pocket_exit_time)]
            summary.append({
                "method": method, "c": c, "status": "ok", "trials": len(eps),
                "successes": len(times), "success_rate": len(times) / len(eps),
                "mean_finish_time_s": float(np.mean(times)) if times else math.nan,
                "median_finish_time_s": float(np.median(times)) if times else math.nan,
                "mean_min_distance_m": float(np.mean([e.min_distance for e in eps])),
                "pocket_exits": len(exits),
                "mean_pocket_exit_time_s": float(np.mean(exits)) if exits else math.nan,
            })
    files = [write_csv(out / "escape_trials.csv", rows, TRIAL_COLUMNS),
             write_csv(out / "escape_summary.csv", summary, SUMMARY_COLUMNS),
             write_escape_figure(rows, methods, c_values,
                                 max_steps * policy_settings(policy_path("c1")).control_dt,
                                 out / "escape_times.png")]
    return {"trials": rows, "summary": summary, "files": files}


def write_escape_figure(rows: list[dict], methods, c_values, time_limit: float,
                        path: str | Path) -> Path:
    """Box plot of the finishing times per method, one panel per c.

    Parameters
    ----------
    rows : list of dict
        Trial rows of :func:`run_escape`.
    methods, c_values : sequence
    time_limit : float
        Trial length [s]; trials without success are drawn as red crosses there.
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    fig = Figure(figsize=(4.0 * len(c_values), 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(c_values), sharey=True))
    for ax, c in zip(axes, c_values, strict=True):
        for i, method in enumerate(methods):
            mine = [r for r in rows if r["method"] == method and r["c"] == c]
            if mine and mine[0]["status"] == NOT_TRAINED:
                ax.text(i, 0.5 * time_limit, NOT_TRAINED, rotation=90, ha="center",
                        va="center", fontsize=8, color="0.4")
                continue
            ok = [r["finish_time_s"] for r in mine if r["success"]]
            fail = [r for r in mine if not r["success"]]
            if ok:
                ax.boxplot([ok], positions=[i], widths=0.5, manage_ticks=False)
                ax.plot(np.full(len(ok), i), ok, ".", color="tab:blue", ms=5)
            if fail:
                ax.plot(np.full(len(fail), i), np.full(len(fail), time_limit), "x",
                        color="tab:red", ms=7)
            ax.text(i, 1.04 * time_limit, f"{len(ok)}/{len(mine)}", ha="center", fontsize=8)
        ax.set_xticks(range(len(methods)), [method_label(m) for m in methods], rotation=35,
                      ha="right", fontsize=8)
        ax.set_title(f"c = {c}", fontsize=10)
        ax.set_ylim(0, 1.1 * time_limit)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("finishing time [s] (x = not finished)")
    return save_figure(fig, path)


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment escape`` with its effective settings; returns the exit code."""
    res = run_escape(args.out, quick=args.quick, **settings)
    print(format_rows(res["summary"]))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment escape``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help="methods to run")
    p.add_argument("--c", nargs="+", type=finite_float, dest="c_values", metavar="C",
                   help="free-response inputs c of the CPG")
    p.add_argument("--trials", type=positive_int, help="trials per method and c")
    p.add_argument("--max-steps", type=positive_int, help="control steps per trial")
    add_dr_argument(p)
