"""Watching episodes: PyBullet GUI at real time, Rerun logs, labelled MP4 / GIF frames.

An :class:`EpisodeViewer` hooks into :func:`snake.control.episodes.run_episode` (its
``on_reset`` / ``on_step``) for one controller's env, and does any of

* ``pace``: keep the episode at real time (``speed`` x) -- the PyBullet GUI (``gui=True``
  env) would otherwise run as fast as the physics allows; the GUI camera follows the robot;
* ``rerun``: log the robot (body centres and outline), the cans, the goal, the touched
  sensors, the contact ``N`` per body and per link the feedback ``p_e, p_f``, the CPG
  output ``z`` and the tonic inputs ``u_e, u_f`` on the ``sim_time`` timeline, to a live
  Rerun viewer (``"live"``) or an ``.rrd`` file (the ``rerun`` extra: ``pip install ".[rerun]"``);
* ``video``: collect top-down frames, each labelled with the time, the method, the seed
  and the outcome so far; a trial's last frame shows its goal (not the next one the env
  has drawn) and its outcome, and is held for ``hold_s``; :meth:`save` writes GIF or MP4.

The episode itself is untouched: a viewed trial has the outcome of an unviewed one.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np

from snake.envs.rendering import label_frame, save_animation
from snake.install_hint import missing_extra_message

log = logging.getLogger(__name__)

__all__ = ["VIDEO_SIZE", "EpisodeViewer", "RealTimePacer"]

#: Frame size [px] of ``--mp4`` videos.
VIDEO_SIZE = (640, 480)


class RealTimePacer:
    """Sleep so that ``sim_time`` [s] never runs ahead of the wall clock x ``speed``.

    Parameters
    ----------
    speed : float
        Simulated seconds per wall-clock second (1: real time).
    """

    def __init__(self, speed: float = 1.0) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.speed = float(speed)
        self.start()

    def start(self, sim_time: float = 0.0) -> None:
        """Anchor: ``sim_time`` is now."""
        self._t0 = time.monotonic() - sim_time / self.speed

    def wait(self, sim_time: float) -> float:
        """Sleep until the wall clock reaches ``sim_time``; returns the time slept [s]."""
        ahead = self._t0 + sim_time / self.speed - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
            return ahead
        return 0.0


class EpisodeViewer:
    """Pacing, Rerun logging and video frames of the episodes of one env.

    Parameters
    ----------
    env : gymnasium.Env
        The controller's env (``Controller.make_env``; ``gui=True`` for the GUI).
    method : str
        Shown on the frames and in the Rerun recording.
    pace : bool
        Keep each episode at real time (for the GUI).
    speed : float
        Real-time factor of ``pace``.
    rerun : str or Path, optional
        ``"live"``: spawn the Rerun viewer; a path: write that ``.rrd`` file.
    video : bool
        Collect labelled frames (for :meth:`save`).
    frame_every : int
        Control steps between frames (5 at 50 Hz: 10 frames per simulated second).
    hold_s : float
        Seconds each trial's last frame is held in the video.
    """

    def __init__(self, env, method: str, *, pace: bool = False, speed: float = 1.0,
                 rerun: str | Path | None = None, video: bool = False, frame_every: int = 5,
                 hold_s: float = 2.0) -> None:
        self.env = env
        self.base = env.unwrapped
        self.method = method
        self.pacer = RealTimePacer(speed) if pace else None
        self.video = video
        self.frame_every = max(1, int(frame_every))
        self.fps = 1.0 / (self.base.config.sim.control_dt * self.frame_every)
        self.hold_s = float(hold_s)
        self.frames: list[np.ndarray] = []
        self.rec = _open_rerun(rerun, method) if rerun is not None else None
        self.seed: int | None = None
        self._steps = 0
        self._total_steps = 0
        self._goal = np.zeros(2)
        self._outcome = "running"

    # ------------------------------------------------------------------ hooks
    def start(self, seed: int) -> None:
        """Before ``run_episode`` of trial ``seed``."""
        self.seed = int(seed)

    def on_reset(self, info: dict) -> None:
        """``run_episode``'s ``on_reset``."""
        self._steps = 0
        self._goal = np.asarray(info["goal"], float).copy()
        self._outcome = "running"
        if self.pacer is not None:
            self.pacer.start(float(info["time"]))
        if self.rec is not None:
            self._log_world(info)
            self._log_step(info)
        if self.video:
            self.frames.append(self._frame(float(info["time"])))

    def on_step(self, info: dict, reward: float) -> None:
        """``run_episode``'s ``on_step``."""
        self._steps += 1
        self._total_steps += 1
        t = float(info["time"])
        if self._outcome == "running" and (info["success"] or info["failure"] is not None):
            self._outcome = "success" if info["success"] else str(info["failure"])
        if self.rec is not None:
            self._log_step(info)
        if self.video and self._steps % self.frame_every == 0:
            self.frames.append(self._frame(t))
        if self.pacer is not None:
            if self.base.gui and self._steps % 10 == 0:
                self._follow_camera()
            self.pacer.wait(t)

    def end(self, outcome: str, sim_time: float) -> None:
        """After the trial: its final, held frame (its own goal, its outcome)."""
        self._outcome = outcome
        if self.rec is not None:
            import rerun as rr

            self.rec.set_time("sim_time", duration=sim_time)
            self.rec.log("events", rr.TextLog(f"{self.method} seed {self.seed}: {outcome} "
                                              f"at {sim_time:.2f} s"))
        if self.video:
            last = self._frame(sim_time, goal=self._goal)
            self.frames.extend([last] * max(1, round(self.hold_s * self.fps)))

    # ---------------------------------------------------------------- outputs
    def save(self, path: str | Path) -> Path:
        """Write the collected frames as GIF or MP4 (by suffix)."""
        return save_animation(self.frames, path, fps=self.fps)

    def close(self) -> None:
        """Flush and close the Rerun recording."""
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None

    # ---------------------------------------------------------------- helpers
    def _frame(self, t: float, goal: np.ndarray | None = None) -> np.ndarray:
        img = self.base.render_frame(goal)
        seed = "" if self.seed is None else f"  seed {self.seed}"
        return label_frame(img, [f"t = {t:5.1f} s", f"{self.method}{seed}", self._outcome])

    def _follow_camera(self) -> None:
        com, _ = self.base.sim.robot.com()
        self.base.sim.client.resetDebugVisualizerCamera(
            cameraDistance=1.2, cameraYaw=0.0, cameraPitch=-70.0,
            cameraTargetPosition=[float(com[0]), float(com[1]), 0.0])

    def _log_world(self, info: dict) -> None:
        import rerun as rr

        rec, sim = self.rec, self.base.sim
        rec.set_time("sim_time", duration=float(info["time"]))
        rec.set_time("step", sequence=self._total_steps)
        centers = np.asarray(sim.obstacles.centers, float).reshape(-1, 2)
        rec.log("world/cans", rr.Points2D(centers, radii=float(sim.obstacles.radius),
                                          colors=[140, 140, 140]))

    def _log_step(self, info: dict) -> None:
        import rerun as rr

        rec, base = self.rec, self.base
        rec.set_time("sim_time", duration=float(info["time"]))
        rec.set_time("step", sequence=self._total_steps)
        st = base.sim.robot.state
        pos = np.asarray(st.pos, float)
        rec.log("world/goal", rr.Points2D([np.asarray(info["goal"], float)],
                                          radii=float(base.config.reward.accept_radius),
                                          colors=[40, 200, 60]))
        rec.log("world/robot/spine", rr.LineStrips2D([pos], colors=[30, 90, 200]))
        rec.log("world/robot/bodies", rr.Points2D(pos, radii=0.02, colors=[30, 90, 200],
                                                  labels=[f"B{i + 1}" for i in range(len(pos))]))
        touched = _touched_points(base, st)
        rec.log("world/robot/contacts", rr.Points2D(touched, radii=0.012, colors=[230, 40, 40]))
        series = {"contact/N": info["contact"], "cpg/z": info["cpg_output"]}
        if "feedback_p_e" in info:
            series["feedback/p_e"] = info["feedback_p_e"]
            series["feedback/p_f"] = info["feedback_p_f"]
        act = base.actuator
        if getattr(act, "u_e", None) is not None:
            series["tonic/u_e"] = act.u_e
            series["tonic/u_f"] = act.u_f
        for name, values in series.items():
            part = "B" if name == "contact/N" else "L"  # N is per body, the rest per link
            for i, v in enumerate(np.asarray(values, float).reshape(-1)):
                rec.log(f"{name}/{part}{i + 1}", rr.Scalars([float(v)]))


def _touched_points(base, st) -> np.ndarray:
    """Ground positions of the sensors that read a force, shape (k, 2) [m].

    Body B1 carries sensors 0 and 1 of each side, body B``k`` sensor ``k`` (as the
    tactile layout of :mod:`snake.sim.sensors`); a point sits on the body's side.
    """
    half = 0.5 * float(base.sim.physics.robot.body_width)
    pts = []
    for side, reading in ((1.0, base.sim.tactile.left), (-1.0, base.sim.tactile.right)):
        for j, f in enumerate(np.asarray(reading, float).reshape(-1)):
            if f > 0:
                b = 0 if j < 2 else j - 1
                pts.append(st.pos[b] + side * half * st.left[b])
    return np.asarray(pts, float).reshape(-1, 2)


def _open_rerun(target: str | Path, method: str):
    """A Rerun recording to the live viewer (``"live"``) or to an ``.rrd`` file."""
    try:
        import rerun as rr
    except ImportError:
        raise ValueError(missing_extra_message("--rerun", "rerun-sdk", "rerun")) from None
    rec = rr.RecordingStream("snake", make_default=False)
    if str(target) == "live":
        rec.spawn()
    else:
        path = Path(target)
        if path.suffix != ".rrd":
            raise ValueError(f"--rerun writes an .rrd file, got {path}")
        rec.save(path)
    rec.send_recording_name(method)
    return rec
