"""``snake experiment waypoints``: square and triangle three-target tasks in a dense can array.

Paper Fig. diffshowcase: AF-local and AF-learning traverse three targets placed on a
square or a triangle inside a dense obstacle array. ``ContactMazeEnv(task="square" |
"triangle")`` gives the waypoint sequence (start on the first corner, the goal moves to
the next corner on every success, the episode ends after the last) but no obstacles;
:class:`DenseWaypointEnv` fills the figure's area with a grid of cans (edge-to-edge
clearances U(gap) as the training maze, the cans kept off the targets' accepting
circles and off the robot's start pose).

``--cans none`` runs the env's own obstacle-free figures instead (the free-space square
and triangle runs of C1's targets).

``--trials N`` runs every method on the seeds ``seed .. seed + N - 1`` of each figure (a
seed draws the figure's orientation, the can grid and the controller, the same for every
method), so the methods are compared on the same scenes.

Outputs in ``--out``: ``waypoints.csv`` (per task, method and seed: targets reached, time,
failures, path length), ``waypoints_summary.csv`` (per task and method: figures completed
with their Wilson 95 % interval, and paired against C1 on the same seeds: the seeds only
the method resp. only C1 completed, exact McNemar p), ``waypoints_paths.png`` (head paths
of seed ``seed`` coloured by the link-1 reactive command ``p_1 = p_1^e - p_1^f``) and,
with more than one trial, ``waypoints_completed.png`` (the summary's rates).
"""

from __future__ import annotations

import argparse
import logging
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from snake.analysis.stats import mcnemar_exact, wilson_interval
from snake.argtypes import finite_float, positive_float, positive_int
from snake.control.controllers import METHODS, load_controller
from snake.envs.contact_maze import ContactMazeEnv
from snake.experiments.config import (
    settle,
    write_config,
)
from snake.experiments.runner import (
    NOT_TRAINED,
    add_dr_argument,
    add_policy_run_argument,
    dr_env_kwargs,
    format_rows,
    load_method,
    load_policy_runs,
    make_task_env,
    method_label,
    run_traced_episode,
    save_figure,
    task_step_limit,
    write_csv,
)
from snake.progress import progress_bar
from snake.sim.world import OBSTACLE_DIAMETER, clipped_noise
from snake.training.parallel import run_in_processes

log = logging.getLogger(__name__)

__all__ = [
    "CANS",
    "COLUMNS",
    "SUMMARY_COLUMNS",
    "DenseWaypointEnv",
    "WaypointSetup",
    "add_arguments",
    "dense_obstacles",
    "main",
    "run_one",
    "run_waypoints",
    "summarize",
]

COLUMNS = ("task", "method", "seed", "status", "targets", "targets_reached", "completed",
           "time_s", "n_failures", "path_length_m", "contact_fraction", "n_obstacles",
           "policy")
SUMMARY_COLUMNS = ("task", "method", "policies", "trials", "completed", "completion_rate",
                   "wilson_low", "wilson_high", "policy_mean", "policy_std",
                   "mean_targets_reached", "mean_time_s", "mean_failures", "only_method",
                   "only_c1", "mcnemar_p")
TASKS = ("square", "triangle")
#: ``cans`` settings: the dense grid of the paper's figure, or none (free space).
CANS = ("dense", "none")


def dense_obstacles(rng: np.random.Generator, points: np.ndarray, heading: float,
                    gap: tuple[float, float] = (0.12, 0.18), margin: float = 0.3,
                    target_clearance: float = 0.22, body_length: float = 0.6,
                    body_clearance: float = 0.12) -> np.ndarray:
    """Grid of cans over the waypoint figure, clear of the targets and the start pose.

    Parameters
    ----------
    rng : numpy.random.Generator
    points : ndarray, shape (n, 2)
        Waypoints; ``points[0]`` is the head's start [m].
    heading : float
        Initial heading of the robot [rad]; the body lies behind the head.
    gap : tuple of float
        Range of edge-to-edge clearances of the grid rows / columns [m].
    margin : float
        Extent of the grid beyond the figure's bounding box [m].
    target_clearance : float
        Smallest distance of a can centre from a waypoint [m].
    body_length, body_clearance : float
        Cans closer than ``body_clearance`` [m] to the segment of length ``body_length``
        [m] behind the start point are removed (the robot's initial body).

    Returns
    -------
    ndarray, shape (M, 2)
        Can centres [m].
    """
    lo = points.min(axis=0) - margin
    hi = points.max(axis=0) + margin

    def axis(a, b):
        vals, v = [], a
        while v <= b:
            vals.append(v)
            v += OBSTACLE_DIAMETER + rng.uniform(*gap)
        return np.asarray(vals)

    xs, ys = axis(lo[0], hi[0]), axis(lo[1], hi[1])
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    # every other row shifted by half a spacing: no straight corridors along the axes
    row = np.rint((grid[:, 1] - lo[1]) / (ys[1] - ys[0] if ys.size > 1 else 1.0))
    grid[:, 0] += np.where(row % 2 == 1, 0.5 * (OBSTACLE_DIAMETER + np.mean(gap)), 0.0)
    grid += clipped_noise(rng, grid.shape, 0.01)
    d_target = np.min(np.linalg.norm(grid[:, None, :] - points[None, :, :], axis=2), axis=1)
    back = -np.array([np.cos(heading), np.sin(heading)])
    rel = grid - points[0]
    s = np.clip(rel @ back, 0.0, body_length)
    d_body = np.linalg.norm(rel - s[:, None] * back, axis=1)
    return grid[(d_target > target_clearance) & (d_body > body_clearance)]


class DenseWaypointEnv(ContactMazeEnv):
    """Waypoint task of :class:`ContactMazeEnv` with :func:`dense_obstacles` around it.

    Parameters
    ----------
    obstacle_gap : tuple of float
        Edge-to-edge clearance range of the can grid [m].
    **kwargs
        :class:`ContactMazeEnv` arguments (``task`` must be ``"square"`` or ``"triangle"``).
    """

    def __init__(self, obstacle_gap: tuple[float, float] = (0.12, 0.18), **kwargs) -> None:
        self.obstacle_gap = tuple(obstacle_gap)
        super().__init__(**kwargs)
        if self.task not in TASKS:
            raise ValueError(f"DenseWaypointEnv needs task in {TASKS}, got {self.task!r}")

    def _build_task(self, rng):
        _, start, heading, joints, goal = super()._build_task(rng)
        obstacles = dense_obstacles(rng, self.waypoints, heading, self.obstacle_gap)
        return obstacles, start, heading, joints, goal


@dataclass(frozen=True)
class WaypointSetup:
    """Settings shared by every run of one ``run_waypoints`` call.

    Attributes
    ----------
    size : float
        Side of the square / triangle [m].
    c : float
        Free-response input of the CPG.
    max_steps : int
        Control steps per run.
    cans : {"dense", "none"}
    dr : bool
        Table II randomization (else nominal physics).
    physics_substeps : int, optional
        Physics steps per control step; None keeps the policy's own (the frozen model's).
        Set only by the diagnosis ``tools/waypoint_physics_step.py``.
    """

    size: float
    c: float
    max_steps: int
    cans: str
    dr: bool
    physics_substeps: int | None = None


#: Per process: (method, policy) -> controller, loaded on its first run.
_CONTROLLERS: dict = {}


def run_one(method: str, policy: str | None, task: str, seed: int, setup: WaypointSetup,
            record: bool = False) -> tuple[dict, tuple | None]:
    """One waypoint run of ``method`` on ``task`` (figure, cans and controller seeded ``seed``).

    Parameters
    ----------
    method : str
        A trained method of :data:`snake.control.controllers.METHODS`.
    policy : str or None
        Its policy file (None: the shipped one; for af-local and mpf-local their C1).
    task : {"square", "triangle"}
    seed : int
    setup : WaypointSetup
    record : bool
        Also return the episode and the scene for the paths figure.

    Returns
    -------
    row : dict
        The :data:`COLUMNS` of the run.
    run : tuple or None
        ``(Episode, waypoints (n, 2), obstacles (M, 2))`` if ``record``.
    """
    if (method, policy) not in _CONTROLLERS:
        _CONTROLLERS[(method, policy)] = load_controller(method, model_path=policy)
    ctrl = _CONTROLLERS[(method, policy)]
    env_cls = DenseWaypointEnv if setup.cans == "dense" else ContactMazeEnv
    extra = dr_env_kwargs(setup.dr)
    if setup.physics_substeps is not None:
        extra["sim"] = replace(ctrl.settings.sim_config(),
                               physics_substeps=setup.physics_substeps)
    env = make_task_env(ctrl, task, env_cls=env_cls, waypoint_size=setup.size,
                        c=float(setup.c), **extra)
    try:
        # always recorded: the path length is measured on the head's trace
        ep = run_traced_episode(env, ctrl, seed, setup.max_steps, record=True,
                                stop_on_success=False)
        pts = env.waypoints.copy()
        obstacles = np.asarray(env.sim.obstacles.centers, float).reshape(-1, 2)
    finally:
        env.close()
    targets = len(pts) - 1
    reached = min(ep.n_success, targets)
    head = ep.trace["head"]
    row = {"task": task, "method": method, "seed": seed, "status": "ok",
           "targets": targets, "targets_reached": reached, "completed": reached == targets,
           "time_s": ep.time, "n_failures": ep.n_failure,
           "path_length_m": float(np.linalg.norm(np.diff(head, axis=0), axis=1).sum()),
           "contact_fraction": ep.contact_fraction, "n_obstacles": len(obstacles),
           "policy": policy or "shipped"}
    return row, ((ep, pts, obstacles) if record else None)


def _run_jobs(jobs: list[tuple], setup: WaypointSetup, workers: int) -> list[tuple]:
    """:func:`run_one` of every ``(method, policy, task, seed, record)``, in ``jobs``' order."""
    with progress_bar(len(jobs), "waypoints", unit="runs") as bar:
        if workers <= 1:  # run_traced_episode ticks the open bar once per run
            return [run_one(*job[:4], setup, record=job[4]) for job in jobs]
        return run_in_processes(run_one, [(*job[:4], setup, job[4]) for job in jobs],
                                workers, lambda _i, _r: bar.advance(1))


def _discordant(runs: dict[int, dict], ref: dict[int, dict]) -> tuple[int, int]:
    """Seeds of both ``{seed: row}`` that only ``runs`` resp. only ``ref`` completed."""
    pairs = [(bool(r["completed"]), bool(ref[seed]["completed"]))
             for seed, r in runs.items() if seed in ref]
    return sum(x and not y for x, y in pairs), sum(y and not x for x, y in pairs)


def summarize(rows: Sequence[dict]) -> list[dict]:
    """Per task and method: completed figures with their Wilson interval, paired against C1.

    Parameters
    ----------
    rows : sequence of dict
        :data:`COLUMNS` rows; rows whose ``status`` is not ``"ok"`` are left out.

    Returns
    -------
    list of dict
        :data:`SUMMARY_COLUMNS` rows, pooled over the method's policies (``policy_mean``,
        ``policy_std``: the completion rate's mean and std over them). ``only_method`` /
        ``only_c1`` count the runs that only the method resp. only C1 (its first policy)
        completed on the same seed, summed over the method's policies; ``mcnemar_p`` is
        the largest of the policies' exact McNemar p-values, each policy paired with C1 on
        its seeds (pooling the policies' pairs would count a scene once per policy and
        overstate the evidence); both empty for C1 itself or without C1's runs.
    """
    done: dict[tuple, dict[str, dict[int, dict]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        if r["status"] == "ok":
            done[(r["task"], r["method"])][r.get("policy", "shipped")][r["seed"]] = r
    out = []
    for task in TASKS:
        for method in (m for m in METHODS if (task, m) in done):
            policies = done[(task, method)]
            runs = [r for by_seed in policies.values() for r in by_seed.values()]
            k = sum(bool(r["completed"]) for r in runs)
            low, high = wilson_interval(k, len(runs))
            rates = [np.mean([bool(r["completed"]) for r in by_seed.values()])
                     for by_seed in policies.values()]
            times = [r["time_s"] for r in runs if r["completed"]]
            row = {"task": task, "method": method, "policies": len(policies),
                   "trials": len(runs), "completed": k,
                   "completion_rate": round(k / len(runs), 4), "wilson_low": round(low, 4),
                   "wilson_high": round(high, 4), "policy_mean": round(float(np.mean(rates)), 4),
                   "policy_std": round(float(np.std(rates)), 4) if len(rates) > 1 else "",
                   "mean_targets_reached": round(float(np.mean(
                       [r["targets_reached"] for r in runs])), 3),
                   "mean_time_s": round(float(np.mean(times)), 2) if times else "",
                   "mean_failures": round(float(np.mean([r["n_failures"] for r in runs])), 2),
                   "only_method": "", "only_c1": "", "mcnemar_p": ""}
            if method != "c1" and (task, "c1") in done:
                ref = next(iter(done[(task, "c1")].values()))
                discordant = [_discordant(by_seed, ref) for by_seed in policies.values()]
                p_max = max(mcnemar_exact(a, b) for a, b in discordant)
                # 3 significant digits: a p of 1e-9 must not print as 0
                row.update(only_method=sum(a for a, _ in discordant),
                           only_c1=sum(b for _, b in discordant),
                           mcnemar_p=float(f"{p_max:.3g}"))
            out.append(row)
    return out


def run_waypoints(out: str | Path, seed: int | None = None, quick: bool = False,
                  methods: Sequence[str] | None = None, tasks: Sequence[str] | None = None,
                  size: float | None = None, c: float | None = None,
                  max_steps: int | None = None, cans: str | None = None,
                  trials: int | None = None, workers: int | None = None,
                  dr: bool | None = None, runs: Sequence[str] | None = None) -> dict:
    """Run each method on each waypoint task, ``trials`` seeds each, and write CSVs and figures.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, methods, tasks, size, c, max_steps, cans, trials, workers, dr, runs : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/
        waypoints.yml``): run ``k`` of a method and task is seeded ``seed + k``
        (``k < trials``: the figure's orientation, the can grid and the controller, the
        same for every method); ``size`` the side of the square / triangle [m]; ``c`` the
        CPG's free-response input; ``max_steps`` null is the task's 120 s; ``cans``
        ``"dense"`` (:class:`DenseWaypointEnv`) or ``"none"`` (the obstacle-free figure);
        ``workers`` processes; ``dr`` turns Table II randomization on; ``runs``
        ``"METHOD=POLICY"`` files to run instead of a method's shipped policy (repeat a
        method for several policies, e.g. one per training seed).
    quick : bool
        The config's ``quick`` values (150 control steps per run).

    Returns
    -------
    dict
        ``{"rows": [row, ...], "summary": [row, ...], "files": [path, ...]}``; the paths
        figure shows the runs of seed ``seed`` by each method's first policy.
    """
    out = Path(out)
    if cans is not None and cans not in CANS:  # before settle writes <out>/config.yml
        raise ValueError(f"cans must be one of {CANS}, got {cans!r}")
    settings = settle("waypoints", quick, {"seed": seed, "methods": methods, "tasks": tasks,
                                            "size": size, "c": c, "max_steps": max_steps,
                                            "cans": cans, "trials": trials,
                                            "workers": workers, "dr": dr, "runs": runs})
    seed, methods, tasks, trials = (settings[k] for k in ("seed", "methods", "tasks", "trials"))
    setup = WaypointSetup(size=float(settings["size"]), c=float(settings["c"]),
                          max_steps=settings["max_steps"] or task_step_limit("square"),
                          cans=settings["cans"], dr=bool(settings["dr"]))
    policies = load_policy_runs(settings["runs"])
    write_config(out, "waypoints", settings, quick)  # only once the policies load
    _CONTROLLERS.update({(m, p): ctrl for m, by_path in policies.items()
                         for p, ctrl in by_path.items()})  # the serial runs reuse them
    trained = [m for m in methods if m in policies or load_method(m) is not None]
    jobs = [(m, p, task, seed + k, k == 0 and i == 0) for m in trained
            for i, p in enumerate(policies.get(m) or [None]) for task in tasks
            for k in range(trials)]
    results = _run_jobs(jobs, setup, int(settings["workers"]))
    rows, scenes = [], {}
    for (method, _, task, _, record), (row, scene) in zip(jobs, results, strict=True):
        rows.append(row)
        if record:
            scenes[(method, task)] = scene
        log.info("waypoints %s %s (%s) seed %d: %d/%d targets in %.1f s (%d failures, %d cans)",
                 task, method, row["policy"], row["seed"], row["targets_reached"], row["targets"],
                 row["time_s"], row["n_failures"], row["n_obstacles"])
    rows.extend({"task": task, "method": m, "seed": seed, "status": NOT_TRAINED}
                for m in methods if m not in trained for task in tasks)
    order = {m: i for i, m in enumerate(methods)}
    rows.sort(key=lambda r: (order[r["method"]], TASKS.index(r["task"]),
                             r.get("policy", ""), r["seed"]))
    summary = summarize(rows)
    files = [write_csv(out / "waypoints.csv", rows, COLUMNS),
             write_csv(out / "waypoints_summary.csv", summary, SUMMARY_COLUMNS),
             write_paths_figure(scenes, methods, tasks, out / "waypoints_paths.png")]
    if trials > 1 and summary:
        title = (f"waypoints, {trials} seeds per task and policy ({seed}-{seed + trials - 1}), "
                 + ("Table II randomization" if setup.dr else "nominal physics"))
        files.append(save_figure(_completion_figure(summary, tasks, title),
                                 out / "waypoints_completed.png"))
    for s in summary:
        log.info("%-8s %-13s %d / %d completed (%.0f %% [%.0f, %.0f])", s["task"], s["method"],
                 s["completed"], s["trials"], 100 * s["completion_rate"],
                 100 * s["wilson_low"], 100 * s["wilson_high"])
    return {"rows": rows, "summary": summary, "files": files}


def _completion_figure(summary: list[dict], tasks, title: str) -> Figure:
    """Completed figures per method (bars per task) with their Wilson 95 % intervals."""
    methods = [m for m in METHODS if any(s["method"] == m for s in summary)]
    fig = Figure(figsize=(1.3 * len(methods) + 2.5, 3.6), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / len(tasks)
    for j, task in enumerate(tasks):
        by = {s["method"]: s for s in summary if s["task"] == task}
        shift = (j - (len(tasks) - 1) / 2) * width
        x = np.array([i for i, m in enumerate(methods) if m in by]) + shift
        rate = np.array([by[m]["completion_rate"] for m in methods if m in by])
        err = np.array([[by[m]["completion_rate"] - by[m]["wilson_low"],
                         by[m]["wilson_high"] - by[m]["completion_rate"]]
                        for m in methods if m in by]).T
        ax.bar(x, 100 * rate, width, yerr=100 * err, capsize=3, label=task, alpha=0.85)
    ax.set_xticks(np.arange(len(methods)), [method_label(m) for m in methods], rotation=20)
    ax.set_ylabel("figures completed [%]")
    ax.set_ylim(0, 105)
    ax.set_title(title, fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    return fig


def write_paths_figure(runs: dict, methods, tasks, path: str | Path) -> Path:
    """Grid of head paths (rows: methods, columns: tasks), coloured by ``p_1``.

    Parameters
    ----------
    runs : dict
        ``(method, task) -> (Episode, waypoints (n, 2), obstacles (M, 2))``.
    methods, tasks : sequence of str
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    fig = Figure(figsize=(4.2 * len(tasks), 4.0 * len(methods)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(methods), len(tasks), squeeze=False))
    norm = Normalize(-1.0, 1.0)
    lines = None
    for i, method in enumerate(methods):
        for j, task in enumerate(tasks):
            ax = axes[i, j]
            ax.set_title(f"{method_label(method)}, {task}", fontsize=9)
            ax.set_aspect("equal")
            if (method, task) not in runs:
                ax.text(0.5, 0.5, NOT_TRAINED, transform=ax.transAxes, ha="center",
                        color="0.4")
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            ep, pts, obstacles = runs[(method, task)]
            for o in obstacles:
                ax.add_patch(Circle(o, OBSTACLE_DIAMETER / 2, color="0.8", lw=0))
            head = ep.trace["head"]
            p1 = ep.trace["p_e"][:, 0] - ep.trace["p_f"][:, 0]
            seg = np.stack([head[:-1], head[1:]], axis=1)
            lines = LineCollection(seg, cmap="coolwarm", norm=norm, lw=2)
            lines.set_array(p1[1:])
            ax.add_collection(lines)
            ax.plot(pts[:, 0], pts[:, 1], "k--", lw=0.6)
            ax.plot(pts[1:, 0], pts[1:, 1], "g*", ms=11)
            ax.plot(*pts[0], "ko", ms=5)
            span = np.concatenate([pts, head])
            lo, hi = span.min(axis=0) - 0.15, span.max(axis=0) + 0.15
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_xlabel("x [m]", fontsize=8)
            ax.set_ylabel("y [m]", fontsize=8)
    if lines is not None:
        fig.colorbar(lines, ax=axes, label="L1 reactive command p_1 = p^e_1 - p^f_1", shrink=0.6)
    return save_figure(fig, path)


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment waypoints`` with its effective settings; returns the exit code."""
    res = run_waypoints(args.out, quick=args.quick, **settings)
    # one seed: the runs themselves; more: the per-method summary
    print(format_rows(res["rows"] if settings["trials"] == 1 else res["summary"]))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment waypoints``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help="methods to run")
    p.add_argument("--tasks", nargs="+", choices=TASKS, help="waypoint figures")
    p.add_argument("--size", type=positive_float, help="side of the figure [m]")
    p.add_argument("--c", type=finite_float, help="free-response input c of the CPG")
    p.add_argument("--max-steps", type=positive_int, help="control steps per run")
    p.add_argument("--cans", choices=CANS,
                   help="dense: the can grid of the paper's figure; none: free space")
    p.add_argument("--trials", type=positive_int,
                   help="seeds per method and task (seed .. seed + trials - 1)")
    p.add_argument("--workers", type=positive_int, help="parallel worker processes")
    add_policy_run_argument(p)
    add_dr_argument(p)
