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

Outputs in ``--out``: ``waypoints.csv`` (per task and method: targets reached, time,
failures, path length), ``waypoints_paths.png`` (head paths coloured by the link-1
reactive command ``p_1 = p_1^e - p_1^f``).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from snake.argtypes import finite_float, positive_float, positive_int
from snake.control.controllers import METHODS
from snake.envs.contact_maze import ContactMazeEnv
from snake.experiments.config import add_config_arguments, config_command, settle
from snake.experiments.runner import (
    NOT_TRAINED,
    add_common_args,
    format_rows,
    load_method,
    make_task_env,
    method_label,
    run_episode,
    save_figure,
    task_step_limit,
    write_csv,
)
from snake.sim.world import OBSTACLE_DIAMETER, clipped_noise

log = logging.getLogger(__name__)

__all__ = ["CANS", "COLUMNS", "DenseWaypointEnv", "add_parser", "dense_obstacles", "run_waypoints"]

COLUMNS = ("task", "method", "seed", "status", "targets", "targets_reached", "completed",
           "time_s", "n_failures", "path_length_m", "contact_fraction", "n_obstacles")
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


def run_waypoints(out: str | Path, seed: int | None = None, quick: bool = False,
                  methods: Sequence[str] | None = None, tasks: Sequence[str] | None = None,
                  size: float | None = None, c: float | None = None,
                  max_steps: int | None = None, cans: str | None = None) -> dict:
    """Run each method on each waypoint task (seed ``seed``) and write CSV and figure.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, methods, tasks, size, c, max_steps : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/
        waypoints.yml``): ``seed`` of the figure's orientation, the can grid and the
        controller; ``size`` the side of the square / triangle [m]; ``c`` the CPG's
        free-response input; ``max_steps`` null is the task's 120 s; ``cans``
        ``"dense"`` (:class:`DenseWaypointEnv`) or ``"none"`` (the obstacle-free figure).
    quick : bool
        The config's ``quick`` values (150 control steps per run).

    Returns
    -------
    dict
        ``{"rows": [row, ...], "files": [path, ...]}``.
    """
    out = Path(out)
    if cans is not None and cans not in CANS:  # before settle writes <out>/config.yml
        raise ValueError(f"cans must be one of {CANS}, got {cans!r}")
    settings = settle("waypoints", quick, {"seed": seed, "methods": methods, "tasks": tasks,
                                            "size": size, "c": c, "max_steps": max_steps,
                                            "cans": cans}, out)
    seed, methods, tasks, size, c = (settings[k] for k in
                                     ("seed", "methods", "tasks", "size", "c"))
    env_cls = DenseWaypointEnv if settings["cans"] == "dense" else ContactMazeEnv
    max_steps = settings["max_steps"] or task_step_limit("square")
    rows, runs = [], {}
    for method in methods:
        ctrl = load_method(method)
        for task in tasks:
            if ctrl is None:
                rows.append({"task": task, "method": method, "seed": seed,
                             "status": NOT_TRAINED})
                continue
            env = make_task_env(ctrl, task, env_cls=env_cls, waypoint_size=size, c=float(c))
            try:
                ep = run_episode(ctrl, env, seed, max_steps, record=True,
                                 stop_on_success=False)
                pts = env.waypoints.copy()
                obstacles = np.asarray(env.sim.obstacles.centers, float).reshape(-1, 2)
            finally:
                env.close()
            targets = len(pts) - 1
            reached = min(ep.n_success, targets)
            head = ep.trace["head"]
            row = {"task": task, "method": method, "seed": seed, "status": "ok",
                   "targets": targets, "targets_reached": reached,
                   "completed": reached == targets, "time_s": ep.time,
                   "n_failures": ep.n_failure,
                   "path_length_m": float(np.linalg.norm(np.diff(head, axis=0), axis=1).sum()),
                   "contact_fraction": ep.contact_fraction, "n_obstacles": len(obstacles)}
            rows.append(row)
            runs[(method, task)] = (ep, pts, obstacles)
            log.info("waypoints %s %s: %d/%d targets in %.1f s (%d failures, %d cans)",
                     task, method, reached, targets, ep.time, ep.n_failure, len(obstacles))
    files = [write_csv(out / "waypoints.csv", rows, COLUMNS),
             write_paths_figure(runs, methods, tasks, out / "waypoints_paths.png")]
    return {"rows": rows, "files": files}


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


def _run(args: argparse.Namespace, settings: dict) -> int:
    res = run_waypoints(args.out, quick=args.quick, **settings)
    print(format_rows(res["rows"]))
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``snake experiment waypoints``."""
    p = sub.add_parser("waypoints", help="square / triangle targets in a dense can array",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_args(p, "waypoints")
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help="methods to run")
    p.add_argument("--tasks", nargs="+", choices=TASKS, help="waypoint figures")
    p.add_argument("--size", type=positive_float, help="side of the figure [m]")
    p.add_argument("--c", type=finite_float, help="free-response input c of the CPG")
    p.add_argument("--max-steps", type=positive_int, help="control steps per run")
    p.add_argument("--cans", choices=CANS,
                   help="dense: the can grid of the paper's figure; none: free space")
    add_config_arguments(p, "waypoints")
    p.set_defaults(func=config_command(p, "waypoints", _run))
