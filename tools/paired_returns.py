"""Did training change the return? Two checkpoints of a run on the same training episodes.

SB3's ``rollout/ep_rew_mean`` compares different episodes (goals, mazes and draws differ
between windows), and the maze's returns are heavy-tailed: a robot that circles a goal
it cannot reach collects ~0 for the rest of the 100 s episode. This tool removes the
episode sampling from the comparison: each checkpoint runs the run's training env
(``recipe.json``: R2 with its frozen C1 and feedback form, or C1+; its failure rule) on
episodes seeded ``seed .. seed + episodes - 1``, and the policy's own draws are seeded by
the episode seed too. Per mode (stochastic = as in training, deterministic = as
evaluated) it prints both means and the paired difference ``end - start``: mean with a
95 % bootstrap interval, median, and how many episodes got worse.

Usage::

    python tools/paired_returns.py RUN_DIR [--start CKPT] [--end CKPT] [--episodes 100]
        [--seed 200] [--modes sto det] [--max-steps N] [--workers 2] [--csv FILE]
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
from pathlib import Path

import numpy as np

log = logging.getLogger("paired_returns")

#: Per-episode CSV columns.
COLUMNS = ("role", "checkpoint", "mode", "seed", "return", "goals", "failures")


#: Tasks whose training env this tool builds.
TASKS = ("r2", "c1+")


def make_training_env(recipe: dict):
    """The training env of a run's ``recipe.json`` (a task of :data:`TASKS`), with its
    failure rule (runs recorded before the rule was a recipe key resampled)."""
    from snake.control.registry import policy_path
    from snake.training.train_tasks import make_maze_agent_env, make_r2_env

    failure = recipe.get("failure") or "resample"
    if recipe["task"] == "c1+":
        return make_maze_agent_env(failure=failure)
    c1 = str(recipe["c1_path"])
    if c1.startswith("snake/policies/"):  # recorded package-relative
        c1 = str(policy_path(Path(c1).stem))
    return make_r2_env(c1, recipe["feedback"], failure=failure)


def episode_returns(job: tuple[dict, str, Path, str, list[int], int | None]) -> list[dict]:
    """Training episodes of one checkpoint in one mode (a worker's job)."""
    from snake.control.option_policy import BatchedOptionPolicy

    recipe, role, checkpoint, mode, seeds, max_steps = job
    env = make_training_env(recipe)
    policy = BatchedOptionPolicy(checkpoint, 1, deterministic=mode == "det")
    rows = []
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=seed)
            policy.reset(seed=seed)
            total, info, done, steps = 0.0, {}, False, 0
            while not done and steps != max_steps:
                action, option, _ = policy(obs[None])
                step = np.r_[action[0], option[0]].astype(np.float32)
                obs, reward, terminated, truncated, info = env.step(step)
                total += float(reward)
                done = terminated or truncated
                steps += 1
            rows.append({"role": role, "checkpoint": checkpoint.name, "mode": mode, "seed": seed,
                         "return": total, "goals": int(info.get("n_success", -1)),
                         "failures": int(info.get("n_failure", -1))})
            log.info("%s %s episode %d: return %.1f", checkpoint.name, mode, seed, total)
    finally:
        env.close()
    return rows


def paired_summary(start: np.ndarray, end: np.ndarray, resamples: int = 10000) -> dict:
    """Means, and the paired difference ``end - start`` with a 95 % bootstrap interval.

    Parameters
    ----------
    start, end : numpy.ndarray, shape (n,)
        Returns of the same episodes under the two checkpoints.
    resamples : int
        Bootstrap resamples of the episodes (seeded: the interval repeats).
    """
    diff = np.asarray(end, float) - np.asarray(start, float)
    rng = np.random.default_rng(0)
    means = diff[rng.integers(0, diff.size, (resamples, diff.size))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return {"episodes": diff.size, "start_mean": float(np.mean(start)),
            "end_mean": float(np.mean(end)), "diff_mean": float(diff.mean()),
            "diff_low": float(low), "diff_high": float(high),
            "diff_median": float(np.median(diff)), "worse": int((diff < 0).sum())}


def main(argv: list[str] | None = None) -> dict:
    from snake.argtypes import output_file, positive_int
    from snake.control.option_policy import BatchedOptionPolicy
    from snake.envs.base import FAILURE_RULES
    from snake.learning.train import list_checkpoints

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a snake train run directory")
    parser.add_argument("--start", help="checkpoint file name in <run_dir>/checkpoints "
                                        "(default: the oldest, the warm start)")
    parser.add_argument("--end", help="checkpoint file name (default: the newest)")
    parser.add_argument("--episodes", type=positive_int, default=100)
    parser.add_argument("--seed", type=int, default=200, help="seed of the first episode")
    parser.add_argument("--modes", nargs="+", choices=("sto", "det"), default=["sto", "det"])
    parser.add_argument("--max-steps", type=positive_int,
                        help="cut episodes at this many steps (default: the env's limit)")
    parser.add_argument("--workers", type=positive_int, default=2, help="processes")
    parser.add_argument("--csv", type=output_file, help="per-episode returns")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    found = [p for _, p in list_checkpoints(args.run_dir / "checkpoints")]
    if not (args.run_dir / "recipe.json").is_file() or not found:
        parser.error(f"{args.run_dir}: not a run directory with checkpoints")
    try:
        recipe = json.loads((args.run_dir / "recipe.json").read_text())
    except ValueError as err:
        parser.error(f"{args.run_dir}/recipe.json: not JSON ({err})")
    task = recipe.get("task") if isinstance(recipe, dict) else None
    if task not in TASKS:
        parser.error(f"{args.run_dir}: task {task!r}; this tool compares {' and '.join(TASKS)} "
                     "runs")
    # what make_training_env reads, checked before the workers start
    missing = [key for key in ("c1_path", "feedback") if task == "r2" and key not in recipe]
    if missing:
        parser.error(f"{args.run_dir}/recipe.json: no {', '.join(missing)}")
    if recipe.get("failure") not in (None, *FAILURE_RULES):  # None: recorded before the key
        parser.error(f"{args.run_dir}/recipe.json: failure {recipe['failure']!r}, expected "
                     "'resample' or 'terminate'")
    by_name = {path.name: path for path in found}
    for name in (args.start, args.end):
        if name is not None and name not in by_name:
            parser.error(f"{name!r} is not a checkpoint of {args.run_dir / 'checkpoints'} "
                         f"(it has {found[0].name} .. {found[-1].name})")
    checkpoints = [by_name[name] if name else default
                   for name, default in ((args.start, found[0]), (args.end, found[-1]))]
    for path in checkpoints:  # a worker's failure would end in a pool traceback
        try:
            BatchedOptionPolicy(path, 1)
        except ValueError as err:
            parser.error(f"{path}: cannot load ({err})")
    seeds = list(range(args.seed, args.seed + args.episodes))
    chunks = [c.tolist() for c in np.array_split(seeds, args.workers) if c.size]
    jobs = [(recipe, role, ck, mode, chunk, args.max_steps) for mode in args.modes
            for role, ck in zip(("start", "end"), checkpoints, strict=True) for chunk in chunks]
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        rows = [row for part in pool.map(episode_returns, jobs) for row in part]
    if args.csv:
        with open(args.csv, "w") as f:
            f.write(",".join(COLUMNS) + "\n")
            f.writelines(",".join(str(r[c]) for c in COLUMNS) + "\n" for r in rows)
    result = {}
    for mode in args.modes:
        start, end = (np.array([r["return"] for r in rows
                                if r["mode"] == mode and r["role"] == role])
                      for role in ("start", "end"))
        result[mode] = s = paired_summary(start, end)
        print(f"{mode}: {s['episodes']} episodes, {checkpoints[0].name} {s['start_mean']:.0f}"
              f" -> {checkpoints[1].name} {s['end_mean']:.0f}; paired end - start: mean "
              f"{s['diff_mean']:+.0f} [{s['diff_low']:+.0f}, {s['diff_high']:+.0f}], median "
              f"{s['diff_median']:+.0f}, worse in {s['worse']}/{s['episodes']}")
    return result


if __name__ == "__main__":
    main()
