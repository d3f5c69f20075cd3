"""Locomotion metrics of a recorded run: speed, turning radius, U-turn width, body wave.

The same functions score a simulated trial and a robot run recorded by an overhead
camera (:mod:`snake.experiments.envelope`), so that simulator and robot sit in one
table. Input is a :class:`Trajectory`: body positions over time and, where the recording
has them (a camera's markers, the simulator), the bodies' headings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Number of rigid bodies B1..B5 in a trajectory.
N_BODIES = 5


@dataclass(frozen=True)
class Trajectory:
    """Planar positions of the rigid bodies over one trial.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing.
    body_xy : ndarray, shape (T, 5, 2)
        Positions of B1 (head) .. B5 (tail) [m].
    body_yaw : ndarray, shape (T, 5), optional
        Headings of B1..B5 (forward axis, CCW from +x) [rad], if recorded.
    """

    t: np.ndarray
    body_xy: np.ndarray
    body_yaw: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        xy = np.asarray(self.body_xy, dtype=float)
        if t.ndim != 1 or len(t) < 3:
            raise ValueError(f"t must be 1-D with >= 3 samples, got shape {t.shape}")
        if xy.shape != (len(t), N_BODIES, 2):
            raise ValueError(f"body_xy must have shape ({len(t)}, 5, 2), got {xy.shape}")
        if not (np.isfinite(t).all() and np.isfinite(xy).all()):
            raise ValueError("trajectory holds NaN or inf")
        if not (np.diff(t) > 0).all():
            raise ValueError("t must be strictly increasing")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "body_xy", xy)
        if self.body_yaw is not None:
            yaw = np.asarray(self.body_yaw, dtype=float)
            if yaw.shape != (len(t), N_BODIES):
                raise ValueError(f"body_yaw must have shape ({len(t)}, 5), got {yaw.shape}")
            if not np.isfinite(yaw).all():
                raise ValueError("trajectory holds NaN or inf")
            object.__setattr__(self, "body_yaw", yaw)

    @property
    def com(self) -> np.ndarray:
        """Unweighted mean of the five bodies [m], shape (T, 2) (what a camera sees)."""
        return self.body_xy.mean(axis=1)

    @property
    def heading(self) -> np.ndarray:
        """Unwrapped heading of the line COM -> head [rad], shape (T,)."""
        d = self.body_xy[:, 0] - self.com
        return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))

    @property
    def link_angles(self) -> np.ndarray:
        """Bend of L1..L4 from the bodies' headings [rad], shape (T, 4).

        ``wrap(yaw_{i+1} - yaw_i)``, the sum of the link's sub-joint angles in the simulator
        (positive: the left chamber inflated). Needs :attr:`body_yaw`.
        """
        if self.body_yaw is None:
            raise ValueError("the trajectory has no body headings")
        return np.angle(np.exp(1j * np.diff(self.body_yaw, axis=1)))

    def after(self, t0: float) -> Trajectory:
        """The part at and after time ``t0`` [s] (settling transients cut off)."""
        keep = self.t >= t0
        if keep.sum() < 3:
            raise ValueError(f"fewer than 3 samples after t = {t0} s")
        yaw = None if self.body_yaw is None else self.body_yaw[keep]
        return Trajectory(self.t[keep], self.body_xy[keep], yaw)


def _window(traj: Trajectory, period: float) -> int:
    """Samples in one gait period (at least 1)."""
    dt = float(np.median(np.diff(traj.t)))
    return max(1, round(period / dt))


def smoothed_com(traj: Trajectory, period: float) -> np.ndarray:
    """COM path averaged over one gait period (the undulation removed) [m], shape (T', 2).

    A centred moving average; T' = T - window + 1.
    """
    w = _window(traj, period)
    com = traj.com
    if w >= len(com):
        raise ValueError(f"trajectory shorter than one gait period ({period} s)")
    kernel = np.ones(w) / w
    return np.stack([np.convolve(com[:, k], kernel, mode="valid") for k in range(2)], axis=1)


def mean_speed(traj: Trajectory, period: float) -> float:
    """Speed along the smoothed COM path [m/s] (the undulation's sideways sway excluded)."""
    path = smoothed_com(traj, period)
    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    duration = (len(path) - 1) * float(np.median(np.diff(traj.t)))
    return length / duration if duration > 0 else 0.0


def turn_radius(traj: Trajectory, period: float) -> float:
    """Mean radius of the smoothed COM path [m]: path length over total heading change.

    The heading is the direction of the smoothed path. Returns ``inf`` for a path
    that turns by less than 5 degrees.
    """
    path = smoothed_com(traj, period)
    step = np.diff(path, axis=0)
    length = float(np.sum(np.hypot(*step.T)))
    moving = np.hypot(*step.T) > 1e-6
    if moving.sum() < 2:
        return float("inf")
    direction = np.unwrap(np.arctan2(step[moving, 1], step[moving, 0]))
    turned = abs(float(direction[-1] - direction[0]))
    return length / turned if turned > np.deg2rad(5.0) else float("inf")


def uturn_width(traj: Trajectory, body_width: float) -> tuple[float, float]:
    """Width of the strip a 180 degree heading change needs [m], and the time it took [s].

    The strip runs along the initial heading (COM -> head at the first sample); its width is
    the extent of every body across that direction up to the moment the heading has turned
    by pi, plus one body width. Returns ``(inf, inf)`` if the heading never turns by pi.
    """
    h = traj.heading
    turned = np.abs(h - h[0])
    done = np.flatnonzero(turned >= np.pi)
    if len(done) == 0:
        return float("inf"), float("inf")
    k = int(done[0]) + 1
    left = np.array([-np.sin(h[0]), np.cos(h[0])])
    across = traj.body_xy[:k] @ left
    width = float(across.max() - across.min()) + body_width
    return width, float(traj.t[k - 1] - traj.t[0])


def body_wave(traj: Trajectory, period: float) -> tuple[float, float]:
    """Amplitude and wavelength of the head's undulation [m].

    Amplitude: half the peak-to-peak (5th to 95th percentile) of the head's offset across
    the smoothed COM path. Wavelength: distance travelled along that path in one gait
    period (the path wavelength).
    """
    path = smoothed_com(traj, period)
    w = _window(traj, period)
    lo = (w - 1) // 2
    head = traj.body_xy[lo:lo + len(path), 0]
    step = np.gradient(path, axis=0)
    norm = np.hypot(*step.T)
    ok = norm > 1e-9
    if ok.sum() < 3:
        return 0.0, 0.0
    left = np.stack([-step[ok, 1], step[ok, 0]], axis=1) / norm[ok, None]
    offset = np.einsum("ij,ij->i", head[ok] - path[ok], left)
    p5, p95 = np.percentile(offset, [5, 95])
    return 0.5 * float(p95 - p5), mean_speed(traj, period) * period


def gait_period(signal: np.ndarray, dt: float) -> float:
    """Dominant period of an oscillating signal [s] (FFT peak, mean removed).

    Parameters
    ----------
    signal : ndarray, shape (T,)
        E.g. a link angle or a CPG output.
    dt : float
        Sample period [s].
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    if len(x) < 8 or not np.any(x):
        raise ValueError("need an oscillating signal of >= 8 samples")
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    freq = np.fft.rfftfreq(len(x), dt)
    k = 1 + int(np.argmax(spec[1:]))
    return 1.0 / float(freq[k])
