"""The controllers' observation math, shared by the Gymnasium envs and the robot host.

Pure numpy (no PyBullet, Gymnasium or OpenCV), in the bottom layer of the package. Used by
:mod:`snake.envs.base` (simulated state), the host's ground-truth observer
(:mod:`snake.hw.observers`) and :mod:`snake.hw.tracking.chain_state` (filtered marker
state), so C1 and R2 see the same quantities in simulation and on the robot.

Conventions (shared with :mod:`snake.sim.robot`)
------------------------------------------------
* Headings ``phi_k`` of B1..B5: angle of the body's forward axis, rad, CCW from ``+x``.
* Robot heading: the direction from the mass-weighted centre ``c`` of the bodies to
  the head ``p``, ``phi = atan2(p - c)``.
* Link curvature ``kappa_i = wrap(phi_{i+1} - phi_i) / link_length`` (rad/m), > 0 when
  the link is bent by its left chamber (the sim's sum of the sub-joint angles of the
  link is the same angle).
* Goal-relative state ``[rho_g, v_g, theta_g, dtheta_g/dt]``: ``rho_g = |g - p|`` (m),
  ``v_g = v . (g - p) / rho_g`` (m/s, with v the COM velocity), ``theta_g =
  wrap(atan2(g - p) - phi)`` (rad, > 0 with the goal on the left) and its rate (rad/s).
* C1 observes the 8 values ``[goal-relative state (4), curvatures (4)]``; R2 the 19
  values ``[C1's 8, previous action (4), previous K_f, termination probability,
  contact vector N (5)]`` (the paper's zeta).
"""

from __future__ import annotations

import math

import numpy as np

#: Length of the C1 observation.
C1_OBS_DIM = 8
#: Length of the R2 observation.
R2_OBS_DIM = 19
#: Length of R2's previous-action block (4 actions, K_f, termination probability).
PREVIOUS_ACTION_DIM = 6
#: Length of the contact vector N.
CONTACT_DIM = 5
#: Bounds of C1's entries (the envs' observation boxes clip to them): rho_g [m], v_g [m/s],
#: theta_g [rad], its rate [rad/s] (a wrapped difference over 20 ms is < pi / 0.02),
#: link curvature [rad/m] (4 rad over a 0.0625 m link is 64 rad/m).
DYNAMIC_LOW = np.array([0.0, -5.0, -np.pi, -200.0])
DYNAMIC_HIGH = np.array([20.0, 5.0, np.pi, 200.0])
CURVATURE_LIMIT = 100.0
C1_LOW = np.concatenate([DYNAMIC_LOW, np.full(4, -CURVATURE_LIMIT)])
C1_HIGH = np.concatenate([DYNAMIC_HIGH, np.full(4, CURVATURE_LIMIT)])


def wrap_angle(angle):
    """Angles wrapped to [-pi, pi) [rad]; a float for a float, else an ndarray."""
    if isinstance(angle, float | int):
        return (angle + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(angle, float) + np.pi) % (2.0 * np.pi) - np.pi


def link_curvatures(headings: np.ndarray, link_length: float | np.ndarray = 0.0625) -> np.ndarray:
    """Curvatures of L1..L4 from body headings.

    Parameters
    ----------
    headings : numpy.ndarray, shape (..., 5)
        Headings of B1..B5, rad.
    link_length : float or numpy.ndarray, shape (4,)
        Arc length of the links, m.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        ``wrap(phi_{i+1} - phi_i) / link_length``, rad/m.
    """
    h = np.asarray(headings, float)
    return wrap_angle(h[..., 1:] - h[..., :-1]) / np.asarray(link_length, float)


def robot_heading(head: np.ndarray, com: np.ndarray) -> float:
    """Robot heading [rad]: direction from the COM ``com`` (2,) to the head ``head`` (2,) [m]."""
    return math.atan2(float(head[1]) - float(com[1]), float(head[0]) - float(com[0]))


def goal_relative_state(
    position: np.ndarray,
    velocity: np.ndarray,
    heading: float,
    heading_rate: float,
    goal: np.ndarray,
    goal_velocity: np.ndarray | None = None,
    approach_velocity: np.ndarray | None = None,
) -> np.ndarray:
    """Goal-relative dynamic state ``[rho_g, v_g, theta_g, dtheta_g/dt]``.

    Parameters
    ----------
    position, velocity : numpy.ndarray, shape (2,)
        Reference point (the head), m, and its velocity, m/s.
    heading, heading_rate : float
        Robot heading, rad, and its rate, rad/s.
    goal : numpy.ndarray, shape (2,)
        Goal position, m.
    goal_velocity : numpy.ndarray, shape (2,), optional
        Goal velocity, m/s (zero if omitted).
    approach_velocity : numpy.ndarray, shape (2,), optional
        Velocity projected on the goal direction for ``v_g`` (the env uses the COM
        velocity), m/s; ``velocity`` if omitted.

    Returns
    -------
    numpy.ndarray, shape (4,)
        Distance (m), speed towards the goal (m/s), heading error (rad) and its rate
        ``(g - p) x (dg/dt - dp/dt) / rho_g^2 - dphi/dt`` (rad/s).
    """
    dx = float(goal[0]) - float(position[0])
    dy = float(goal[1]) - float(position[1])
    rho = math.hypot(dx, dy)
    if rho < 1e-9:
        return np.array([0.0, 0.0, 0.0, -float(heading_rate)])
    theta = wrap_angle(math.atan2(dy, dx) - float(heading))
    va = velocity if approach_velocity is None else approach_velocity
    v_g = (float(va[0]) * dx + float(va[1]) * dy) / rho
    gvx, gvy = (
        (0.0, 0.0) if goal_velocity is None else (float(goal_velocity[0]), float(goal_velocity[1]))
    )
    ddx, ddy = gvx - float(velocity[0]), gvy - float(velocity[1])
    bearing_rate = (dx * ddy - dy * ddx) / rho**2
    return np.array([rho, v_g, theta, bearing_rate - float(heading_rate)])


def chain_goal_state(head: np.ndarray, head_velocity: np.ndarray, com: np.ndarray,
                     com_velocity: np.ndarray, goal: np.ndarray) -> tuple[float, np.ndarray]:
    """Robot heading and ``[rho_g, v_g, theta_g]`` of a body chain, as the envs observe it.

    Parameters
    ----------
    head, head_velocity : numpy.ndarray, shape (2,)
        Head position [m] and velocity [m/s].
    com, com_velocity : numpy.ndarray, shape (2,)
        Mass-weighted centre of the bodies [m] and its velocity [m/s] (``v_g`` projects it).
    goal : numpy.ndarray, shape (2,)
        Goal position [m].

    Returns
    -------
    heading : float
        :func:`robot_heading` [rad].
    state : numpy.ndarray, shape (3,)
        ``rho_g`` [m], ``v_g`` [m/s], ``theta_g`` [rad]; the rate of ``theta_g`` is
        differenced over control steps by :class:`HeadingErrorRate`.
    """
    heading = robot_heading(head, com)
    dyn = goal_relative_state(head, head_velocity, heading, 0.0, goal,
                              approach_velocity=com_velocity)
    return heading, dyn[:3]


class HeadingErrorRate:
    """``dtheta_g/dt`` as the difference of wrapped heading errors over one control step.

    The camera's tracker uses filtered velocities instead
    (:mod:`snake.hw.tracking.chain_state`); the sim's envs and the host's ground-truth
    observer use this.
    """

    def __init__(self) -> None:
        self._theta: float | None = None

    def reset(self) -> None:
        """Forget the last heading error (the next rate is 0), e.g. at a new goal."""
        self._theta = None

    def update(self, theta: float, dt: float) -> float:
        """Rate [rad/s] from the last heading error to ``theta`` [rad] over ``dt`` [s]."""
        rate = 0.0 if self._theta is None or dt <= 0 else wrap_angle(theta - self._theta) / dt
        self._theta = float(theta)
        return float(rate)


def c1_vector(dynamic: np.ndarray, curvatures: np.ndarray) -> np.ndarray:
    """C1's 8 observations from the goal-relative state (4,) and curvatures (4,), shape (8,)."""
    return np.concatenate(
        [np.asarray(dynamic, float).reshape(4), np.asarray(curvatures, float).reshape(4)]
    )


def clip_c1(c1: np.ndarray) -> np.ndarray:
    """C1's 8 values (8,) clipped to :data:`C1_LOW`, :data:`C1_HIGH` as the envs' boxes do."""
    return np.clip(np.asarray(c1, float), C1_LOW, C1_HIGH)


def r2_vector(c1: np.ndarray, previous_action: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """R2's 19 observations ``zeta_1..zeta_19``.

    Parameters
    ----------
    c1 : numpy.ndarray, shape (8,)
        :func:`c1_vector`.
    previous_action : numpy.ndarray, shape (6,)
        Last step's 4 actions, K_f and termination probability (``zeta_9..zeta_14``).
    contact : numpy.ndarray, shape (5,)
        Contact vector N (``zeta_15..zeta_19``).

    Returns
    -------
    numpy.ndarray, shape (19,)
    """
    prev = np.asarray(previous_action, float).ravel()
    n = np.asarray(contact, float).ravel()
    c1 = np.asarray(c1, float).ravel()
    if c1.size != C1_OBS_DIM or prev.size != PREVIOUS_ACTION_DIM or n.size != CONTACT_DIM:
        raise ValueError(
            f"need 8 C1, 6 previous-action and 5 contact values, got {c1.size}, "
            f"{prev.size}, {n.size}"
        )
    return np.concatenate([c1, prev, n])


__all__ = [
    "C1_HIGH",
    "C1_LOW",
    "C1_OBS_DIM",
    "CONTACT_DIM",
    "CURVATURE_LIMIT",
    "DYNAMIC_HIGH",
    "DYNAMIC_LOW",
    "PREVIOUS_ACTION_DIM",
    "R2_OBS_DIM",
    "HeadingErrorRate",
    "c1_vector",
    "chain_goal_state",
    "clip_c1",
    "goal_relative_state",
    "link_curvatures",
    "r2_vector",
    "robot_heading",
    "wrap_angle",
]
