"""``snake experiment training``: training scores of the five methods (paper Fig. compare_result).

The learned methods' curves are the episode returns (``rollout/ep_rew_mean``, SB3's
mean over the last 100 episodes) that the training driver
(:func:`snake.learning.train.train`) writes to ``<run_dir>/logs/run_*/progress.csv``:
AF-learning and MPF-learning (R2 with a frozen C1) and C1+. As in the paper, AF-local
and MPF-local are not trained; their *evaluation* scores (episode return of the same
maze episodes) are drawn as horizontal bands.

Run directories: ``--run METHOD=DIR`` (repeat for several seeds) or, by default, every
directory ``<runs-root>/<stem>`` or ``<runs-root>/<stem>_seed<k>`` with the policy stems
``r2_af``, ``r2_mpf``, ``c1plus``; ``--runs-root`` defaults to ``runs``, where ``snake train``
puts its runs without ``--run-dir``. A method without a
run is reported as "not trained" (row in the summary, label in the figure).

``--quick`` does not read existing runs: it trains each learned method for real with
the same driver and envs for 128 steps (2 seeds, 64-step episodes, 64-step
rollouts, 1 epoch; C1+ without its warm start from C1) into ``<out>/runs`` and plots those, and
evaluates AF-/MPF-local on 64-step episodes. It checks the pipeline, not the result.

Beside the return, the figure plots the **validation success** against env steps (mean and
band of +- one std over the seeds' runs) from each run's ``evaluations.csv`` (``snake train
--eval-every``, :mod:`snake.training.validation`): training is judged by held-out success.
The summary also reports, from each run's ``goals.csv`` (:mod:`snake.training.goal_stats`),
the **correlation of goal return with success** over all of the run's training goals (the
policies of all its checkpoints), the share of training steps with contact and with R2's
action reaching the robot.

Outputs in ``--out``: ``training_curves.csv`` (method, run, steps, score),
``training_success.csv`` (method, run, steps, success_rate, wilson_low, wilson_high),
``training_summary.csv`` and ``training_scores.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import logging
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from gymnasium.wrappers import TimeLimit
from matplotlib.figure import Figure

from snake.argtypes import positive_int
from snake.control.episodes import run_episode
from snake.control.registry import policy_path
from snake.envs import ENV_SPECS
from snake.envs.contact_maze import ContactMazeEnv
from snake.experiments.config import settle
from snake.experiments.runner import (
    NOT_TRAINED,
    load_method,
    make_task_env,
    method_label,
    save_figure,
    write_csv,
)
from snake.learning.ppoc import PPOC
from snake.learning.train import TrainConfig, train
from snake.training.goal_stats import read_goals, return_success_correlation
from snake.training.ship import read_progress
from snake.training.train_tasks import RECIPES, make_maze_agent_env, make_r2_env
from snake.training.validation import read_evaluations

log = logging.getLogger(__name__)

__all__ = [
    "CURVE_COLUMNS",
    "SUCCESS_COLUMNS",
    "SUMMARY_COLUMNS",
    "add_arguments",
    "find_runs",
    "goal_statistics",
    "main",
    "read_curve",
    "read_success",
    "run_training",
]

LEARNED = ("af-learning", "mpf-learning", "c1+")
LOCAL = ("af-local", "mpf-local")
#: Run directory stem of each learned method (the shipped policy names).
RUN_STEMS = {"af-learning": "r2_af", "mpf-learning": "r2_mpf", "c1+": "c1plus"}
CURVE_COLUMNS = ("method", "run", "steps", "score")
SUCCESS_COLUMNS = ("method", "run", "steps", "success_rate", "wilson_low", "wilson_high")
SUMMARY_COLUMNS = ("method", "kind", "status", "n_runs", "final_steps", "initial_score_mean",
                   "final_score_mean", "final_score_std", "best_score_mean",
                   "final_success_mean", "final_success_std", "best_success_mean",
                   "training_goals", "return_success_corr", "contact_share", "action_share",
                   "runs")
_COLOURS = {"af-learning": "tab:blue", "mpf-learning": "tab:red", "c1+": "tab:purple",
            "af-local": "tab:cyan", "mpf-local": "tab:orange"}
QUICK_EPISODE = 64


def find_runs(runs_root: str | Path, explicit: list[str] | None = None) -> dict[str, list[Path]]:
    """Run directories per learned method.

    Parameters
    ----------
    runs_root : str or pathlib.Path
        Searched for ``<stem>`` and ``<stem>_seed<k>`` directories with progress logs.
    explicit : list of str, optional
        ``"METHOD=DIR"`` entries; if any is given for a method, the search is skipped
        for it.

    Returns
    -------
    dict
        ``method -> [run_dir, ...]`` (possibly empty lists).
    """
    runs: dict[str, list[Path]] = {m: [] for m in LEARNED}
    for item in explicit or []:
        method, sep, path = item.partition("=")
        if not sep or method not in runs:
            raise ValueError(f"--run takes METHOD=DIR with METHOD in {LEARNED}, got {item!r}")
        runs[method].append(Path(path))
    root = Path(runs_root)
    for method, stem in RUN_STEMS.items():
        if runs[method] or not root.is_dir():
            continue
        pattern = re.compile(rf"^{re.escape(stem)}(_seed\d+)?$")
        runs[method] = sorted(d for d in root.iterdir()
                              if d.is_dir() and pattern.match(d.name)
                              and any(d.glob("logs/run_*/progress.csv")))
    return runs


def read_curve(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(env steps, episode return)`` of one run, in step order (rows without a return
    are skipped)."""
    rows = [r for r in read_progress(run_dir) if "rollout/ep_rew_mean" in r]
    steps = np.array([r["time/total_timesteps"] for r in rows], float)
    score = np.array([r["rollout/ep_rew_mean"] for r in rows], float)
    return steps, score


def read_success(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(env steps, validation success rate)`` of one run (empty without evaluations)."""
    rows = read_evaluations(run_dir)
    return (np.array([r["timesteps"] for r in rows], float),
            np.array([r["success_rate"] for r in rows], float))


def goal_statistics(run_dirs: Sequence[str | Path]) -> dict[str, float]:
    """Training goals of runs pooled: count, return-success correlation, contact shares.

    The count and the correlation are over the goals that ended (success or failure), not
    those cut by the episode's step limit; the shares are over all training steps.
    """
    goals = [g for d in run_dirs for g in read_goals(d)]
    if not goals:
        return {}
    steps = sum(g["steps"] for g in goals)
    ended = [g for g in goals if g["outcome"] != "truncated"]  # not cut by the step limit
    return {"training_goals": len(ended),
            "return_success_corr": round(return_success_correlation(
                [g["return"] for g in ended], [g["success"] for g in ended]), 4),
            "contact_share": round(sum(g["contact_steps"] for g in goals) / steps, 4),
            "action_share": round(sum(g["action_steps"] for g in goals) / steps, 4)}


def _quick_env(method: str, c1_path: str, episode_steps: int):
    """Short-episode version of ``method``'s training env (module level: picklable)."""
    if method == "c1+":
        env = make_maze_agent_env("none", "none")
    else:
        env = make_r2_env(c1_path, "af" if method == "af-learning" else "mpf")
    return TimeLimit(env, episode_steps)


def quick_train(method: str, run_dir: Path, seed: int, steps: int = 128) -> Path:
    """Train ``method`` for ``steps`` env steps with the real driver (tiny rollouts).

    Parameters
    ----------
    method : {"af-learning", "mpf-learning", "c1+"}
    run_dir : pathlib.Path
    seed : int
    steps : int
        Env steps (a multiple of the 64-step rollout).

    Returns
    -------
    pathlib.Path
        ``run_dir``.
    """
    recipe = "c1+" if method == "c1+" else "r2"
    kwargs = {**RECIPES[recipe]["ppoc"], "n_steps": 64, "batch_size": 64, "n_epochs": 1}
    env_fn = functools.partial(_quick_env, method, str(policy_path("c1")), QUICK_EPISODE)
    train(TrainConfig(PPOC, "MlpPolicy", kwargs), env_fn, steps, n_envs=1, seed=seed,
          log_dir=run_dir, checkpoint_every=10 * steps, resume=False, vec_env="dummy",
          progress=False, keep_checkpoints=1)
    return run_dir


def training_task_kwargs(run_dirs: Sequence[str | Path]) -> dict:
    """Env arguments of the runs' training task (its reward and episodes) from ``recipe.json``.

    Runs of the task reward with one-goal episodes (``reward: task``, ``episode: goal``) give
    ``reward`` and ``one_goal``; the paper's recipe gives ``{}``. The local methods' scores
    are measured in that task, so that they share the learned curves' units.
    """
    kinds = set()
    for d in run_dirs:
        path = Path(d) / "recipe.json"
        record = json.loads(path.read_text()) if path.is_file() else {}
        kinds.add((record.get("reward") or "paper", record.get("episode") or "paper",
                   record.get("gamma_shaping"), record.get("goal_timeout")))
    if len(kinds) > 1:
        log.warning("training: the runs were trained on different tasks %s; the local "
                    "methods are scored on the first", sorted(kinds, key=str))
    if not kinds:
        return {}
    reward, episode, gamma, timeout = sorted(kinds, key=str)[0]
    kwargs: dict = {}
    if reward == "task":
        kwargs["reward"] = dataclasses.replace(ContactMazeEnv.default_config().reward,
                                               kind="task", gamma=float(gamma or 0.99))
    if episode == "goal":
        kwargs["one_goal"] = True
        if timeout:
            kwargs["goal_timeout"] = float(timeout)
    return kwargs


def evaluate_scores(method: str, seed: int, episodes: int, max_steps: int,
                    env_kwargs: dict | None = None) -> list[float] | None:
    """Episode returns of ``method`` in the training maze (``None`` if not trained).

    Parameters
    ----------
    method : str
    seed : int
        Episode ``k`` is seeded ``seed + k``.
    episodes : int
    max_steps : int
        Episode length (control steps).
    env_kwargs : dict, optional
        The training task's env arguments (:func:`training_task_kwargs`).

    Returns
    -------
    list of float or None
    """
    ctrl = load_method(method)
    if ctrl is None:
        return None
    env = make_task_env(ctrl, "maze", **(env_kwargs or {}))
    scores = []
    try:
        for k in range(episodes):
            ep = run_episode(env, ctrl, seed + k, max_steps, until="end")
            scores.append(ep.total_reward)
            log.info("training: %s evaluation episode %d/%d return %.2f (%d goals, %d "
                     "failures)", method, k + 1, episodes, ep.total_reward, ep.n_success,
                     ep.n_failure)
    finally:
        env.close()
    return scores


def _aggregate(curves: list[tuple[np.ndarray, np.ndarray]]):
    """Mean and std over runs on a common step grid (up to the shortest run)."""
    end = min(s[-1] for s, _ in curves)
    start = max(s[0] for s, _ in curves)
    grid = np.unique(np.concatenate([s[(s >= start) & (s <= end)] for s, _ in curves]))
    vals = np.stack([np.interp(grid, s, v) for s, v in curves])
    return grid, vals.mean(axis=0), vals.std(axis=0)


def run_training(out: str | Path, seed: int | None = None, quick: bool = False,
                 runs_root: str | Path | None = None, runs: Sequence[str] | None = None,
                 eval_episodes: int | None = None) -> dict:
    """Collect the training curves and local evaluation scores; write CSVs and the figure.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, runs_root, runs, eval_episodes : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/
        training.yml``): ``seed`` of the evaluation episodes (and of the quick trainings:
        ``seed``, ``seed + 1``); ``runs`` ``"METHOD=DIR"`` entries instead of the run
        directories found under ``runs_root``; ``eval_episodes`` of the local methods.
    quick : bool
        Train tiny runs instead of reading existing ones (see the module docstring).

    Returns
    -------
    dict
        ``{"curves": [...], "summary": [...], "files": [...]}``.
    """
    settings = settle("training", quick, {"seed": seed, "runs_root": runs_root, "runs": runs,
                                           "eval_episodes": eval_episodes}, out)
    seed, episodes = settings["seed"], settings["eval_episodes"]
    out = Path(out)
    if quick:
        runs = {}
        for method in LEARNED:
            runs[method] = []
            for s in (seed, seed + 1):
                d = out / "runs" / f"{RUN_STEMS[method]}_seed{s}"
                log.info("training: quick %s run, seed %d -> %s", method, s, d)
                runs[method].append(quick_train(method, d, s))
    else:
        runs = find_runs(settings["runs_root"], settings["runs"])
    # the training envs' episodes: the registered maze's step limit
    ep_steps = QUICK_EPISODE if quick else ENV_SPECS["snake/ContactMaze-v0"][1]
    curve_rows, success_rows, summary, plotted, success_plotted = [], [], [], {}, {}
    for method in LEARNED:
        curves, successes = [], []
        for d in runs[method]:
            s_steps, rate = read_success(d)
            if s_steps.size:
                successes.append((s_steps, rate))
                success_rows += [{"method": method, "run": d.name, **{
                    k: r[k] for k in ("success_rate", "wilson_low", "wilson_high")},
                    "steps": int(r["timesteps"])} for r in read_evaluations(d)]
            steps, score = read_curve(d)
            if steps.size == 0:
                log.warning("training: %s run %s has no episode returns yet", method, d)
                continue
            curves.append((steps, score))
            curve_rows += [{"method": method, "run": d.name, "steps": int(s), "score": v}
                           for s, v in zip(steps, score, strict=True)]
        if not curves:
            log.warning("training: no run of %s found (%s)", method, NOT_TRAINED)
            summary.append({"method": method, "kind": "training", "status": NOT_TRAINED,
                            "n_runs": 0})
            continue
        grid, mean, std = _aggregate(curves)
        plotted[method] = (grid, mean, std)
        validated = {}
        if successes:
            s_grid, s_mean, s_std = _aggregate(successes)
            success_plotted[method] = (s_grid, s_mean, s_std, len(successes))
            validated = {"final_success_mean": float(s_mean[-1]),
                         "final_success_std": float(s_std[-1]),
                         "best_success_mean": float(s_mean.max())}
        summary.append({"method": method, "kind": "training", "status": "ok",
                        "n_runs": len(curves), "final_steps": int(grid[-1]),
                        "initial_score_mean": float(np.mean([v[0] for _, v in curves])),
                        "final_score_mean": float(mean[-1]), "final_score_std": float(std[-1]),
                        "best_score_mean": float(mean.max()), **validated,
                        **goal_statistics(runs[method]),
                        "runs": " ".join(d.name for d in runs[method])})
        log.info("training: %s %d runs, final score %.2f +- %.2f at %d steps", method,
                 len(curves), mean[-1], std[-1], grid[-1])
    task_kwargs = training_task_kwargs([d for m in LEARNED for d in runs[m]])
    for method in LOCAL:
        scores = evaluate_scores(method, seed, episodes, ep_steps, task_kwargs)
        if scores is None:
            summary.append({"method": method, "kind": "evaluation", "status": NOT_TRAINED,
                            "n_runs": 0})
            continue
        plotted[method] = (None, float(np.mean(scores)), float(np.std(scores)))
        summary.append({"method": method, "kind": "evaluation", "status": "ok",
                        "n_runs": len(scores), "final_steps": ep_steps,
                        "initial_score_mean": float(np.mean(scores)),
                        "final_score_mean": float(np.mean(scores)),
                        "final_score_std": float(np.std(scores)),
                        "best_score_mean": float(np.max(scores)),
                        "runs": f"{len(scores)} episodes of {ep_steps} steps"})
    files = [write_csv(out / "training_curves.csv", curve_rows, CURVE_COLUMNS),
             write_csv(out / "training_success.csv", success_rows, SUCCESS_COLUMNS),
             write_csv(out / "training_summary.csv", summary, SUMMARY_COLUMNS),
             write_training_figure(plotted, summary, out / "training_scores.png", quick,
                                   success_plotted)]
    return {"curves": curve_rows, "success": success_rows, "summary": summary, "files": files}


def write_training_figure(plotted: dict, summary: list[dict], path: str | Path,
                          quick: bool = False, success: dict | None = None) -> Path:
    """Score curves (mean +- std over runs) and local evaluation bands; validation success.

    Parameters
    ----------
    plotted : dict
        ``method -> (steps | None, mean, std)``; ``None`` steps = an evaluation score.
    summary : list of dict
        Summary rows (for the "not trained" labels and run counts).
    path : str or pathlib.Path
    quick : bool
        Marks the title as a pipeline check.
    success : dict, optional
        ``method -> (steps, mean, std, n_runs)`` of the validation success: a second panel.

    Returns
    -------
    pathlib.Path
    """
    fig = Figure(figsize=(13.0 if success else 7.5, 4.2), layout="constrained")
    if success:
        ax, ax_s = fig.subplots(1, 2)
        _success_panel(ax_s, success)
    else:
        ax = fig.subplots()
    x_end = max([g[-1] for g, _, _ in plotted.values() if g is not None], default=1.0)
    n_runs = {r["method"]: r.get("n_runs", 0) for r in summary}
    for method, (grid, mean, std) in plotted.items():
        colour = _COLOURS.get(method, "k")
        if grid is None:
            ax.axhline(mean, color=colour, ls="--",
                       label=f"{method_label(method)} (evaluation, {n_runs[method]} ep.)")
            ax.axhspan(mean - std, mean + std, color=colour, alpha=0.12, lw=0)
        else:
            ax.plot(grid, mean, color=colour,
                    label=f"{method_label(method)} ({n_runs[method]} seed"
                          f"{'s' if n_runs[method] != 1 else ''})")
            ax.fill_between(grid, mean - std, mean + std, color=colour, alpha=0.2, lw=0)
    missing = [method_label(r["method"]) for r in summary if r["status"] == NOT_TRAINED]
    if missing:
        ax.text(0.01, 0.02, f"{NOT_TRAINED}: " + ", ".join(missing), transform=ax.transAxes,
                fontsize=8, color="0.3")
    ax.set_xlim(0, x_end)
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    ax.set_title("training scores" + (" (--quick pipeline check, not a result)" if quick
                                      else ""), fontsize=10)
    ax.grid(alpha=0.3)
    if plotted:
        ax.legend(fontsize=8)
    return save_figure(fig, path)


def _success_panel(ax, success: dict) -> None:
    """Validation success against env steps, mean +- std over the runs of each method."""
    for method, (grid, mean, std, n) in success.items():
        colour = _COLOURS.get(method, "k")
        ax.plot(grid, 100 * mean, "o-", ms=3, color=colour,
                label=f"{method_label(method)} ({n} seed{'s' if n != 1 else ''})")
        ax.fill_between(grid, 100 * (mean - std), 100 * (mean + std), color=colour, alpha=0.2,
                        lw=0)
    ax.set_ylim(0, 100)
    ax.set_xlabel("env steps")
    ax.set_ylabel("validation goals reached [%]")
    ax.set_title("held-out success (deterministic, validation seeds)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment training`` with its effective settings; returns the exit code."""
    res = run_training(args.out, quick=args.quick, **settings)
    for row in res["summary"]:
        log.info("training summary %s", {k: v for k, v in row.items()
                                         if not (isinstance(v, float) and math.isnan(v))})
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment training``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--runs-root", type=Path,
                   help="where to look for <stem>[_seed<k>] run dirs (snake train puts them "
                        "under runs)")
    p.add_argument("--run", action="append", dest="runs", metavar="METHOD=DIR",
                   help="run dir of a learned method (repeat for more seeds)")
    p.add_argument("--eval-episodes", type=positive_int,
                   help="evaluation episodes of AF-/MPF-local")
