"""Maze demo of a trained controller (default AF-local, the ``snake demo`` main job).

Runs one seeded ``snake/ContactMaze-v0`` trial headless with the shipped policy, prints
whether the goal was reached and when, and writes

* ``maze_<method>.gif`` -- top-down animation (PyBullet's tiny renderer, 480x360), frames
  labelled with time, method, seed and outcome, the last one (the goal reached, or the
  failure) held for 2 s,
* ``maze_<method>.png`` -- the head trajectory over the maze, coloured by the reactive
  signal of link L1, ``p_1^e - p_1^f`` (the sensory feedback the reflex or R2 sends to
  the first oscillator; 0 without contact), like the paper's waypoint figures.

The trial follows :mod:`snake.training.evaluate` (the first goal).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from snake.control.controllers import load_controller
from snake.control.episodes import run_episode
from snake.control.viewer import VIDEO_SIZE, EpisodeViewer

log = logging.getLogger(__name__)

__all__ = ["GIF_SIZE", "run_maze_demo", "write_trajectory_figure"]

#: Frame size [px] of the demo's GIF without ``--mp4`` (with it, the video's size).
GIF_SIZE = (480, 360)


def write_trajectory_figure(path: Path, head: np.ndarray, signal: np.ndarray,
                            obstacles: np.ndarray, radius: float, goal: np.ndarray,
                            accept_radius: float, title: str) -> Path:
    """Head path coloured by the L1 reactive signal, with the obstacles and the goal.

    Parameters
    ----------
    path : Path
        PNG to write.
    head : numpy.ndarray, shape (T, 2)
        Head positions [m].
    signal : numpy.ndarray, shape (T,)
        ``p_1^e - p_1^f`` at each step (in [-1, 1]).
    obstacles : numpy.ndarray, shape (M, 2)
    radius : float
        Obstacle radius [m].
    goal : numpy.ndarray, shape (2,)
    accept_radius : float
    title : str
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(7, 6), dpi=110)
    for c in obstacles:
        ax.add_patch(plt.Circle(c, radius, color="0.55"))
    ax.add_patch(plt.Circle(goal, accept_radius, color="tab:green", alpha=0.3))
    ax.plot(*goal, marker="*", color="tab:green", ms=14, label="goal")
    seg = np.stack([head[:-1], head[1:]], axis=1)
    lc = LineCollection(seg, cmap="coolwarm", norm=plt.Normalize(-1.0, 1.0), linewidths=2.2)
    lc.set_array(0.5 * (signal[:-1] + signal[1:]))
    ax.add_collection(lc)
    ax.plot(*head[0], "ko", ms=6, label="start")
    fig.colorbar(lc, ax=ax, label=r"L1 reactive signal $p_1^e - p_1^f$")
    pts = np.vstack([head, goal[None], obstacles]) if obstacles.size else np.vstack([head, goal])
    lo, hi = pts.min(0) - 0.2, pts.max(0) + 0.2
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def run_maze_demo(out: str | Path, method: str = "af-local", seed: int = 0,
                  max_steps: int = 3000, frame_every: int = 3, gif: bool = True,
                  gui: bool = False, speed: float = 1.0, rerun: str | Path | None = None,
                  mp4: str | Path | None = None) -> dict:
    """Run one maze trial of ``method`` and write the GIF and trajectory PNG.

    Parameters
    ----------
    out : str or Path
        Output directory (created).
    method : str
        A method of :data:`snake.control.controllers.METHODS`.
    seed : int
        Seed of the maze, start pose and domain randomization.
    max_steps : int
        Step limit (3000 = 60 s).
    frame_every : int
        Control steps between GIF / MP4 frames (3 at 30 Hz: 10 frames per second, played
        at real time).
    gif : bool
        Write the GIF (rendering is the slow part).
    gui : bool
        Watch in the PyBullet GUI, paced to real time (``speed`` x).
    speed : float
    rerun : str or Path, optional
        ``"live"`` or an ``.rrd`` path (:class:`snake.control.viewer.EpisodeViewer`).
    mp4 : str or Path, optional
        Also write the frames as this MP4 (at :data:`snake.control.viewer.VIDEO_SIZE`).

    Returns
    -------
    dict
        ``success`` (bool), ``outcome``, ``time`` [s], ``contact_steps`` (steps with
        feedback on L1), ``png``, ``gif`` and ``mp4`` paths.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctrl = load_controller(method)
    video = gif or mp4 is not None
    extra: dict = {"gui": True} if gui else {}
    if video:
        extra["render_mode"] = "rgb_array"
        extra["render_size"] = VIDEO_SIZE if mp4 is not None else GIF_SIZE
    env = ctrl.make_env("maze", **extra)
    base = env.unwrapped
    viewer = EpisodeViewer(env, method, pace=gui, speed=speed, rerun=rerun, video=video,
                           frame_every=frame_every)
    try:
        heads, signal, goal = [], [], []

        def start(info: dict) -> None:
            goal.append(info["goal"].copy())
            heads.append(base.head.copy())
            signal.append(0.0)
            viewer.on_reset(info)

        def record(info: dict, reward: float) -> None:
            heads.append(base.head.copy())
            signal.append(float(info["feedback_p_e"][0] - info["feedback_p_f"][0]))
            viewer.on_step(info, reward)

        viewer.start(seed)
        ep = run_episode(env, ctrl, seed, max_steps, until="goal", on_reset=start,
                         on_step=record)
        outcome, info, goal = ep.outcome, ep.info, goal[0]
        viewer.end(outcome, float(info["time"]))
        obstacles = np.asarray(base.sim.obstacles.centers)
        radius = float(base.sim.obstacles.radius)
        accept = base.config.reward.accept_radius
        t = float(info["time"])
        gif_path = viewer.save(out / f"maze_{method}.gif") if gif else None
        mp4_path = viewer.save(mp4) if mp4 is not None else None
    finally:
        viewer.close()
        env.close()
    sig = np.asarray(signal)
    title = (f"{method}, seed {seed}: {'reached the goal' if outcome == 'success' else outcome}"
             f" at {t:.1f} s")
    png = write_trajectory_figure(out / f"maze_{method}.png", np.asarray(heads), sig,
                                  obstacles, radius, goal, accept, title)
    return {"method": method, "seed": seed, "success": outcome == "success",
            "outcome": outcome, "time": t, "contact_steps": int(np.count_nonzero(sig)),
            "png": png, "gif": gif_path, "mp4": mp4_path}
