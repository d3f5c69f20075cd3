"""Host-side observers: where C1's 8 values come from at each host period.

* :class:`SimObserver` -- the simulator's ground truth of a ``--robot sim`` run without a
  camera, computed by the envs' own functions (:mod:`snake.observation`).
* :class:`CameraObserver` -- the camera tracker (:mod:`snake.hw.tracking`) in a thread;
  its C1 vector is used only while ``ChainState.valid`` and fresh.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence

import numpy as np

from snake.hw.tracking import CameraCalibration, CameraSource, FloorProjector, MarkerLayout, Tracker
from snake.observation import HeadingErrorRate, c1_vector, chain_goal_state

log = logging.getLogger(__name__)

__all__ = ["CameraObserver", "SimObserver", "load_camera"]


class SimObserver:
    """C1 observation from the simulator's ground truth, as ``snake.envs.base`` builds it.

    Parameters
    ----------
    sim : snake.sim.SnakeSimulator
    goal : sequence of 2 float
        Goal position [m].
    """

    def __init__(self, sim, goal: Sequence[float]) -> None:
        self.sim = sim
        self.goal = np.asarray(goal, float)
        self._rate = HeadingErrorRate()
        self._t: float | None = None

    def observe(self) -> np.ndarray:
        """``[rho_g, v_g, theta_g, dtheta_g/dt, kappa_1..4]``; the rate is differenced."""
        robot = self.sim.robot
        st = robot.state
        com, com_vel = robot.com()
        _, dyn = chain_goal_state(st.pos[0], st.vel[0], com, com_vel, self.goal)
        t = float(self.sim.time)
        rate = self._rate.update(float(dyn[2]), 0.0 if self._t is None else t - self._t)
        self._t = t
        return c1_vector(np.r_[dyn, rate], robot.curvatures())


class CameraObserver:
    """Runs the tracker on camera frames in a thread, as fast as frames come.

    Parameters
    ----------
    source : int or str
        Camera index / device or a video file (played back at its own frame rate when
        ``pace`` is True).
    projector : snake.hw.tracking.FloorProjector
    layout : snake.hw.tracking.MarkerLayout
    pace : bool
        For video files: release frames at their timestamps (real-time playback); False
        processes them as fast as possible.
    max_age : float
        An observation older than this (wall clock) [s] is not used.
    max_seconds : float
        The thread stops by itself after this long [s].
    """

    def __init__(self, source, projector, layout, pace: bool = True, max_age: float = 0.5,
                 max_seconds: float = 3600.0) -> None:
        self.camera = CameraSource(source)
        self.tracker = Tracker(projector, layout)
        self.pace = pace and self.camera.is_file
        self.max_age = float(max_age)
        self.max_seconds = float(max_seconds)
        self.frames = 0
        self.valid_frames = 0
        self.errors = 0
        self.proc_s = 0.0
        self.first_t: float | None = None
        self.last_t: float | None = None
        self.ended = False
        self._lock = threading.Lock()
        self._latest: tuple[float, object] | None = None  # (wall time, ChainState)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)

    def start(self) -> CameraObserver:
        """Start the capture thread."""
        self._thread.start()
        return self

    def _run(self) -> None:
        t0 = time.monotonic()
        video_t0: float | None = None
        while not self._stop.is_set() and time.monotonic() - t0 < self.max_seconds:
            frame, ts = self.camera.read()
            if frame is None:
                self.ended = True
                break
            if self.pace:
                video_t0 = ts if video_t0 is None else video_t0
                wait = (ts - video_t0) - (time.monotonic() - t0)
                if wait > 0 and self._stop.wait(wait):
                    break
            start = time.monotonic()
            try:
                res = self.tracker.process(frame, ts)
            except Exception as err:  # a broken frame must not kill the loop
                self.errors += 1
                log.debug("tracker failed on a frame: %s", err)
                continue
            now = time.monotonic()
            self.proc_s += now - start
            with self._lock:
                self.frames += 1
                self.valid_frames += int(res.state.valid)
                self._latest = (now, res.state)
                self.first_t = now if self.first_t is None else self.first_t
                self.last_t = now

    def observation(self) -> np.ndarray | None:
        """Latest C1 vector if its state is valid and fresh, else None."""
        with self._lock:
            latest = self._latest
        if latest is None:
            return None
        wall, state = latest
        if not state.valid or time.monotonic() - wall > self.max_age:
            return None
        obs = self.tracker.c1_observation(state)
        return obs if np.all(np.isfinite(obs)) else None

    def stats(self) -> dict:
        """Frames, valid frames, achieved rate [Hz] and mean processing time [ms]."""
        span = (self.last_t - self.first_t) if self.frames > 1 else float("nan")
        return {"frames": self.frames, "valid_frames": self.valid_frames,
                "rate_hz": (self.frames - 1) / span if self.frames > 1 and span > 0
                else float("nan"),
                "proc_ms": 1e3 * self.proc_s / self.frames if self.frames else float("nan"),
                "errors": self.errors, "ended": self.ended}

    def close(self) -> None:
        """Stop the thread and release the camera."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self.camera.close()


def load_camera(source, calib_path, floor_pose_path, layout_path=None, **kwargs) -> CameraObserver:
    """A :class:`CameraObserver` from the calibration files of ``docs/tracking.md``.

    Parameters
    ----------
    source : str
        Camera index (``"0"``), device path or video file.
    calib_path, floor_pose_path : path
        ``CameraCalibration.to_json`` and ``FloorProjector.to_json`` files.
    layout_path : path, optional
        ``MarkerLayout.to_json`` file (default layout otherwise).
    """
    calib = CameraCalibration.from_json(calib_path)
    projector = FloorProjector.from_json(floor_pose_path, calib)
    layout = MarkerLayout.from_json(layout_path) if layout_path else MarkerLayout()
    src: int | str = int(source) if str(source).isdigit() else str(source)
    return CameraObserver(src, projector, layout, **kwargs)
