"""``snake experiment headroom``: what a feedback regulator could gain, measured before training.

On the validation goals (seeds from :data:`snake.training.validation.VALIDATION_SEED`, the
goals ``snake train --eval-every`` validates on; disjoint from training and from the seeds
of docs/results), C1 drives the tonic inputs and a fixed feedback behaviour sets p
(``ContactMazeEnv(feedback_owner="local", feedback_rule=...)``, AF form, the feedback gain
of C1's settings):

* ``none`` -- p = 0: C1 alone (method ``c1``);
* ``reflex`` -- :func:`snake.local_reflex` (AF-local);
* ``mirrored`` -- the reflex with p_e and p_f swapped (bending towards the touch);
* ``hold`` -- the reflex's p of each link latched when its touch begins, held until it ends.

The **oracle** picks per goal the best of these behaviours (reached by any of them; its
time the fastest): the success an R2 choosing among them per goal could reach. The gap
between the oracle and C1 alone is what R2 can learn at that obstacle level; a gap near 0
means no feedback rule of this set helps. Each obstacle level of
:data:`snake.envs.curriculum.OBSTACLE_CURRICULUM` (``levels``) is measured on the same
seeds: level 0 is the paper's maze, the last one the escape gaps with escape pockets.

Outputs in ``--out``: ``headroom_trials.csv`` (level, behaviour, seed, outcome, time_s),
``headroom_summary.csv`` (per level and behaviour, the oracle included: success with its
Wilson 95 % interval, failures, mean time to goal; ``gain_over_c1`` and the goals only it /
only C1 reached) and ``headroom.png``.
"""

from __future__ import annotations

import argparse
import logging
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from snake.analysis.stats import mcnemar_exact
from snake.envs.contact_maze import FEEDBACK_RULES
from snake.envs.curriculum import OBSTACLE_CURRICULUM
from snake.experiments.config import settle, write_config
from snake.experiments.runner import (
    add_validation_goal_arguments,
    best_trial,
    check_obstacle_levels,
    dr_env_kwargs,
    goal_trial_summary,
    save_figure,
    write_csv,
)
from snake.progress import progress_bar
from snake.training.parallel import EvalJob, evaluate_jobs
from snake.training.train_tasks import obstacle_level_kwargs

log = logging.getLogger(__name__)

__all__ = ["BEHAVIOURS", "SUMMARY_COLUMNS", "TRIAL_COLUMNS", "add_arguments", "main",
           "run_headroom", "summarize"]

#: The fixed feedback behaviours the oracle picks from (``none`` = C1 alone).
BEHAVIOURS = ("none", *FEEDBACK_RULES)
ORACLE = "oracle"
TRIAL_COLUMNS = ("level", "behaviour", "seed", "outcome", "time_s")
SUMMARY_COLUMNS = ("level", "gap_mm", "pocket_share", "behaviour", "goals", "successes",
                   "success_rate", "wilson_low", "wilson_high", "gain_over_c1", "only_this",
                   "only_c1", "mcnemar_p", "mean_time_to_goal_s", "jammed", "backward",
                   "timeout", "diverged")


def _job(behaviour: str, level: int, goals: int, seed: int, max_steps: int | None,
         extra: dict, c1: str | None) -> EvalJob:
    env_kwargs = {**obstacle_level_kwargs(level), **extra}
    if behaviour != "none":
        env_kwargs["feedback_rule"] = behaviour
    return EvalJob("c1" if behaviour == "none" else "af-local", goals, seed, "maze", max_steps,
                   env_kwargs, {"model_path": c1} if c1 else {})


def _oracle(trials: dict[str, list[dict]]) -> list[dict]:
    """Per goal the best behaviour's trial: reached by any, the fastest of those."""
    out = []
    for per_goal in zip(*(trials[b] for b in BEHAVIOURS if b in trials), strict=True):
        out.append({**best_trial(per_goal), "behaviour": ORACLE})
    return out


def summarize(rows: list[dict]) -> list[dict]:
    """Summary rows per level: each behaviour, then the oracle, against C1 alone (``none``)."""
    by_level: dict[int, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        by_level[r["level"]][r["behaviour"]].append(r)
    out = []
    for level in sorted(by_level):
        trials = {b: sorted(ts, key=lambda t: t["seed"]) for b, ts in by_level[level].items()}
        trials[ORACLE] = _oracle(trials)
        base = [t["outcome"] == "success" for t in trials["none"]]
        spec = OBSTACLE_CURRICULUM[level]
        for behaviour in (*BEHAVIOURS, ORACLE):
            if behaviour not in trials:
                continue
            ts = trials[behaviour]
            ok = [t["outcome"] == "success" for t in ts]
            only_this = sum(a and not b for a, b in zip(ok, base, strict=True))
            only_c1 = sum(b and not a for a, b in zip(ok, base, strict=True))
            row = {"level": level,
                   "gap_mm": f"{1000 * spec.gap[0]:.0f}-{1000 * spec.gap[1]:.0f}",
                   "pocket_share": spec.pocket_share, "behaviour": behaviour,
                   **goal_trial_summary(ts),
                   "gain_over_c1": round((sum(ok) - sum(base)) / len(ts), 4),
                   "only_this": only_this, "only_c1": only_c1,
                   "mcnemar_p": round(mcnemar_exact(only_this, only_c1), 4)}
            out.append({c: row[c] for c in SUMMARY_COLUMNS})
    return out


def _figure(summary: list[dict], title: str) -> Figure:
    fig = Figure(figsize=(7.5, 3.8), layout="constrained")
    ax = fig.subplots()
    levels = sorted({s["level"] for s in summary})
    names = [*BEHAVIOURS, ORACLE]
    width = 0.8 / len(names)
    colours = {"none": "0.5", "reflex": "tab:cyan", "mirrored": "tab:orange",
               "hold": "tab:purple", ORACLE: "tab:green"}
    for j, name in enumerate(names):
        rows = {s["level"]: s for s in summary if s["behaviour"] == name}
        x = np.array([i + (j - (len(names) - 1) / 2) * width for i, lv in enumerate(levels)
                      if lv in rows])
        if not x.size:
            continue
        r = [rows[lv] for lv in levels if lv in rows]
        rate = np.array([s["success_rate"] for s in r]) * 100
        err = np.array([[s["success_rate"] - s["wilson_low"], s["wilson_high"] - s["success_rate"]]
                        for s in r]).T * 100
        label = "C1 alone" if name == "none" else name
        ax.bar(x, rate, width, yerr=err, capsize=2, color=colours[name], label=label)
    ax.set_xticks(range(len(levels)),
                  [f"level {lv}\n{next(s['gap_mm'] for s in summary if s['level'] == lv)} mm"
                   + (f", {OBSTACLE_CURRICULUM[lv].pocket_share:.0%} pockets"
                      if OBSTACLE_CURRICULUM[lv].pocket_share else "") for lv in levels],
                  fontsize=8)
    ax.set_ylabel("goals reached [%]")
    ax.set_ylim(0, 100)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=5, loc="lower center")
    return fig


def run_headroom(out: str | Path, seed: int | None = None, quick: bool = False,
                 goals: int | None = None, levels: Sequence[int] | None = None,
                 c1: str | None = None, dr: bool | None = None, workers: int | None = None,
                 max_steps: int | None = None) -> list[dict]:
    """Measure C1 alone, the fixed feedback behaviours and their oracle per obstacle level.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, goals, levels, c1, dr, workers, max_steps : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/headroom.yml``):
        goal ``k`` uses seed ``seed + k`` (the validation goals); ``levels`` of the obstacle
        curriculum; ``c1`` a C1 policy file (null: the shipped C1); ``workers`` processes;
        ``max_steps`` null is the maze task's limit.
    quick : bool
        The config's ``quick`` values (a pipeline check).

    Returns
    -------
    list of dict
        The summary rows.
    """
    settings = settle("headroom", quick, {"seed": seed, "goals": goals, "levels": levels,
                                           "c1": c1, "dr": dr, "workers": workers,
                                           "max_steps": max_steps})
    seed, goals = settings["seed"], settings["goals"]
    check_obstacle_levels(settings["levels"])
    write_config(out, "headroom", settings, quick)
    extra = dr_env_kwargs(settings["dr"])
    pairs = [(lv, b) for lv in settings["levels"] for b in BEHAVIOURS]
    jobs = [_job(b, lv, goals, seed, settings["max_steps"], extra, settings["c1"])
            for lv, b in pairs]
    with progress_bar(len(jobs) * goals, "headroom", unit="goals") as bar:
        results = evaluate_jobs(jobs, settings["workers"],
                                on_trial=lambda _m, _t: bar.advance(1))
    rows = [{"level": lv, "behaviour": b, "seed": t.seed, "outcome": t.outcome,
             "time_s": round(t.time, 3)}
            for (lv, b), result in zip(pairs, results, strict=True) for t in result.trials]
    summary = summarize(rows)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "headroom_trials.csv", rows, TRIAL_COLUMNS)
    write_csv(out / "headroom_summary.csv", summary, SUMMARY_COLUMNS)
    title = (f"headroom: {goals} validation goals per level, seeds {seed}-{seed + goals - 1}"
             + (", Table II randomization" if settings["dr"] else ", nominal physics"))
    save_figure(_figure(summary, title), out / "headroom.png")
    for s in summary:
        log.info("level %d %-8s %5.1f %% [%4.1f, %4.1f] of %d goals, gain over C1 %+.1f "
                 "points", s["level"], s["behaviour"], 100 * s["success_rate"],
                 100 * s["wilson_low"], 100 * s["wilson_high"], s["goals"],
                 100 * s["gain_over_c1"])
    return summary


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment headroom`` with its effective settings; returns the exit code."""
    run_headroom(args.out, quick=args.quick, **settings)
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment headroom``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    add_validation_goal_arguments(p)
