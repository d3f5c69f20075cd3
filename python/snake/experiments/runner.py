"""Shared machinery of the experiments: controllers, task envs, episodes, CSV, figures.

An experiment loads each method's controller with :func:`load_method` (``None`` and a
logged message if its policy is not trained), builds the task env with
:func:`make_task_env` (the method's maze setup of
:func:`snake.control.controllers.maze_env_kwargs`, the paper's free-response input ``c``
as :class:`snake.envs.base.EnvConfig` field ``c``) and runs seeded episodes with
:func:`run_traced_episode`, which returns the outcome and, on request, every control step's
signals (contact vector N, feedback p, CPG output z, tonic action, head position).

Episode ``k`` of an experiment uses seed ``seed + k`` for the env (layout, start pose)
and the controller, so all methods see the same layouts and a run is deterministic.
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from snake.analysis.stats import wilson_interval
from snake.argtypes import nonnegative_int, positive_int
from snake.control.controllers import METHODS, Controller, load_controller, maze_env_kwargs
from snake.control.episodes import run_episode
from snake.control.registry import policy_path
from snake.control.settings import policy_settings
from snake.envs.contact_maze import ContactMazeEnv
from snake.envs.curriculum import OBSTACLE_CURRICULUM
from snake.progress import tick
from snake.sim.randomization import DomainRandomization

log = logging.getLogger(__name__)

__all__ = [
    "FAILURE_OUTCOMES",
    "FIVE_METHODS",
    "NOT_TRAINED",
    "TASK_SECONDS",
    "Episode",
    "add_dr_argument",
    "add_policy_run_argument",
    "add_validation_goal_arguments",
    "best_trial",
    "check_obstacle_levels",
    "dr_env_kwargs",
    "goal_trial_summary",
    "load_method",
    "load_policy_runs",
    "make_task_env",
    "method_label",
    "policy_run_arg",
    "policy_run_spec",
    "run_traced_episode",
    "save_figure",
    "task_step_limit",
    "write_csv",
]

#: The paper's five contact-aware methods, in its report order.
FIVE_METHODS = ("af-local", "mpf-local", "af-learning", "mpf-learning", "c1+")
#: Status written in CSV rows of a method whose policy file is missing.
NOT_TRAINED = "not trained"

_LABELS = {"c1": "C1 (no feedback)", "af-local": "AF-local", "mpf-local": "MPF-local",
           "af-learning": "AF-learning", "mpf-learning": "MPF-learning", "c1+": "C1+"}


def method_label(method: str) -> str:
    """Display name of ``method`` as the paper writes it (e.g. ``"AF-local"``)."""
    return _LABELS.get(method, method)


def policy_run_spec(text: str) -> tuple[str, str]:
    """``"METHOD=POLICY"`` (an experiment's ``--run``) -> ``(method, policy)``.

    Parameters
    ----------
    text : str
        METHOD one of :data:`snake.control.controllers.METHODS` (for af-local and mpf-local
        the policy is their C1), POLICY a policy file.

    Raises
    ------
    argparse.ArgumentTypeError
        Not of that form (a missing file is reported when the policy is loaded).
    """
    method, sep, path = text.partition("=")
    if not sep or method not in METHODS or not path:
        raise argparse.ArgumentTypeError(
            f"expected METHOD=POLICY with METHOD one of {', '.join(METHODS)}, got {text!r}")
    return method, path


def policy_run_arg(text: str) -> str:
    """argparse type of ``--run METHOD=POLICY``: checks the form, keeps the text."""
    policy_run_spec(text)
    return text


def add_dr_argument(parser: argparse.ArgumentParser) -> None:
    """``--dr`` (the setting ``dr``): Table II randomization instead of nominal physics."""
    parser.add_argument("--dr", action="store_true", help="domain randomization (Table II) on")


def dr_env_kwargs(dr: bool) -> dict:
    """The env arguments of the setting ``dr``: a Table II draw per episode, from its seed."""
    return {"randomization": DomainRandomization()} if dr else {}


def add_validation_goal_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of an experiment on the validation goals per obstacle level: ``--goals``,
    ``--levels``, ``--c1``, ``--dr``, ``--workers`` and ``--max-steps`` (its settings)."""
    parser.add_argument("--goals", type=positive_int, help="validation goals per level")
    parser.add_argument("--levels", type=nonnegative_int, nargs="+", metavar="LEVEL",
                        help=f"obstacle levels (0..{len(OBSTACLE_CURRICULUM) - 1})")
    parser.add_argument("--c1", help="C1 policy file (default: the shipped C1)")
    add_dr_argument(parser)
    parser.add_argument("--workers", type=positive_int, help="parallel worker processes")
    parser.add_argument("--max-steps", type=positive_int, help="control steps per goal")


def check_obstacle_levels(levels: Sequence[int]) -> None:
    """Raise ValueError naming the levels that are not of the obstacle curriculum."""
    bad = [lv for lv in levels if not 0 <= lv < len(OBSTACLE_CURRICULUM)]
    if bad:
        raise ValueError(f"obstacle levels must be in 0..{len(OBSTACLE_CURRICULUM) - 1}, "
                         f"got {bad}")


#: The ways a goal trial fails (:mod:`snake.training.evaluate`), counted in the summaries.
FAILURE_OUTCOMES = ("jammed", "backward", "timeout", "diverged")


def goal_trial_summary(trials: Sequence[Mapping]) -> dict:
    """The success columns of goal trials (rows with ``outcome`` and ``time_s``).

    Returns
    -------
    dict
        ``goals``, ``successes``, ``success_rate`` and its Wilson 95 % ``wilson_low`` /
        ``wilson_high`` (4 places), ``mean_time_to_goal_s`` of the successes (2 places; ""
        if none) and a count per :data:`FAILURE_OUTCOMES`.
    """
    n = len(trials)
    k = sum(t["outcome"] == "success" for t in trials)
    low, high = wilson_interval(k, n)
    times = [t["time_s"] for t in trials if t["outcome"] == "success"]
    return {"goals": n, "successes": k, "success_rate": round(k / n, 4),
            "wilson_low": round(low, 4), "wilson_high": round(high, 4),
            "mean_time_to_goal_s": round(float(np.mean(times)), 2) if times else "",
            **{o: sum(t["outcome"] == o for t in trials) for o in FAILURE_OUTCOMES}}


def best_trial(trials: Sequence[Mapping]) -> Mapping:
    """A per-goal oracle's pick among one goal's trials: the fastest of those that reached
    it, else the first."""
    reached = [t for t in trials if t["outcome"] == "success"]
    return min(reached, key=lambda t: t["time_s"]) if reached else trials[0]


def add_policy_run_argument(parser: argparse.ArgumentParser) -> None:
    """``--run METHOD=POLICY`` (repeatable, into the setting ``runs``)."""
    parser.add_argument("--run", type=policy_run_arg, action="append", dest="runs",
                        metavar="METHOD=POLICY",
                        help="evaluate this policy file for METHOD (repeat for several "
                             "seeds; for af-local and mpf-local it is their C1)")


def load_policy_runs(specs: Sequence[str]) -> dict[str, dict[str, Controller]]:
    """Every ``--run METHOD=POLICY`` of ``specs``, loaded: ``{method: {policy: controller}}``.

    An experiment calls this before it writes ``<out>/config.yml``, so a missing or
    unreadable policy file stops it with one error and leaves a results folder as it was.
    A file given twice for one method is one policy (it runs once).

    Raises
    ------
    argparse.ArgumentTypeError
        A spec not of the form ``METHOD=POLICY``.
    FileNotFoundError, ValueError
        A policy file is missing or not a policy of that method.
    """
    loaded: dict[str, dict[str, Controller]] = {}
    for spec in specs:
        method, path = policy_run_spec(spec)
        if path not in loaded.setdefault(method, {}):
            loaded[method][path] = load_controller(method, model_path=path)
    return loaded


def load_method(method: str):
    """The controller of ``method`` or ``None`` (logged) if a policy it needs is not shipped.

    Parameters
    ----------
    method : str
        One of :data:`snake.control.controllers.METHODS`.

    Returns
    -------
    snake.control.controllers.Controller or None
    """

    try:
        return load_controller(method)
    except FileNotFoundError as err:
        log.warning("skipping %s: %s (%s)", method, NOT_TRAINED, err)
        return None


#: Time limit of each task's trials [s]: the paper's 120 s of the escape and waypoint runs.
TASK_SECONDS = {"escape": 120.0, "square": 120.0, "triangle": 120.0}


def task_step_limit(task: str, control_dt: float | None = None) -> int:
    """Control steps in ``task``'s time limit (:data:`TASK_SECONDS`) at ``control_dt`` [s].

    ``control_dt`` defaults to the shipped C1's control period (every shipped policy's).
    """
    if task not in TASK_SECONDS:
        raise ValueError(f"task must be one of {sorted(TASK_SECONDS)}, got {task!r}")
    dt = policy_settings(policy_path("c1")).control_dt if control_dt is None else control_dt
    return round(TASK_SECONDS[task] / dt)


def make_task_env(controller, task: str, env_cls=None, **overrides):
    """``ContactMazeEnv(task=task)`` set up for ``controller``'s method.

    Parameters
    ----------
    controller : snake.control.controllers.Controller
    task : {"maze", "escape", "square", "triangle"}
    env_cls : type, optional
        :class:`snake.envs.contact_maze.ContactMazeEnv` or a subclass (default the class).
    **overrides
        Further constructor arguments, e.g. ``c=0.2`` (free-response input of the CPG,
        an :class:`snake.envs.base.EnvConfig` field).

    Returns
    -------
    snake.envs.contact_maze.ContactMazeEnv
        Unwrapped: :func:`run_traced_episode` applies the step limit.
    """
    env_cls = env_cls or ContactMazeEnv
    # the env of the controller's policy settings (K_f options, tonic map, period, ...)
    kwargs = {**maze_env_kwargs(controller.method, controller.settings), "task": task,
              **overrides}
    tonic = getattr(controller, "tonic", None)
    if tonic is not None and kwargs.get("feedback_owner") == "regulator":
        kwargs["tonic_policy"] = tonic
    return env_cls(**kwargs)


@dataclass
class Episode:
    """Outcome (and optionally the signals) of one episode.

    Attributes
    ----------
    seed : int
    steps : int
        Control steps run.
    time : float
        Simulated time at the end [s].
    pocket_exit_time : float
        Simulated time at which the head first left the escape pocket [s]
        (``info["in_pocket"]``; nan if it never did or the task has no pocket).
    finish_time : float
        Time of the first success [s] (``nan`` if none).
    n_success, n_failure : int
        Goals reached; failures (jammed / backward, the env then retries the goal).
    min_distance, final_distance : float
        Head-to-goal distance: smallest and at the end [m].
    contact_fraction : float
        Fraction of steps with a nonzero contact vector N.
    diverged : bool
        The env terminated without a success (simulation diverged).
    trace : dict of numpy.ndarray
        Per-step signals if recorded: ``t`` (n,) [s], ``N`` (n, 5), ``p_e``, ``p_f``, ``z``,
        ``tonic`` (n, 4), ``head`` (n, 2) [m], ``distance`` (n,) [m], ``goal`` (n, 2) [m].
    """

    seed: int
    steps: int = 0
    time: float = 0.0
    finish_time: float = math.nan
    pocket_exit_time: float = math.nan
    n_success: int = 0
    n_failure: int = 0
    min_distance: float = math.inf
    final_distance: float = math.nan
    contact_fraction: float = 0.0
    diverged: bool = False
    trace: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """At least one goal reached."""
        return self.n_success > 0


def run_traced_episode(env, controller, seed: int, max_steps: int, record: bool = False,
                       stop_on_success: bool = True) -> Episode:
    """Run one seeded episode (:func:`snake.control.episodes.run_episode`) and collect what
    the experiments report: times, distances, contact fraction and, on request, the trace.

    Parameters
    ----------
    env : snake.envs.contact_maze.ContactMazeEnv
    controller : snake.control.controllers.Controller
    seed : int
        Seed of ``env.reset`` and ``controller.reset``.
    max_steps : int
        Step limit (control steps of the controller's period).
    record : bool
        Keep every step's signals in :attr:`Episode.trace`.
    stop_on_success : bool
        End at the first success (else only when the env terminates or at ``max_steps``).

    Returns
    -------
    Episode
    """
    ep = Episode(seed=seed)
    base = env.unwrapped
    rows: dict[str, list] = {k: [] for k in ("t", "N", "p_e", "p_f", "z", "tonic", "head",
                                             "distance", "goal")}
    n_contact = 0

    def on_step(info: dict, reward: float) -> None:
        nonlocal n_contact
        ep.min_distance = min(ep.min_distance, float(info["distance"]))
        n_contact += bool(np.any(info["contact"] != 0))
        if record:
            rows["t"].append(info["time"])
            rows["N"].append(np.asarray(info["contact"], float))
            rows["p_e"].append(np.asarray(info["feedback_p_e"], float))
            rows["p_f"].append(np.asarray(info["feedback_p_f"], float))
            rows["z"].append(np.asarray(info["cpg_output"], float))
            rows["tonic"].append(np.asarray(base.prev_alpha, float).copy())
            rows["head"].append(np.asarray(base.head, float).copy())
            rows["distance"].append(float(info["distance"]))
            rows["goal"].append(np.asarray(info["goal"], float))
        if info["success"] and math.isnan(ep.finish_time):
            ep.finish_time = float(info["time"])
        if info.get("in_pocket") is False and math.isnan(ep.pocket_exit_time):
            ep.pocket_exit_time = float(info["time"])
        ep.n_success = int(info["n_success"])

    res = run_episode(env, controller, seed, max_steps,
                      until="success" if stop_on_success else "end", on_step=on_step)
    info = res.info
    ep.steps = res.steps
    ep.n_failure = res.n_failure
    # terminated with neither a success nor a failure: the simulation diverged
    ep.diverged = res.terminated and ep.n_success == 0 and info["failure"] is None
    ep.time = float(info["time"])
    ep.final_distance = float(info["distance"])
    ep.contact_fraction = n_contact / max(ep.steps, 1)
    if record:
        ep.trace = {k: np.asarray(v) for k, v in rows.items()}
    tick(text=f"{controller.method} seed {seed}")  # the command's progress bar, if open
    return ep


def format_rows(rows: Sequence[Mapping]) -> str:
    """A plain-text table of result rows (the scalar fields of the first row, in order).

    Floats show 3 decimals, booleans yes/no, lists and dicts are left to the CSV / JSON.
    """
    if not rows:
        return "(no results)"
    columns = [k for k, v in rows[0].items() if not isinstance(v, (list, tuple, dict))]

    def cell(v) -> str:
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            return "nan" if math.isnan(v) else f"{v:.3f}"
        return str(v)

    table = [[str(c) for c in columns], *([cell(r.get(c, "")) for c in columns] for r in rows)]
    widths = [max(len(line[i]) for line in table) for i in range(len(columns))]
    lines = ["  ".join(f"{v:>{w}}" for v, w in zip(line, widths, strict=True))
             for line in table]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def write_csv(path: str | Path, rows: Iterable[Mapping], columns: Sequence[str]) -> Path:
    """Write ``rows`` (dicts) with the given column order; floats with 6 significant digits.

    Parameters
    ----------
    path : str or pathlib.Path
    rows : iterable of mapping
    columns : sequence of str

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def fmt(v):
        if isinstance(v, bool | np.bool_):
            return int(v)
        if isinstance(v, float | np.floating):
            return "" if not np.isfinite(v) else f"{float(v):.6g}"
        return v

    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="raise")
        w.writeheader()
        for row in rows:
            w.writerow({k: fmt(row.get(k, "")) for k in columns})
    return path


def save_figure(fig, path: str | Path, dpi: int = 90) -> Path:
    """Save a :class:`matplotlib.figure.Figure` as PNG (Agg canvas, no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=dpi)
    return path
