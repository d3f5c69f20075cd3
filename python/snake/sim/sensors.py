"""Simulated scale-covered tactile sensors (paper Sec. "Deployment of Scale-covered Sensors").

There are 12 sensors: two pairs on the head B1 (front s1, rear s2) and one pair on
each of B2..B5, one sensor of a pair on the left side and one on the right. As in
the paper, each sensor (tactile node + scale) is modelled by two hemisphere
elastic force fields of radius ``radius`` centred on the body's side surface and
spaced ``spacing`` apart along the body. A field is zero on (and outside) its
hemisphere surface and pushes an obstacle that comes closer than ``radius`` to
its centre radially outwards with ``stiffness * (radius - distance)``; the field
has no friction. Only the outward half space of a side counts (hemisphere).
The sensor reading is the sum of the two field magnitudes [N]; the same elastic
forces act on the robot body (reaction of the scale), so the fields are the
compliant contact of the scales and the rigid collision boxes are the backstop.

Readings are returned in the order of the CPG core,
``[B1 s1, B1 s2, B2, B3, B4, B5]`` per side, ready for
:func:`snake.normalize_force` and :func:`snake.contact_vector`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake.sim.robot import N_BODIES, RobotParams, RobotState

#: Sensors per side, order [B1 s1, B1 s2, B2, B3, B4, B5].
SENSORS_PER_SIDE = 6
_SENSOR_BODY = np.array([0, 0, 1, 2, 3, 4])


@dataclass
class TactileParams:
    """Constants of the hemisphere force fields.

    Attributes
    ----------
    radius : float
        Hemisphere radius [m] (how far the scale stands off the body side).
    spacing : float
        Distance between the two hemispheres of one sensor along the body [m].
    head_offset : float
        Distance of the head's sensors s1 / s2 ahead of / behind the head COM [m].
    stiffness : float
        Field stiffness [N/m].
    """

    radius: float = 0.012
    spacing: float = 0.02
    head_offset: float = 0.017
    stiffness: float = 150.0

    def __post_init__(self) -> None:
        for name in ("radius", "spacing", "head_offset", "stiffness"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")


class TactileArray:
    """The 24 hemisphere fields of the 12 sensors on one robot.

    Parameters
    ----------
    params : TactileParams
    robot : RobotParams
        Body width (fields sit on the side surfaces).
    """

    def __init__(self, params: TactileParams, robot: RobotParams):
        self.params = params
        along = np.zeros(SENSORS_PER_SIDE)
        along[0], along[1] = params.head_offset, -params.head_offset
        bodies, lx, ly, side, sensor = [], [], [], [], []
        for s_idx, sgn in enumerate((1.0, -1.0)):  # left, right
            for k in range(SENSORS_PER_SIDE):
                for h in (-0.5, 0.5):
                    bodies.append(_SENSOR_BODY[k])
                    lx.append(along[k] + h * params.spacing)
                    ly.append(sgn * robot.body_width / 2)
                    side.append(sgn)
                    sensor.append(s_idx * SENSORS_PER_SIDE + k)
        self._body = np.array(bodies)
        self._lx = np.array(lx)[:, None]
        self._ly = np.array(ly)[:, None]
        self._side = np.array(side)[:, None]
        self._sensor = np.array(sensor)
        self.n_fields = len(bodies)
        #: Last sensor readings [N], shape (2, 6): rows left, right.
        self.readings = np.zeros((2, SENSORS_PER_SIDE))

    def field_centers(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """World centres (24, 2) [m] and outward unit normals (24, 2) of the fields."""
        fwd = state.fwd[self._body]
        left = state.left[self._body]
        centers = state.pos[self._body] + fwd * self._lx + left * self._ly
        return centers, left * self._side

    def compute(self, state: RobotState, obstacles: np.ndarray, obstacle_radius: float):
        """Field forces for the current pose.

        Parameters
        ----------
        state : RobotState
        obstacles : ndarray, shape (M, 2)
            Centres of the candidate cylinders [m] (M may be 0).
        obstacle_radius : float
            Cylinder radius [m].

        Returns
        -------
        body_force : ndarray, shape (5, 2)
            Total field force on each rigid body [N].
        body_point : ndarray, shape (5, 2)
            A point on the line of action of that force [m] (the COM if no force).
        """
        body_force = np.zeros((N_BODIES, 2))
        body_point = state.pos.copy()
        self.readings[:] = 0.0
        if len(obstacles) == 0:
            return body_force, body_point
        pr = self.params
        centers, normals = self.field_centers(state)
        d = obstacles[None, :, :] - centers[:, None, :]  # (24, M, 2)
        dist = np.sqrt(np.einsum("fmk,fmk->fm", d, d))
        pen = pr.radius - (dist - obstacle_radius)
        outward = np.einsum("fmk,fk->fm", d, normals) > 0
        active = (pen > 0) & outward
        if not active.any():
            return body_force, body_point
        mag = np.where(active, pr.stiffness * pen, 0.0)  # (24, M)
        f = -(mag / np.maximum(dist, 1e-9))[:, :, None] * d  # on the robot, away from obstacle
        f_field = f.sum(axis=1)  # (24, 2)
        mag_field = np.hypot(f_field[:, 0], f_field[:, 1])
        np.add.at(self.readings.reshape(-1), self._sensor, mag_field)
        np.add.at(body_force, self._body, f_field)
        r = centers - state.pos[self._body]
        torque = np.zeros(N_BODIES)
        np.add.at(torque, self._body, r[:, 0] * f_field[:, 1] - r[:, 1] * f_field[:, 0])
        f2 = np.einsum("bk,bk->b", body_force, body_force)
        has = f2 > 0
        body_point[has, 0] += torque[has] * body_force[has, 1] / f2[has]
        body_point[has, 1] -= torque[has] * body_force[has, 0] / f2[has]
        return body_force, body_point

    @property
    def left(self) -> np.ndarray:
        """Left sensor forces [N], shape (6,)."""
        return self.readings[0]

    @property
    def right(self) -> np.ndarray:
        """Right sensor forces [N], shape (6,)."""
        return self.readings[1]
