"""``snake sweep``: seeds x methods x domain-randomization settings as Ray tasks.

Examples
--------
``snake sweep eval --method af-local mpf-local --seeds 0-4 --episodes 10 --out out/sweep``
``snake sweep eval --method c1+ --seeds 0-9 --episodes 20 --dr both``
``snake sweep train --method af-learning mpf-learning --seeds 0-2 --steps 200000 --episodes 20``
``snake sweep eval --method af-local --seeds 0-19 --address auto`` (on a running Ray cluster)

``eval``: one task per (method, seed, DR setting) evaluates ``--episodes`` trials with the
code of ``snake eval`` (:func:`snake.training.parallel.evaluate_jobs`); the trials of seed
``s`` are seeded ``s * episodes`` .. ``s * episodes + episodes - 1``, so the seeds are
disjoint blocks and the sweep over seeds A-B holds the same trials as ``snake eval --seed
A*N --episodes (B-A+1)*N``.

``train``: one task per (method, seed) trains the method's learned part with ``snake
train``'s recipe (``run_recipe``, seeded ``s``) into ``OUT/runs/<method>_s<s>``, then
evaluates its newest checkpoint on the same trials for every seed (seeded 0 ..
``episodes - 1``, paired across seeds) under each DR setting.

Ray runs locally by default (``--num-cpus`` CPUs); ``--address`` joins a running cluster
(``auto``, ``HOST:PORT`` or ``ray://HOST:10001``), whose nodes need snake installed and, for
``train``, ``OUT`` on a shared file system. Written: ``OUT/summary.csv`` (one row per task),
``OUT/summary.json`` (with every trial) and ``OUT/summary.png`` (success rate per method
and DR setting, one dot per seed). Needs the optional extra ``ray``: ``pip install ".[ray]"``
in the checkout (the error message names this installation's own command).
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
from pathlib import Path

from snake.argtypes import nonnegative_int, number, output_dir, positive_int
from snake.install_hint import missing_extra_message

log = logging.getLogger(__name__)

#: Learned part trained for each method of ``snake sweep train``: (recipe, CPG feedback).
TRAIN_RECIPES = {"c1": ("c1", "af"), "af-learning": ("r2", "af"),
                 "mpf-learning": ("r2", "mpf"), "c1+": ("c1+", "af")}
#: Methods of ``snake sweep eval`` (every controller).
EVAL_METHODS = ("c1", "af-local", "mpf-local", "af-learning", "mpf-learning", "c1+")
#: ``--dr`` choices -> the DR settings swept (False: nominal physics).
DR_SETTINGS = {"off": (False,), "on": (True,), "both": (False, True)}
#: Columns of ``summary.csv``.
CSV_FIELDS = ("kind", "method", "seed", "dr", "task", "episodes", "first_trial_seed",
              "success_rate", "mean_time_to_goal_s", "jammed", "backward", "diverged",
              "timeout", "num_timesteps", "checkpoint")


def seed_range(text: str) -> list[int]:
    """``"A-B"`` (inclusive) or ``"A"`` as a list of seeds, for ``--seeds``."""
    lo, sep, hi = text.partition("-")
    try:
        a, b = int(lo), int(hi) if sep else int(lo)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be A-B or A (integers), got {text!r}") from None
    if a < 0 or b < a or b - a >= 10_000:
        raise argparse.ArgumentTypeError(f"must be 0 <= A <= B < A + 10000, got {text!r}")
    return list(range(a, b + 1))


def env_kwargs(dr: bool, task: str = "maze", no_jam_rule: bool = False,
               level: int | None = None) -> dict:
    """``Controller.make_env`` arguments of one DR setting (those of ``snake eval``)."""
    from snake.commands.evaluate import eval_env_kwargs

    return eval_env_kwargs(argparse.Namespace(level=level, task=task, dr=dr,
                                              no_jam_rule=no_jam_rule))


def eval_task(method: str, seed: int, dr: bool, episodes: int, first_seed: int, task: str,
              max_steps: int | None, no_jam_rule: bool, level: int | None,
              controller_kwargs: dict | None = None) -> dict:
    """One evaluation task (a Ray task of the sweep, runnable anywhere): a summary row.

    Runs :func:`snake.training.parallel.evaluate_jobs` in this process, the evaluation of
    ``snake eval``.
    """
    import torch

    from snake.training.parallel import EvalJob, evaluate_jobs

    torch.set_num_threads(1)  # one task, one core: Ray schedules the parallelism
    job = EvalJob(method, episodes, first_seed, task, max_steps,
                  env_kwargs(dr, task, no_jam_rule, level), dict(controller_kwargs or {}))
    (res,) = evaluate_jobs([job], workers=1)
    return {"kind": "eval", "method": method, "seed": seed, "dr": dr, **res.summary(),
            "first_trial_seed": first_seed}


def train_task(method: str, seed: int, run_dir: str, steps: int | None, n_envs: int,
               vec_env: str, warm_start: str | None, eval_args: dict) -> list[dict]:
    """One training task: ``run_recipe`` of ``method``, then :func:`eval_task` of its newest
    checkpoint under each DR setting of ``eval_args["drs"]``. Returns the summary rows."""
    from snake.learning.train import find_latest_checkpoint
    from snake.training.train_tasks import run_recipe

    recipe, feedback = TRAIN_RECIPES[method]
    model = run_recipe(recipe, run_dir, total_timesteps=steps, seed=seed, n_envs=n_envs,
                       feedback=feedback, vec_env=vec_env, progress=False,
                       warm_start=warm_start)
    ckpt = find_latest_checkpoint(Path(run_dir) / "checkpoints")
    if ckpt is None:
        raise RuntimeError(f"{run_dir}: training wrote no checkpoint")
    rows = []
    for dr in eval_args["drs"]:
        row = eval_task(method, seed, dr, eval_args["episodes"], 0, eval_args["task"],
                        eval_args["max_steps"], eval_args["no_jam_rule"], eval_args["level"],
                        {"model_path": str(ckpt)})
        rows.append({**row, "kind": "train", "num_timesteps": int(model.num_timesteps),
                     "checkpoint": str(ckpt)})
    return rows


def run_sweep(kind: str, methods: list[str], seeds: list[int], drs: tuple[bool, ...],
              episodes: int, out: str | Path, *, task: str = "maze",
              max_steps: int | None = None, no_jam_rule: bool = False,
              level: int | None = None, steps: int | None = None, n_envs: int = 4,
              vec_env: str = "subproc", warm_start: str | None = None,
              address: str | None = None, num_cpus: int | None = None,
              progress: bool | None = None) -> list[dict]:
    """Run the sweep on Ray and write ``summary.csv``, ``summary.json``, ``summary.png``.

    Parameters
    ----------
    kind : {"eval", "train"}
    methods : list of str
    seeds : list of int
    drs : tuple of bool
        DR settings (False: nominal physics, True: Table II ranges).
    episodes : int
        Trials per task.
    out : str or Path
        Output directory (created).
    task, max_steps, no_jam_rule, level
        As ``snake eval``.
    steps, n_envs, vec_env, warm_start
        As ``snake train`` (``kind="train"``).
    address : str, optional
        Ray cluster to join (default: a local Ray started here and stopped at the end).
        An already initialized Ray (``ray.init`` by the caller) is used as it is.
    num_cpus : int, optional
        CPUs of the local Ray (default: all).
    progress : bool, optional
        Show the bar (None: when stderr is a terminal).

    Returns
    -------
    list of dict
        The summary rows (with the trials), in task order.
    """
    import ray

    from snake.progress import progress_bar

    valid = TRAIN_RECIPES if kind == "train" else EVAL_METHODS
    bad = [m for m in methods if m not in valid]
    if bad:
        raise ValueError(f"snake sweep {kind}: unknown method(s) {bad}; choose from "
                         f"{list(valid)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, num_cpus=None if address else num_cpus,
                 include_dashboard=False, logging_level=logging.WARNING,
                 log_to_driver=False)
    try:
        refs = _submit(ray, kind, methods, seeds, drs, episodes, out, task, max_steps,
                       no_jam_rule, level, steps, n_envs, vec_env, warm_start)
        done: dict = {}
        with progress_bar(len(refs), f"sweep {kind}", progress, unit="tasks") as bar:
            pending = list(refs)
            try:
                while pending:
                    ready, pending = ray.wait(pending, num_returns=1)
                    done[ready[0]] = ray.get(ready[0])
                    bar.advance()
            finally:
                for ref in pending:  # Ctrl-C or a failed task: stop the rest
                    ray.cancel(ref, force=True)
    finally:
        if started:
            ray.shutdown()
    rows = []
    for ref in refs:
        got = done[ref]
        rows.extend(got if isinstance(got, list) else [got])
    write_summary(rows, out)
    return rows


def _submit(ray, kind, methods, seeds, drs, episodes, out, task, max_steps, no_jam_rule,
            level, steps, n_envs, vec_env, warm_start) -> list:
    if kind == "eval":
        remote = ray.remote(num_cpus=1, max_retries=0)(eval_task)
        return [remote.remote(m, s, dr, episodes, s * episodes, task, max_steps, no_jam_rule,
                              level)
                for m in methods for s in seeds for dr in drs]
    # a training task holds the CPUs its env groups step on
    remote = ray.remote(num_cpus=n_envs if vec_env == "subproc" else 1,
                        max_retries=0)(train_task)
    eval_args = {"drs": drs, "episodes": episodes, "task": task, "max_steps": max_steps,
                 "no_jam_rule": no_jam_rule, "level": level}
    return [remote.remote(m, s, str((out / "runs" / f"{m}_s{s}").resolve()), steps, n_envs,
                          vec_env, warm_start, eval_args)
            for m in methods for s in seeds]


def write_summary(rows: list[dict], out: Path) -> None:
    """``summary.csv`` (:data:`CSV_FIELDS`), ``summary.json`` and ``summary.png``."""
    from snake.argtypes import json_text

    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in CSV_FIELDS})
    (out / "summary.json").write_text(json_text(rows))
    plot_summary(rows, out / "summary.png")


def plot_summary(rows: list[dict], png: Path) -> Path:
    """Success rate per method (x) and DR setting (colour): mean bar, one dot per seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    methods = list(dict.fromkeys(r["method"] for r in rows))
    drs = sorted({bool(r["dr"]) for r in rows})
    width = 0.8 / len(drs)
    fig, ax = plt.subplots(figsize=(max(4.0, 1.4 * len(methods) + 1.5), 3.6), dpi=110)
    for j, dr in enumerate(drs):
        x0 = np.arange(len(methods)) - 0.4 + width * (j + 0.5)
        means = []
        for i, m in enumerate(methods):
            rates = [100 * r["success_rate"] for r in rows if r["method"] == m
                     and bool(r["dr"]) == dr]
            means.append(float(np.mean(rates)) if rates else math.nan)
            ax.plot(np.full(len(rates), x0[i]), rates, "k.", ms=4, zorder=3)
        ax.bar(x0, means, width * 0.9, label="DR on" if dr else "nominal physics",
               color="tab:orange" if dr else "tab:blue", alpha=0.8)
    ax.set_xticks(np.arange(len(methods)), methods)
    ax.set_ylabel("success rate [%]")
    ax.set_ylim(0, 122)  # room for the legend above the 100 % line
    ax.set_yticks(range(0, 101, 20))
    seeds = sorted({r["seed"] for r in rows})
    ax.set_title(f"{rows[0]['kind']} sweep: {len(seeds)} seed(s), "
                 f"{rows[0]['episodes']} trials each")
    ax.legend(fontsize=8, loc="upper center", ncol=2, frameon=False)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
    return png


def run_from_args(args: argparse.Namespace) -> int:
    """Run the sweep and print the path of its summary."""
    from snake.training.evaluate import format_mean

    try:
        import ray  # noqa: F401
    except ImportError:
        raise ValueError(missing_extra_message("snake sweep", "Ray", "ray")) from None
    if args.level is not None and args.task != "free":
        raise ValueError("--level is an option of --task free")
    rows = run_sweep(args.kind, args.method, args.seeds, DR_SETTINGS[args.dr], args.episodes,
                     args.out, task=args.task, max_steps=args.max_steps,
                     no_jam_rule=args.no_jam_rule, level=args.level, steps=args.steps,
                     n_envs=args.n_envs, vec_env=args.vec_env, warm_start=args.warm_start,
                     address=args.address, num_cpus=args.num_cpus,
                     progress=False if args.no_progress else None)
    print(f"{'method':<14}{'seed':>5}{'DR':>5}{'trials':>8}{'success':>9}{'time [s]':>10}")
    for r in rows:
        print(f"{r['method']:<14}{r['seed']:>5d}{'on' if r['dr'] else 'off':>5}"
              f"{r['episodes']:>8d}{100 * r['success_rate']:>8.0f}%"
              f"{format_mean(r['mean_time_to_goal_s'], '.1f'):>10}")
    print(f"wrote {Path(args.out) / 'summary.csv'} and summary.png")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake sweep``."""
    p = subparsers.add_parser("sweep", help="seeds x methods x DR settings on Ray (train, eval)",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["train", "eval"])
    p.add_argument("--method", nargs="+", required=True, metavar="M",
                   help=f"methods (eval: {', '.join(EVAL_METHODS)}; train: "
                        f"{', '.join(TRAIN_RECIPES)})")
    p.add_argument("--seeds", type=seed_range, default=[0], metavar="A-B",
                   help="seeds, inclusive (default: 0)")
    p.add_argument("--episodes", type=number(1, 100_000, integer=True), default=10,
                   help="trials per task")
    p.add_argument("--dr", choices=list(DR_SETTINGS), default="off",
                   help="domain randomization of the trials: off, on or both settings")
    p.add_argument("--out", type=output_dir, default="out/sweep", help="output directory")
    p.add_argument("--task", choices=["maze", "free"], default="maze",
                   help="eval: the maze, or obstacle-free goal tracking (c1 only)")
    p.add_argument("--level", type=nonnegative_int, default=None,
                   help="curriculum level of the --task free trials")
    p.add_argument("--max-steps", type=positive_int, default=None,
                   help="step limit of one trial (default: the env's time limit)")
    p.add_argument("--no-jam-rule", action="store_true",
                   help="trials without the 900 ms jam rule (as snake eval)")
    p.add_argument("--steps", type=positive_int, default=None,
                   help="train: final env-step count (default: the recipe's)")
    p.add_argument("--n-envs", type=number(1, 256, integer=True), default=4,
                   help="train: parallel simulated robots of one run")
    p.add_argument("--vec-env", choices=["subproc", "dummy"], default="subproc",
                   help="train: vectorized env of one run")
    p.add_argument("--warm-start", choices=["steering", "reflex", "none"], default=None,
                   help="train: as snake train (default: the recipe's)")
    p.add_argument("--address", default=None,
                   help="Ray cluster to join: auto, HOST:PORT or ray://HOST:10001 "
                        "(default: a local Ray)")
    p.add_argument("--num-cpus", type=number(1, 4096, integer=True), default=None,
                   help="CPUs of the local Ray (default: all)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_from_args)
