"""The controllers' observation math, shared by the Gymnasium envs and camera tracking.

Pure numpy (no PyBullet, Gymnasium or OpenCV). Used by
:mod:`snake.envs.base` (simulated state) and :mod:`snake.hw.tracking.chain_state`
(filtered marker state), so C1 and R2 see the same quantities in simulation and
on the robot.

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


def c1_vector(dynamic: np.ndarray, curvatures: np.ndarray) -> np.ndarray:
    """C1's 8 observations from the goal-relative state (4,) and curvatures (4,), shape (8,)."""
    return np.concatenate(
        [np.asarray(dynamic, float).reshape(4), np.asarray(curvatures, float).reshape(4)]
    )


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
    "C1_OBS_DIM",
    "CONTACT_DIM",
    "PREVIOUS_ACTION_DIM",
    "R2_OBS_DIM",
    "c1_vector",
    "goal_relative_state",
    "link_curvatures",
    "r2_vector",
    "robot_heading",
    "wrap_angle",
]
