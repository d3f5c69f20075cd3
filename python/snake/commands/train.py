"""``snake train``: train or resume C1, R2 (AF-/MPF-learning) or C1+.

Examples
--------
``snake train c1 --seed 0`` (the behaviour clone C1, into ``runs/c1``; add ``--steps N``
to fine-tune it with PPOC, ``--warm-start none`` for PPOC from scratch)
``snake train r2 --feedback af`` (R2 cloned from the local reflex, then PPOC, into
``runs/r2_af``; ``--warm-start none`` starts R2 from random weights)
``snake train c1+ --run-dir runs/c1plus_lr1e-4 --learning-rate 1e-4`` (a variant elsewhere)
``snake train r2 --config my_r2.yml --set n_epochs=10 --set policy_kwargs.net_arch=[128,128]``
``snake train c1 --print-config`` (the effective YAML config, then exit)
``snake train r2 --eval-every 20480 --eval-goals 100`` (validation success during training
into ``<run-dir>/evaluations.csv``; the best checkpoint in ``best_checkpoint.json``)

Hyperparameters come from the recipe's YAML file shipped in ``snake/configs``
(rl-baselines3-zoo layout), then ``--config FILE``, then each ``--set key=value``, then the
options below (docs/configs.md). The run's effective recipe is saved once, in
``<run-dir>/recipe.json``; every resume appends a line to ``<run-dir>/history.jsonl``.

Without ``--run-dir`` a run goes to ``runs/<stem>`` under the working directory, with the
shipped policy's stem (``c1``, ``r2_af``, ``r2_mpf``, ``c1plus``), where
``snake experiment training`` looks for it. Re-running the same command resumes from the
newest checkpoint in the run directory.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from snake.argtypes import input_file, nonnegative_int, number, output_dir, positive_int
from snake.control.registry import POLICY_NAMES

log = logging.getLogger(__name__)

#: Parent of the default run directories, relative to the working directory.
RUNS_ROOT = Path("runs")


def default_run_dir(task: str, feedback: str = "af") -> Path:
    """``runs/<stem>``: the run directory of ``snake train TASK`` without ``--run-dir``.

    Parameters
    ----------
    task : {"c1", "r2", "c1+"}
    feedback : {"af", "mpf"}
        CPG form of ``r2`` (ignored for the others).

    Returns
    -------
    pathlib.Path
        ``RUNS_ROOT / stem`` with the shipped policy's stem (``c1``, ``r2_af``, ``r2_mpf``,
        ``c1plus``), relative to the working directory.
    """
    return RUNS_ROOT / POLICY_NAMES[f"r2_{feedback}" if task == "r2" else task]


def run_from_args(args: argparse.Namespace) -> int:
    """Run the recipe selected on the command line."""
    from snake.training.configs import dump_config, load_recipe
    from snake.training.train_tasks import run_recipe

    recipe = load_recipe(args.task, args.config, args.set or ())
    if args.print_config:
        print(dump_config(args.task, recipe), end="")
        return 0
    run_dir = args.run_dir or default_run_dir(args.task, args.feedback)
    model = run_recipe(args.task, run_dir, total_timesteps=args.steps, seed=args.seed,
                       n_envs=args.n_envs, c1_path=args.c1, feedback=args.feedback,
                       checkpoint_every=args.checkpoint_every, vec_env=args.vec_env,
                       progress=not args.no_progress, level=args.level,
                       max_level=args.max_level, warm_start=args.warm_start,
                       learning_rate=args.learning_rate, restart=args.restart,
                       recipe=recipe, trust=args.trust, eval_every=args.eval_every,
                       eval_goals=args.eval_goals, eval_workers=args.eval_workers)
    print(f"trained {args.task} to {model.num_timesteps} env steps; run dir {run_dir}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake train``."""
    p = subparsers.add_parser("train", help="train or resume a controller (c1, r2, c1+)",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", choices=["c1", "r2", "c1+"])
    p.add_argument("--run-dir", type=output_dir, default=None,
                   help="checkpoints and logs, resumed if present (default: runs/<stem>: "
                        "runs/c1, runs/r2_af, runs/r2_mpf or runs/c1plus)")
    p.add_argument("--restart", action="store_true",
                   help="move the run's checkpoints aside (to checkpoints.old-<time>) and "
                        "start afresh; needed when none of them can be read")
    p.add_argument("--steps", type=positive_int, default=None,
                   help="final env-step count (default: the recipe's)")
    p.add_argument("--seed", type=nonnegative_int, default=0,
                   help="seed of the model, the envs and the warm start")
    p.add_argument("--config", type=input_file, default=None,
                   help="YAML file overriding the shipped config of the recipe "
                        "(same layout: {task: {key: value}})")
    p.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                   help="override one config key (YAML value; dotted keys into "
                        "policy_kwargs); repeatable")
    p.add_argument("--print-config", action="store_true",
                   help="print the effective config as YAML and exit")
    p.add_argument("--n-envs", type=number(1, 256, integer=True), default=None,
                   help="parallel simulated robots (default: the config's n_envs, see "
                        "--print-config)")
    p.add_argument("--c1", type=input_file, default=None,
                   help="frozen C1 policy file for r2/c1+ (default: shipped)")
    p.add_argument("--trust", action="store_true",
                   help="allow a --c1 SB3 zip from outside a run directory (zips are "
                        "pickles and can run code when loaded)")
    p.add_argument("--feedback", choices=["af", "mpf"], default="af", help="CPG form for r2")
    p.add_argument("--checkpoint-every", type=positive_int, default=None, metavar="STEPS",
                   help="env steps between checkpoints (default: the config's "
                        "checkpoint_every, see --print-config)")
    p.add_argument("--vec-env", choices=["subproc", "dummy"], default="subproc",
                   help="envs in worker processes (subproc) or in this one (dummy)")
    p.add_argument("--level", type=nonnegative_int, default=None,
                   help="C1: start curriculum level")
    p.add_argument("--max-level", type=nonnegative_int, default=None,
                   help="C1: last curriculum level")
    p.add_argument("--warm-start", choices=["steering", "reflex", "none"], default=None,
                   help="behaviour-clone a teacher before PPOC (the default of c1: "
                        "'steering', of r2: 'reflex') or start from random weights ('none')")
    p.add_argument("--learning-rate", type=number(0.0, 1.0, lo_open=True), default=None,
                   help="PPOC learning rate (default: the recipe's)")
    p.add_argument("--eval-every", type=nonnegative_int, default=None, metavar="STEPS",
                   help="evaluate deterministic success on the validation goals every STEPS "
                        "env steps into <run-dir>/evaluations.csv and keep the best "
                        "checkpoint (0: never; default: the recipe's eval_every)")
    p.add_argument("--eval-goals", type=positive_int, default=None, metavar="N",
                   help="validation goals per evaluation (seeds 1e9 .. 1e9 + N - 1; "
                        "default: the recipe's eval_goals)")
    p.add_argument("--eval-workers", type=positive_int, default=1, metavar="N",
                   help="processes running the validation trials (same scores; 1: in the "
                        "training process)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_from_args)
