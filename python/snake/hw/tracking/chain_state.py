"""5-body chain state from per-frame marker poses, and the controllers' observation vectors.

No OpenCV here: the estimator takes floor-frame marker measurements, filters them, holds
occluded bodies, and the observation builders turn the resulting state into the vectors C1
(8 values) and R2 (19 values) observe.

Conventions (shared with :mod:`snake.sim.robot`)
------------------------------------------------
* Headings ``phi_k`` of B1..B5: angle of the body's forward axis, rad, CCW from floor ``+x``.
* Link curvature ``kappa_i = wrap(phi_{i+1} - phi_i) / link_length`` (rad/m), ``i = 1..4``:
  the relative heading of the tail-side body with respect to the head-side body over the
  link arc length, positive when the head-side body is turned to the right of the tail-side
  one (left chamber inflated).  For a constant-curvature link this is exactly its curvature;
  the sim sums the sub-joint angles of the link, which is the same angle.
* The math (curvatures, goal-relative state, the C1 / R2 vectors) is
  :mod:`snake.observation`, shared with ``snake.envs.base``; this module
  re-exports ``link_curvatures`` and ``goal_relative_state`` under their old names.
* Goal-relative state, defined as in ``snake.envs.base`` (``_update_kinematics``): with the
  head centre ``p`` (B1), the mass-weighted centre ``c`` of the bodies, the robot heading
  ``phi = atan2(p - c)`` and the goal ``g``: ``rho_g = |g - p|`` (m), ``v_g = dc/dt .
  (g - p) / rho_g`` (m/s, COM speed towards the goal), ``theta_g = wrap(atan2(g - p) - phi)``
  (rad, > 0 with the goal to the left) and ``dtheta_g/dt = ((g - p) x (dg/dt - dp/dt)) /
  rho_g^2 - dphi/dt`` (rad/s).  The env differences ``theta_g`` over one control step; here
  the rate is computed from the filtered velocities (same quantity without the half-step
  lag).  ``ChainEstimatorConfig.heading_source`` / ``speed_source`` select the head body's
  own heading or velocity instead.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from snake.hw.tracking.filters import ConstantVelocityFilter, wrap_angle
from snake.hw.tracking.layout import NUM_BODIES, NUM_LINKS
from snake.observation import (
    C1_OBS_DIM,
    R2_OBS_DIM,
    c1_vector,
    goal_relative_state,
    link_curvatures,
    r2_vector,
)

log = logging.getLogger(__name__)

@dataclass
class ChainState:
    """Filtered state of the robot and the goal at one camera frame.

    Attributes
    ----------
    time : float
        Frame timestamp, s.
    body_xy : numpy.ndarray, shape (5, 2)
        Body reference points B1..B5, m (NaN until first seen).
    body_velocity : numpy.ndarray, shape (5, 2)
        Body velocities, m/s.
    body_heading : numpy.ndarray, shape (5,)
        Body headings wrapped to [-pi, pi), rad.
    body_heading_rate : numpy.ndarray, shape (5,)
        Heading rates, rad/s.
    body_visible : numpy.ndarray of bool, shape (5,)
        Body measured in this frame.
    body_age : numpy.ndarray, shape (5,)
        Time since the body was last measured, s (inf if never).
    goal_xy : numpy.ndarray, shape (2,)
        Goal position, m (NaN until first seen).
    goal_velocity : numpy.ndarray, shape (2,)
        Goal velocity, m/s.
    goal_visible : bool
        Goal measured in this frame.
    goal_age : float
        Time since the goal was last measured, s.
    curvatures : numpy.ndarray, shape (4,)
        Link curvatures, rad/m.
    valid : bool
        Every body and the goal measured within ``max_hold`` seconds; only then is the
        observation trustworthy.
    """

    time: float
    body_xy: np.ndarray
    body_velocity: np.ndarray
    body_heading: np.ndarray
    body_heading_rate: np.ndarray
    body_visible: np.ndarray
    body_age: np.ndarray
    goal_xy: np.ndarray
    goal_velocity: np.ndarray
    goal_visible: bool
    goal_age: float
    curvatures: np.ndarray
    valid: bool
    flags: list[str] = field(default_factory=list)


@dataclass
class ChainEstimatorConfig:
    """Tuning of :class:`ChainEstimator`.

    Parameters
    ----------
    link_length : float
        Link arc length for the curvature, m (``snake.sim.robot.RobotParams.link_length``).
    position_std : float
        Measurement noise of a marker centre, m (about 0.5 px at 2.5 mm/px).
    heading_std : float
        Measurement noise of a marker heading, rad.
    position_accel_psd : float
        White-acceleration spectral density of positions, (m/s^2)^2 s.  With
        ``position_std`` it sets the filter's time constant ``~ (r / q)^(1/4)``: 0.5 gives
        ~45 ms, a compromise between lag on the gait's ~1 Hz oscillation and velocity noise
        (at 120 Hz, 0.3 mm of position noise alone would make 5 cm/s of differenced
        velocity noise; the filter leaves ~1.5 cm/s).
    heading_accel_psd : float
        Same for headings, (rad/s^2)^2 s; 100 gives ~50 ms (heading noise 0.3 deg would be
        0.9 rad/s differenced; filtered ~0.2 rad/s RMS on a 1 Hz, 0.3 rad swing).
    max_extrapolation : float
        A missed body is extrapolated at constant velocity for this long, s, then held still.
    max_hold : float
        After this long without a measurement a body (or the goal) makes the state invalid, s.
    max_jump : float
        A measurement further than this from the prediction is rejected as a false
        detection, m, unless the track is older than ``max_extrapolation``.
    heading_source : str
        Robot heading: ``"com_to_head"`` (direction from the COM to the head, as the env) or
        ``"head_body"`` (B1's own heading).
    speed_source : str
        Velocity in ``v_g``: ``"com"`` (as the env) or ``"head"``.
    com_weights : tuple of float, length 5
        Weights of B1..B5 for the COM: the mass each body's wheels carry
        (``snake.sim.robot.RobotParams.support_masses``), kg.
    """

    link_length: float = 0.0625
    position_std: float = 0.0015
    heading_std: float = 0.02
    position_accel_psd: float = 0.5
    heading_accel_psd: float = 100.0
    max_extrapolation: float = 0.1
    max_hold: float = 0.5
    max_jump: float = 0.08
    heading_source: str = "com_to_head"
    speed_source: str = "com"
    com_weights: tuple[float, ...] = (0.145, 0.145, 0.145, 0.145, 0.12)

    def __post_init__(self) -> None:
        if self.heading_source not in ("com_to_head", "head_body"):
            raise ValueError(f"heading_source must be 'com_to_head' or 'head_body', "
                             f"got {self.heading_source!r}")
        if self.speed_source not in ("com", "head"):
            raise ValueError(f"speed_source must be 'com' or 'head', got {self.speed_source!r}")


class ChainEstimator:
    """Filters marker measurements into a :class:`ChainState`; never raises on missing data.

    Parameters
    ----------
    config : ChainEstimatorConfig, optional
        Tuning.
    """

    def __init__(self, config: ChainEstimatorConfig | None = None) -> None:
        self.config = config or ChainEstimatorConfig()
        c = self.config
        # channels: x0..x4, y0..y4, phi0..phi4, goal x, goal y
        n = 3 * NUM_BODIES + 2
        psd = np.r_[np.full(2 * NUM_BODIES, c.position_accel_psd),
                    np.full(NUM_BODIES, c.heading_accel_psd),
                    np.full(2, c.position_accel_psd)]
        std = np.r_[np.full(2 * NUM_BODIES, c.position_std), np.full(NUM_BODIES, c.heading_std),
                    np.full(2, c.position_std)]
        angular = np.zeros(n, bool)
        angular[2 * NUM_BODIES:3 * NUM_BODIES] = True
        self.filter = ConstantVelocityFilter(n, psd, std, angular)
        self.last_time: float | None = None
        self.last_seen = np.full(NUM_BODIES + 1, -np.inf)
        self.rejected = 0

    def reset(self) -> None:
        """Forget everything."""
        self.filter.reset()
        self.last_time = None
        self.last_seen[:] = -np.inf

    def update(
        self,
        time: float,
        body_xy: np.ndarray,
        body_heading: np.ndarray,
        goal_xy: np.ndarray | None = None,
    ) -> ChainState:
        """Fuse one frame of measurements.

        Parameters
        ----------
        time : float
            Frame timestamp, s (monotonic; a frame older than the last one is ignored).
        body_xy : numpy.ndarray, shape (5, 2)
            Measured body reference points, m; NaN rows for bodies not seen.
        body_heading : numpy.ndarray, shape (5,)
            Measured headings, rad; NaN for bodies not seen.
        goal_xy : numpy.ndarray, shape (2,), optional
            Measured goal position, m; None or NaN if not seen.

        Returns
        -------
        ChainState
        """
        c = self.config
        f = self.filter
        flags: list[str] = []
        body_xy = np.asarray(body_xy, float).reshape(NUM_BODIES, 2)
        body_heading = np.asarray(body_heading, float).reshape(NUM_BODIES)
        goal = np.full(2, np.nan) if goal_xy is None else np.asarray(goal_xy, float).reshape(2)
        if self.last_time is not None and time < self.last_time:
            flags.append("time went backwards; frame ignored")
            time = self.last_time
            body_xy = np.full_like(body_xy, np.nan)
            body_heading = np.full_like(body_heading, np.nan)
            goal = np.full(2, np.nan)
        dt = 0.0 if self.last_time is None else time - self.last_time
        self.last_time = time

        # objects 0..4 bodies, 5 goal; hold (zero rate) tracks missed for too long
        age_before = time - self.last_seen
        held = age_before > c.max_extrapolation
        ch = self._channels()
        for k in np.flatnonzero(held):
            f.x[ch[k], 1] = 0.0
        f.predict(dt)

        z = np.r_[body_xy[:, 0], body_xy[:, 1], body_heading, goal]
        seen = np.r_[np.isfinite(body_xy).all(axis=1) & np.isfinite(body_heading),
                     np.isfinite(goal).all()]
        mask = np.zeros(f.n, bool)
        for k in np.flatnonzero(seen):
            idx = ch[k]
            if f.initialised[idx].all() and not held[k]:
                jump = np.hypot(*f.innovation(z)[idx[:2]])
                if jump > c.max_jump:
                    seen[k] = False
                    self.rejected += 1
                    flags.append(f"object {k}: jump of {jump:.3f} m rejected")
                    continue
            elif held[k] and f.initialised[idx].all():
                f.reset(idx)  # re-acquire: restart the track at the new measurement
            mask[idx] = True
        f.update(z, mask)
        self.last_seen[seen] = time
        age = time - self.last_seen

        xy = np.column_stack([f.value[0:5], f.value[5:10]])
        vel = np.column_stack([f.rate[0:5], f.rate[5:10]])
        init = f.initialised
        body_ok = init[0:5] & init[5:10] & init[10:15]
        xy[~body_ok] = np.nan
        heading = np.where(body_ok, wrap_angle(f.value[10:15]), np.nan)
        goal_ok = bool(init[15] and init[16])
        goal_est = f.value[15:17].copy() if goal_ok else np.full(2, np.nan)
        valid = bool(body_ok.all() and goal_ok and (age <= c.max_hold).all())
        for k in np.flatnonzero(~seen):
            flags.append(f"{'goal' if k == NUM_BODIES else f'B{k + 1}'} not seen "
                         f"({'never' if not np.isfinite(age[k]) else f'{age[k]:.3f} s'})")
        return ChainState(
            time=time,
            body_xy=xy,
            body_velocity=vel,
            body_heading=heading,
            body_heading_rate=f.rate[10:15].copy(),
            body_visible=seen[:NUM_BODIES].copy(),
            body_age=age[:NUM_BODIES].copy(),
            goal_xy=goal_est,
            goal_velocity=f.rate[15:17].copy(),
            goal_visible=bool(seen[NUM_BODIES]),
            goal_age=float(age[NUM_BODIES]),
            curvatures=link_curvatures(heading, c.link_length),
            valid=valid,
            flags=flags,
        )

    @staticmethod
    def _channels() -> list[np.ndarray]:
        """Filter channel indices of each object (bodies 0..4: x, y, phi; goal 5: x, y)."""
        out = [np.array([k, NUM_BODIES + k, 2 * NUM_BODIES + k]) for k in range(NUM_BODIES)]
        out.append(np.array([3 * NUM_BODIES, 3 * NUM_BODIES + 1]))
        return out

    def reference_state(
        self, state: ChainState
    ) -> tuple[np.ndarray, np.ndarray, float, float, np.ndarray]:
        """Head position and velocity, robot heading and its rate, and the ``v_g`` velocity.

        Returns
        -------
        tuple
            ``(p (2,) m, dp/dt (2,) m/s, phi rad, dphi/dt rad/s, approach velocity (2,) m/s)``
            following ``heading_source`` and ``speed_source``.
        """
        cfg = self.config
        w = np.asarray(cfg.com_weights, float)
        w = w / w.sum()
        p, v = state.body_xy[0], state.body_velocity[0]
        com, com_v = w @ state.body_xy, w @ state.body_velocity
        if cfg.heading_source == "head_body":
            phi, phi_dot = float(state.body_heading[0]), float(state.body_heading_rate[0])
        else:
            r, dr = p - com, v - com_v
            phi = float(np.arctan2(r[1], r[0]))
            phi_dot = float(r[0] * dr[1] - r[1] * dr[0]) / max(float(r @ r), 1e-12)
        return p, v, phi, phi_dot, (com_v if cfg.speed_source == "com" else v)


def c1_observation(state: ChainState, estimator: ChainEstimator) -> np.ndarray:
    """C1's 8 observations ``[rho_g, v_g, theta_g, dtheta_g/dt, kappa_1..kappa_4]``.

    Parameters
    ----------
    state : ChainState
        Output of :meth:`ChainEstimator.update`.
    estimator : ChainEstimator
        Supplies the heading / speed conventions.

    Returns
    -------
    numpy.ndarray, shape (8,)
        Units m, m/s, rad, rad/s, rad/m x 4.  NaN entries if a body or the goal was never
        seen (check ``state.valid`` before acting on it).
    """
    p, v, phi, phi_dot, va = estimator.reference_state(state)
    dyn = goal_relative_state(p, v, phi, phi_dot, state.goal_xy, state.goal_velocity, va)
    return c1_vector(dyn, state.curvatures)


def r2_observation(
    state: ChainState,
    estimator: ChainEstimator,
    previous_action: np.ndarray,
    contact: np.ndarray,
) -> np.ndarray:
    """R2's 19 observations ``zeta_1..zeta_19``.

    Parameters
    ----------
    state : ChainState
        Output of :meth:`ChainEstimator.update`.
    estimator : ChainEstimator
        Supplies the reference-point choice.
    previous_action : numpy.ndarray, shape (6,)
        Last step's 4 actions, option and termination probability (``zeta_9..zeta_14``).
    contact : numpy.ndarray, shape (5,)
        Pre-processed contact vector ``N`` (``zeta_15..zeta_19``), from the robot link.

    Returns
    -------
    numpy.ndarray, shape (19,)
        ``[goal-relative state (4), curvatures (4), previous action (6), contact (5)]``.
    """
    return r2_vector(c1_observation(state, estimator), previous_action, contact)


__all__ = [
    "C1_OBS_DIM",
    "NUM_LINKS",
    "R2_OBS_DIM",
    "ChainEstimator",
    "ChainEstimatorConfig",
    "ChainState",
    "c1_observation",
    "goal_relative_state",
    "link_curvatures",
    "r2_observation",
]
