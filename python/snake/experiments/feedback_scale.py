"""``snake experiment feedback-scale``: the feedback scale chosen in closed loop.

The CPG receives ``feedback_gain * p`` (:class:`snake.control.settings.ControllerSettings`),
with p in [0, 1] from the local reflex or R2's decoder. This experiment runs the local
reflex in both feedback forms (AF-local, MPF-local) at each gain of ``gains``, C1 driving
the tonic inputs, on the validation goals (seeds from
:data:`snake.training.validation.VALIDATION_SEED`; disjoint from training and from the seeds
of docs/results) at each obstacle level of ``levels``, and C1 alone (p = 0) on the same
goals.

**The rule**, fixed before the scan: the chosen gain is the one whose AF-local and MPF-local
trials, pooled over forms and levels, reach the most goals; a tie goes to the smaller gain
(the smaller bend). R2 then acts on that scale: with the independent mapping it can still
choose any p in [0, 1] of it, zero included.

Outputs in ``--out``: ``feedback_scale_trials.csv`` (gain, form, level, seed, outcome,
time_s), ``feedback_scale_summary.csv`` (per gain and form, pooled and per level: success
with its Wilson 95 % interval, failures, mean time to goal, the gain over C1 alone),
``chosen.json`` (the chosen gain and the pooled rates it was chosen on; the summary's form
``oracle`` is :func:`oracle_trials` at that gain) and
``feedback_scale.png``.
"""

from __future__ import annotations

import argparse
import json
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from snake.argtypes import positive_float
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

__all__ = [
    "FORMS",
    "SUMMARY_COLUMNS",
    "TRIAL_COLUMNS",
    "add_arguments",
    "choose_gain",
    "main",
    "oracle_trials",
    "run_feedback_scale",
    "summarize",
]

#: Feedback forms scanned (the local reflex in each); "none" is C1 alone (gain irrelevant).
FORMS = ("af", "mpf")
ALL_LEVELS = "all"
ORACLE = "oracle"
TRIAL_COLUMNS = ("gain", "form", "level", "seed", "outcome", "time_s")
SUMMARY_COLUMNS = ("gain", "form", "level", "goals", "successes", "success_rate", "wilson_low",
                   "wilson_high", "gain_over_c1", "mean_time_to_goal_s", "jammed", "backward",
                   "timeout", "diverged")


def _job(form: str, gain: float, level: int, goals: int, seed: int, max_steps: int | None,
         extra: dict, c1: str | None) -> EvalJob:
    env_kwargs = {**obstacle_level_kwargs(level), **extra}
    if form != "none":
        env_kwargs["feedback_gain"] = float(gain)
    method = "c1" if form == "none" else f"{form}-local"
    return EvalJob(method, goals, seed, "maze", max_steps, env_kwargs,
                   {"model_path": c1} if c1 else {})


def _summary_row(gain, form, level, trials: list[dict], base_successes: int) -> dict:
    row = {"gain": gain, "form": form, "level": level, **goal_trial_summary(trials),
           "gain_over_c1": round((sum(t["outcome"] == "success" for t in trials)
                                  - base_successes) / len(trials), 4)}
    return {c: row[c] for c in SUMMARY_COLUMNS}


def summarize(rows: list[dict]) -> list[dict]:
    """Per (gain, form): a row per level and one pooled over levels (``level == "all"``).

    C1 alone appears as form ``"none"`` with gain ``""``; ``gain_over_c1`` compares with it
    on the same goals.
    """
    levels = sorted({r["level"] for r in rows})
    base = {lv: [r for r in rows if r["form"] == "none" and r["level"] == lv] for lv in levels}
    base_k = {lv: sum(t["outcome"] == "success" for t in ts) for lv, ts in base.items()}
    out = []
    keys = sorted({(r["gain"], r["form"]) for r in rows if r["form"] != "none"})
    for gain, form in [("", "none"), *keys]:
        mine = [r for r in rows if r["form"] == form and (form == "none" or r["gain"] == gain)]
        for lv in levels:
            out.append(_summary_row(gain, form, lv, [r for r in mine if r["level"] == lv],
                                    base_k[lv]))
        out.append(_summary_row(gain, form, ALL_LEVELS, mine, sum(base_k.values())))
    return out


def oracle_trials(rows: list[dict], gain: float) -> list[dict]:
    """Per goal the best of C1 alone, AF-local and MPF-local at ``gain`` (form ``"oracle"``).

    A goal counts as reached when any of the three reached it, in the fastest one's time: the
    success a regulator choosing per goal among no feedback and the two reflexes could reach,
    the headroom over C1 alone.
    """
    per_goal: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["form"] == "none" or (r["form"] in FORMS and float(r["gain"]) == float(gain)):
            per_goal.setdefault((r["level"], r["seed"]), []).append(r)
    out = []
    for (level, seed), trials in sorted(per_goal.items()):
        out.append({**best_trial(trials), "gain": gain, "form": ORACLE, "level": level,
                    "seed": seed})
    return out


def choose_gain(summary: list[dict]) -> dict:
    """The gain whose reflex trials (both forms, all levels) reach the most goals.

    Returns
    -------
    dict
        ``gain`` (the smaller one on a tie) and ``pooled``: gain -> pooled success rate.
    """
    pooled: dict[float, list[int]] = {}
    for s in summary:
        if s["form"] in FORMS and s["level"] == ALL_LEVELS:
            k_n = pooled.setdefault(float(s["gain"]), [0, 0])
            k_n[0] += s["successes"]
            k_n[1] += s["goals"]
    if not pooled:
        raise ValueError("no reflex trials to choose a gain from")
    rates = {g: k / n for g, (k, n) in pooled.items()}
    best = max(sorted(rates), key=lambda g: rates[g])  # max keeps the first (smallest) of ties
    return {"gain": best, "pooled": {str(g): round(r, 4) for g, r in sorted(rates.items())}}


def feedback_scale_title(goals: int, levels: Sequence[int], dr: bool) -> str:
    """The figure's title: goals, levels, physics."""
    return (f"feedback scale: {goals} validation goals x obstacle levels "
            f"{', '.join(str(lv) for lv in levels)}, "
            + ("Table II randomization" if dr else "nominal physics"))


def _figure(summary: list[dict], title: str, chosen: float) -> Figure:
    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.subplots()
    pooled = [s for s in summary if s["level"] == ALL_LEVELS]
    c1 = next(s for s in pooled if s["form"] == "none")
    ax.axhspan(100 * c1["wilson_low"], 100 * c1["wilson_high"], color="0.85",
               label=f"C1 alone {100 * c1['success_rate']:.0f} %")
    for form, colour in zip(FORMS, ("tab:blue", "tab:red"), strict=True):
        rows = sorted((s for s in pooled if s["form"] == form), key=lambda s: s["gain"])
        g = np.array([s["gain"] for s in rows], float)
        rate = np.array([s["success_rate"] for s in rows]) * 100
        err = np.array([[s["success_rate"] - s["wilson_low"], s["wilson_high"] - s["success_rate"]]
                        for s in rows]).T * 100
        ax.errorbar(g, rate, yerr=err, marker="o", capsize=3, color=colour,
                    label=f"{form.upper()}-local")
    oracle = [s for s in pooled if s["form"] == ORACLE]
    if oracle:
        ax.plot([chosen], [100 * oracle[0]["success_rate"]], "g*", ms=12,
                label=f"oracle (best of C1 alone, AF, MPF per goal) "
                      f"{100 * oracle[0]['success_rate']:.0f} %")
    ax.axvline(chosen, color="k", ls="--", lw=1, label=f"chosen gain {chosen:g}")
    ax.set_xscale("log")
    ax.set_xlabel("feedback gain (CPG receives gain * p)")
    ax.set_ylabel("validation goals reached [%]")
    ax.set_ylim(0, 100)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    return fig


def run_feedback_scale(out: str | Path, seed: int | None = None, quick: bool = False,
                       goals: int | None = None, levels: Sequence[int] | None = None,
                       gains: Sequence[float] | None = None, c1: str | None = None,
                       dr: bool | None = None, workers: int | None = None,
                       max_steps: int | None = None) -> dict:
    """Scan the feedback gain of the local reflex in closed loop; return the choice.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, goals, levels, gains, c1, dr, workers, max_steps : optional
        Settings; ``None`` takes the shipped value
        (``snake/configs/experiments/feedback_scale.yml``).
    quick : bool
        The config's ``quick`` values (a pipeline check).

    Returns
    -------
    dict
        :func:`choose_gain`'s result.
    """
    settings = settle("feedback-scale", quick,
                      {"seed": seed, "goals": goals, "levels": levels, "gains": gains, "c1": c1,
                       "dr": dr, "workers": workers, "max_steps": max_steps})
    seed, goals = settings["seed"], settings["goals"]
    check_obstacle_levels(settings["levels"])
    if not settings["gains"] or any(not g > 0 for g in settings["gains"]):
        raise ValueError(f"gains must be positive numbers, got {settings['gains']}")
    write_config(out, "feedback-scale", settings, quick)
    extra = dr_env_kwargs(settings["dr"])
    keys = [("", "none", lv) for lv in settings["levels"]]
    keys += [(float(g), form, lv) for g in settings["gains"] for form in FORMS
             for lv in settings["levels"]]
    jobs = [_job(form, g or 0.0, lv, goals, seed, settings["max_steps"], extra, settings["c1"])
            for g, form, lv in keys]
    with progress_bar(len(jobs) * goals, "feedback-scale", unit="goals") as bar:
        results = evaluate_jobs(jobs, settings["workers"],
                                on_trial=lambda _m, _t: bar.advance(1))
    rows = [{"gain": g, "form": form, "level": lv, "seed": t.seed, "outcome": t.outcome,
             "time_s": round(t.time, 3)}
            for (g, form, lv), result in zip(keys, results, strict=True) for t in result.trials]
    chosen = choose_gain(summarize(rows))
    summary = summarize(rows + oracle_trials(rows, chosen["gain"]))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "feedback_scale_trials.csv", rows, TRIAL_COLUMNS)
    write_csv(out / "feedback_scale_summary.csv", summary, SUMMARY_COLUMNS)
    (out / "chosen.json").write_text(json.dumps(chosen, indent=2) + "\n")
    title = feedback_scale_title(goals, settings["levels"], settings["dr"])
    save_figure(_figure(summary, title, chosen["gain"]), out / "feedback_scale.png")
    for s in summary:
        if s["level"] == ALL_LEVELS:
            log.info("gain %-4s %-4s %5.1f %% [%4.1f, %4.1f] of %d goals", s["gain"], s["form"],
                     100 * s["success_rate"], 100 * s["wilson_low"], 100 * s["wilson_high"],
                     s["goals"])
    print(f"chosen feedback gain: {chosen['gain']:g} (pooled reflex success per gain: "
          f"{chosen['pooled']})")
    return chosen


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment feedback-scale`` with its effective settings; returns the exit code."""
    run_feedback_scale(args.out, quick=args.quick, **settings)
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment feedback-scale``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    add_validation_goal_arguments(p)
    p.add_argument("--gains", type=positive_float, nargs="+", metavar="GAIN",
                   help="feedback gains to scan")
