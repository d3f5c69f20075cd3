"""``snake experiment maze``: maze success of every method, with intervals (paper Sec. VI).

Each method runs ``--goals`` trials on the training maze (``snake eval``'s trials: one
goal per trial, the paper's 900 ms jam rule and 7.2 s moving-away rule, seeds
``seed .. seed + goals - 1``, the same layouts for every method). A learned method can be
given several policies (``--run METHOD=POLICY``, repeated: e.g. one checkpoint per
training seed); each policy runs the same goals, and the summary reports the pooled
success rate with its Wilson 95 % interval and the mean and standard deviation over the
policies. Without ``--run`` a method uses its shipped policy; the policy of AF-local and
MPF-local is their C1 (the reflex has no weights).

Outputs in ``--out``: ``maze_trials.csv`` (method, policy, seed, outcome, time),
``maze_summary.csv`` and ``maze_success.png``.
"""

from __future__ import annotations

import argparse
import logging
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from snake.argtypes import positive_int
from snake.control.controllers import METHODS
from snake.experiments.config import settle, write_config
from snake.experiments.runner import (
    add_dr_argument,
    add_policy_run_argument,
    dr_env_kwargs,
    format_rows,
    goal_trial_summary,
    load_policy_runs,
    method_label,
    save_figure,
    write_csv,
)
from snake.progress import progress_bar
from snake.training.parallel import EvalJob, evaluate_jobs

log = logging.getLogger(__name__)

__all__ = ["SUMMARY_COLUMNS", "TRIAL_COLUMNS", "add_arguments", "main", "run_maze"]

TRIAL_COLUMNS = ("method", "policy", "seed", "outcome", "time_s")
SUMMARY_COLUMNS = ("method", "policies", "goals", "successes", "success_rate", "wilson_low",
                   "wilson_high", "policy_mean", "policy_std", "mean_time_to_goal_s",
                   "jammed", "backward", "timeout", "diverged")


def summarize(rows: list[dict]) -> list[dict]:
    """Per method: pooled success with its Wilson interval, mean / std over the policies."""
    by_method: dict[str, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        by_method[r["method"]][r["policy"]].append(r)
    out = []
    for method in (m for m in METHODS if m in by_method):
        policies = by_method[method]
        trials = [t for ts in policies.values() for t in ts]
        rates = [np.mean([t["outcome"] == "success" for t in ts]) for ts in policies.values()]
        row = {"method": method, "policies": len(policies), **goal_trial_summary(trials),
               "policy_mean": round(float(np.mean(rates)), 4),
               "policy_std": round(float(np.std(rates)), 4) if len(rates) > 1 else ""}
        out.append({c: row[c] for c in SUMMARY_COLUMNS})
    return out


def _figure(summary: list[dict], title: str) -> Figure:
    fig = Figure(figsize=(7, 3.6))
    ax = fig.subplots()
    x = np.arange(len(summary))
    rate = np.array([s["success_rate"] for s in summary]) * 100
    err = np.array([[s["success_rate"] - s["wilson_low"], s["wilson_high"] - s["success_rate"]]
                    for s in summary]).T * 100
    ax.bar(x, rate, yerr=err, capsize=4, color="tab:blue", alpha=0.8)
    for i, s in enumerate(summary):
        if s["policies"] > 1:
            ax.errorbar(i + 0.25, s["policy_mean"] * 100, yerr=s["policy_std"] * 100, fmt="o",
                        color="k", capsize=3, label="mean ± std over policies" if i == 0 or
                        all(t["policies"] == 1 for t in summary[:i]) else None)
    ax.set_xticks(x, [method_label(s["method"]) for s in summary], rotation=20)
    ax.set_ylabel("goals reached [%]")
    ax.set_ylim(0, 100)
    ax.set_title(title)
    if any(s["policies"] > 1 for s in summary):
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def run_maze(out: str | Path, seed: int | None = None, quick: bool = False,
             methods: Sequence[str] | None = None, goals: int | None = None,
             runs: Sequence[str] | None = None, dr: bool | None = None,
             workers: int | None = None, max_steps: int | None = None) -> list[dict]:
    """Run the maze comparison and write its CSVs and figure.

    Parameters
    ----------
    out : str or pathlib.Path
        Output directory.
    seed, methods, goals, dr, workers, max_steps : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/maze.yml``):
        goal ``k`` uses seed ``seed + k``; ``goals`` per policy; ``dr`` turns Table II
        randomization on; ``workers`` processes run the (method, policy) jobs;
        ``max_steps`` null is the task's limit.
    quick : bool
        The config's ``quick`` values (3 goals of at most 150 steps per policy).
    runs : sequence of str, optional
        ``"METHOD=POLICY"`` files to evaluate instead of a method's shipped policy
        (repeat a method for several policies).

    Returns
    -------
    list of dict
        The summary rows.
    """
    settings = settle("maze", quick, {"seed": seed, "methods": methods, "goals": goals,
                                       "runs": runs, "dr": dr, "workers": workers,
                                       "max_steps": max_steps})
    seed, goals = settings["seed"], settings["goals"]
    policies = load_policy_runs(settings["runs"])
    write_config(out, "maze", settings, quick)  # only once the policies load
    env_kwargs = dr_env_kwargs(settings["dr"])
    pairs = [(m, p) for m in settings["methods"] for p in (policies.get(m) or [None])]
    jobs = [EvalJob(m, goals, seed, "maze", settings["max_steps"], env_kwargs,
                    {"model_path": p} if p else {}) for m, p in pairs]
    with progress_bar(len(jobs) * goals, "maze", unit="goals") as bar:
        results = evaluate_jobs(jobs, settings["workers"],
                                on_trial=lambda _m, _t: bar.advance(1),
                                controllers=[policies[m][p] if p else None
                                             for m, p in pairs])
    rows: list[dict] = []
    for (method, policy), result in zip(pairs, results, strict=True):
        log.info("%s (%s): %d / %d goals", method, policy or "shipped",
                 result.count("success"), result.n)
        rows.extend({"method": method, "policy": policy or "shipped", "seed": t.seed,
                     "outcome": t.outcome, "time_s": round(t.time, 3)} for t in result.trials)
    order = {m: i for i, m in enumerate(METHODS)}
    rows.sort(key=lambda r: (order[r["method"]], r["policy"], r["seed"]))
    summary = summarize(rows)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "maze_trials.csv", rows, TRIAL_COLUMNS)
    write_csv(out / "maze_summary.csv", summary, SUMMARY_COLUMNS)
    title = f"maze, {goals} goals per policy, seeds {seed}-{seed + goals - 1}" + (
        ", Table II randomization" if settings["dr"] else ", nominal physics")
    save_figure(_figure(summary, title), out / "maze_success.png")
    for s in summary:
        log.info("%-13s %5.1f %% [%4.1f, %4.1f] of %d goals (%d policies)", s["method"],
                 100 * s["success_rate"], 100 * s["wilson_low"], 100 * s["wilson_high"],
                 s["goals"], s["policies"])
    return summary


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment maze`` with its effective settings; returns the exit code."""
    summary = run_maze(args.out, quick=args.quick, **settings)
    print(format_rows([{k: s[k] for k in ("method", "policies", "goals", "successes",
                                          "success_rate", "wilson_low", "wilson_high",
                                          "mean_time_to_goal_s")} for s in summary]))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment maze``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help=f"methods to run: {', '.join(METHODS)}")
    p.add_argument("--goals", type=positive_int, help="goals per policy")
    add_policy_run_argument(p)
    add_dr_argument(p)
    p.add_argument("--workers", type=positive_int, help="parallel worker processes")
    p.add_argument("--max-steps", type=positive_int, help="control steps per goal")
