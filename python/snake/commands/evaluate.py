"""``snake eval``: success rate, mean time to goal and failures of the controllers.

Examples
--------
``snake eval --method af-local --episodes 50 --seed 0``
``snake eval --all --episodes 50 --seed 0 --json results.json``
``snake eval --method c1 --task free --level 6`` (obstacle-free goal tracking; levels
0-11 of the paper's curriculum, 12 goals at any bearing)
``snake eval --all --dr`` (domain randomization on)
``snake eval --all --score --episodes 10`` (return of whole episodes, the paper's score)
``snake eval --method c1 --model runs/c1/checkpoints/ckpt_000001024000.zip --task free``
``snake eval --method c1 --model my_c1.safetensors`` (an exported policy, with my_c1.json)

``--model`` and ``--c1`` take ``.safetensors`` policies (with their ``.json``) or SB3
checkpoint zips of a run directory; any other zip needs ``--trust`` (a zip is a pickle
and can run code when loaded).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from snake.argtypes import (
    input_file,
    json_text,
    nonnegative_int,
    number,
    output_file,
    positive_int,
)
from snake.envs.curriculum import CURRICULUM

log = logging.getLogger(__name__)

#: Methods of ``--all``: the baseline C1 first, then the paper's five maze controllers.
ALL_METHODS = ("c1", "af-local", "mpf-local", "af-learning", "mpf-learning", "c1+")


#: Jam window of ``--no-jam-rule`` [s]: longer than any episode.
NO_JAM_WINDOW_S = 1.0e6

def eval_env_kwargs(args: argparse.Namespace) -> dict:
    """``Controller.make_env`` arguments of the eval options (``--level``, ``--dr``,
    ``--no-jam-rule``); ``snake sweep eval`` builds its envs with the same function."""
    env_kwargs: dict = {}
    if args.level is not None:
        if args.task != "free":
            raise ValueError("--level is an option of --task free")
        # the env itself comes from the policy's settings (Controller.make_env)
        env_kwargs["level"] = args.level
    if args.dr:
        from snake.sim.randomization import DomainRandomization

        env_kwargs["randomization"] = DomainRandomization()
    if args.no_jam_rule:
        # a window longer than any episode: the 900 ms rule never fires, and a trial's time
        # is the time to the goal (or it ends as "backward" / "timeout")
        env_kwargs["jam_time"] = NO_JAM_WINDOW_S
    return env_kwargs


def controller_kwargs(args: argparse.Namespace) -> dict:
    """:func:`snake.control.load_controller` arguments of ``--model``, ``--c1``, ``--trust``."""
    kwargs = {k: v for k, v in (("model_path", args.model), ("c1_path", args.c1)) if v}
    kwargs["trust"] = bool(getattr(args, "trust", False))
    return kwargs


def run_from_args(args: argparse.Namespace) -> int:
    """Evaluate and print the table."""
    from snake.training.evaluate import format_table
    from snake.training.parallel import default_workers

    if args.all == bool(args.method):
        raise ValueError("give exactly one of --method and --all")
    methods = ALL_METHODS if args.all else (args.method,)
    env_kwargs = eval_env_kwargs(args)
    if args.score:
        return _scores(methods, args)
    if args.gui or args.rerun or args.mp4:
        return _watch(args, env_kwargs)
    workers = args.workers or default_workers()
    results = run_trials(methods, args.episodes, args.seed, args.task, args.max_steps,
                         env_kwargs, controller_kwargs(args), workers=workers,
                         progress=False if args.no_progress else None, skip_missing=args.all)
    print(format_table(results))
    if args.json:
        Path(args.json).write_text(json_text([r.summary() for r in results]))
        print(f"wrote {args.json}")
    return 0


def run_trials(methods, episodes: int, seed: int, task: str, max_steps: int | None,
               env_kwargs: dict, ctrl_kwargs: dict, workers: int = 1, progress: bool | None = None,
               skip_missing: bool = False) -> list:
    """The :class:`~snake.training.evaluate.EvalResult` of each method, behind a progress bar.

    Parameters
    ----------
    methods : sequence of str
    episodes, seed, task, max_steps, env_kwargs
        As :func:`snake.training.evaluate.evaluate`.
    ctrl_kwargs : dict
        :func:`snake.control.load_controller` arguments.
    workers : int
        Processes (:func:`snake.training.parallel.evaluate_jobs`).
    progress : bool, optional
        Show the bar (None: when stderr is a terminal).
    skip_missing : bool
        Leave out (with a warning) a method whose policy file is missing, instead of failing.
    """
    from snake.control.controllers import load_controller
    from snake.progress import progress_bar
    from snake.training.parallel import EvalJob, evaluate_jobs

    jobs = []
    for m in methods:
        if skip_missing:
            try:
                load_controller(m, **ctrl_kwargs)
            except FileNotFoundError as err:
                log.warning("skipping %s: %s", m, err)
                continue
        jobs.append(EvalJob(m, episodes, seed, task, max_steps, env_kwargs, ctrl_kwargs))
    with progress_bar(len(jobs) * episodes, "eval", progress, unit="trials") as bar:
        def done(method, trial) -> None:
            bar.describe(f"eval {method}")
            bar.advance()

        return evaluate_jobs(jobs, workers, done)


def _watch(args: argparse.Namespace, env_kwargs: dict) -> int:
    """``--gui`` / ``--rerun`` / ``--mp4``: the trials of one method, one after another in
    this process, seen through :class:`snake.control.viewer.EpisodeViewer` (the same trials,
    and so the same table, as without)."""
    from snake.control.controllers import load_controller
    from snake.control.viewer import VIDEO_SIZE, EpisodeViewer
    from snake.training.evaluate import EvalResult, format_table, run_trial

    if args.all:
        raise ValueError("--gui, --rerun and --mp4 watch one --method, not --all")
    ctrl = load_controller(args.method, **controller_kwargs(args))
    extra = {"gui": True} if args.gui else {}
    if args.mp4:
        extra.update(render_mode="rgb_array", render_size=VIDEO_SIZE)
    env = ctrl.make_env(args.task, **env_kwargs, **extra)
    viewer = EpisodeViewer(env, args.method, pace=args.gui, speed=args.speed,
                           rerun=args.rerun, video=bool(args.mp4))
    result = EvalResult(args.method, args.task)
    try:
        for i in range(args.episodes):
            viewer.start(args.seed + i)
            trial = run_trial(env, ctrl, args.seed + i, args.max_steps,
                              on_step=viewer.on_step, on_reset=viewer.on_reset)
            viewer.end(trial.outcome, trial.time)
            result.trials.append(trial)
        if args.mp4:
            print(f"video: {viewer.save(args.mp4)}")
    finally:
        viewer.close()
        env.close()
    print(format_table([result]))
    if args.rerun and args.rerun != "live":
        print(f"rerun recording: {args.rerun} (open with `rerun {args.rerun}`)")
    if args.json:
        Path(args.json).write_text(json_text([result.summary()]))
        print(f"wrote {args.json}")
    return 0


def _scores(methods, args) -> int:
    """``--score``: mean return of whole episodes (the paper's training-score comparison)."""
    from snake.control.controllers import load_controller
    from snake.progress import progress_bar
    from snake.training.evaluate import episode_scores

    rows = []
    with progress_bar(len(methods) * args.episodes, "score",
                      False if args.no_progress else None, unit="episodes") as bar:
        for m in methods:
            kwargs = controller_kwargs(args)
            try:
                rows.append(episode_scores(load_controller(m, **kwargs), args.episodes,
                                           args.seed))
            except FileNotFoundError as err:
                if not args.all:
                    raise
                log.warning("skipping %s: %s", m, err)
                bar.advance(args.episodes)
    print(f"{'method':<14}{'episodes':>9}{'return':>10}{'std':>9}{'goals/ep':>10}{'fails/ep':>10}")
    for r in rows:
        print(f"{r['method']:<14}{r['episodes']:>9d}{r['mean_return']:>10.1f}"
              f"{r['std_return']:>9.1f}{sum(r['goals_reached']) / r['episodes']:>10.2f}"
              f"{sum(r['failures']) / r['episodes']:>10.2f}")
    if args.json:
        Path(args.json).write_text(json_text(rows))
        print(f"wrote {args.json}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake eval``."""
    p = subparsers.add_parser("eval", help="evaluate controllers (success, time, jams)",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", choices=ALL_METHODS, default=None,
                   help="controller to evaluate (c1: the goal tracker without feedback)")
    p.add_argument("--all", action="store_true",
                   help="every method: the baseline c1 first, then the five maze methods")
    p.add_argument("--episodes", type=number(1, 1_000_000, integer=True), default=50,
                   help="trials (goals) per method")
    p.add_argument("--seed", type=nonnegative_int, default=0,
                   help="trial i uses seed SEED + i")
    p.add_argument("--task", choices=["maze", "free"], default="maze",
                   help="the maze, or obstacle-free goal tracking (c1 only)")
    p.add_argument("--level", type=number(0, len(CURRICULUM) - 1, integer=True), default=None,
                   help=f"curriculum level of --task free: 0-{len(CURRICULUM) - 2} the "
                        f"paper's table, {len(CURRICULUM) - 1} goals at any bearing")
    p.add_argument("--max-steps", type=positive_int, default=None,
                   help="step limit of one trial (default: the env's time limit)")
    p.add_argument("--model", type=input_file, default=None,
                   help="policy file (.safetensors, or a run's checkpoint .zip; default: the "
                        "shipped one)")
    p.add_argument("--c1", type=input_file, default=None,
                   help="C1 policy file for the learning methods")
    p.add_argument("--trust", action="store_true",
                   help="allow --model/--c1 SB3 zips from outside a run directory (zips are "
                        "pickles and can run code when loaded)")
    p.add_argument("--score", action="store_true",
                   help="mean return of whole 60 s episodes (goals resampled), like the "
                        "paper's training-score comparison, instead of per-goal trials")
    p.add_argument("--dr", action="store_true",
                   help="domain randomization on (Table II ranges; default: nominal physics)")
    p.add_argument("--no-jam-rule", action="store_true",
                   help="without the paper's 900 ms jam rule: time to the goal of every trial")
    p.add_argument("--json", type=output_file, default=None,
                   help="also write the results as JSON")
    p.add_argument("--workers", type=number(1, 256, integer=True), default=None,
                   help="parallel processes (default: the CPUs available; 1: in this "
                        "process); the results are the same for any number")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_view_arguments(p)
    p.set_defaults(func=run_from_args)


def add_view_arguments(p: argparse.ArgumentParser, scope: str = "") -> None:
    """``--gui``, ``--speed``, ``--rerun`` and ``--mp4`` (``snake eval`` and ``snake demo``).

    ``scope`` starts each help text (e.g. ``"maze demo: "``).
    """
    p.add_argument("--gui", action="store_true",
                   help=f"{scope}watch in the PyBullet GUI, paced to real time (needs a display)")
    p.add_argument("--speed", type=number(0.0, 100.0, lo_open=True), default=1.0,
                   help=f"{scope}--gui: simulated seconds per wall-clock second")
    p.add_argument("--rerun", nargs="?", const="live", default=None, metavar="FILE.rrd",
                   help=f"{scope}log robot, contacts, p, z and tonic inputs to Rerun: the live "
                        'viewer, or an .rrd file (the rerun extra: pip install ".[rerun]")')
    p.add_argument("--mp4", type=output_file, default=None, metavar="FILE.mp4",
                   help=f"{scope}write a video, frames labelled with time, method and outcome")
