"""Simulated scale-covered tactile sensors (paper Sec. "Deployment of Scale-covered Sensors").

There are 12 sensors: two pairs on the head B1 (front s1, rear s2) and one pair on
each of B2..B5, one sensor of a pair on the left side and one on the right. As in
the paper, each sensor (tactile node + scale) is modelled by two hemisphere
elastic force fields of radius ``radius`` centred on the body's side surface and
spaced ``spacing`` apart along the body. A field is zero on (and outside) its
hemisphere surface and pushes an obstacle that comes closer than ``radius`` to
its centre radially outwards with ``stiffness * (radius - distance)``. Only the
outward half space of a side counts (hemisphere). The field radius and stiffness
are the sensor's: its Ecoflex hemisphere (radius 5 mm) under a 1 mm scale, and the
hemisphere's normal stiffness (:attr:`snake.tactile.DipoleTactileSensor.stiffness`),
shared by the two fields of a sensor. The scale slides on a can with Coulomb friction
(the robot's ``scale_friction``, applied by the kernel). The sensor reading is the sum
of the two fields' normal forces [N]; the same forces act on the robot body (reaction
of the scale), so the fields are the compliant contact of the scales and the rigid
collision shapes are the backstop.

The field math runs at every physics step in the compiled
:class:`snake._core.PlanarSnakeKernel` (analytic circle-to-point distances to the
nearby cylinders; obstacles are vertical cylinders on a plane); this module holds
the sensor layout and the readings.

Readings are returned in the order of the CPG core,
``[B1 s1, B1 s2, B2, B3, B4, B5]`` per side, ready for
:func:`snake.normalize_force` and :func:`snake.contact_vector`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from snake.sim.robot import RobotParams
from snake.tactile import DipoleTactileSensor

#: Sensors per side, order [B1 s1, B1 s2, B2, B3, B4, B5].
SENSORS_PER_SIDE = 6
_SENSOR_BODY = np.array([0, 0, 1, 2, 3, 4])


@dataclass
class TactileParams:
    """Constants of the hemisphere force fields.

    Attributes
    ----------
    radius : float
        How far the scale stands off the body side [m]: the sensor's 5 mm hemisphere plus
        a 1 mm scale.
    spacing : float
        Distance between the two hemispheres of one sensor along the body [m].
    head_offset : float
        Distance of the head's sensors s1 / s2 ahead of / behind the head COM [m].
    stiffness : float
        Stiffness of one field [N/m]: half the hemisphere's normal stiffness (a scale
        pressed at its middle loads both fields).
    """

    radius: float = 0.006
    spacing: float = 0.02
    head_offset: float = 0.017
    stiffness: float = dataclasses.field(
        default_factory=lambda: 0.5 * 1e3 * DipoleTactileSensor().stiffness[1])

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
                    bodies.append(int(_SENSOR_BODY[k]))
                    lx.append(along[k] + h * params.spacing)
                    ly.append(sgn * robot.body_width / 2)
                    side.append(sgn)
                    sensor.append(s_idx * SENSORS_PER_SIDE + k)
        #: Body (0..4 = B1..B5) carrying each of the 24 fields.
        self.field_body = bodies
        #: Field centres in their body's frame [m], shape (24, 2): along x, along left.
        self.field_xy = np.column_stack([lx, ly])
        #: +1 for fields on the left side (outward normal = left axis), -1 on the right.
        self.field_side = np.array(side)
        #: Sensor index of each field, row-major in :attr:`readings` (left 0..5, right 6..11).
        self.field_sensor = sensor
        self.n_fields = len(bodies)
        #: Last sensor readings [N], shape (2, 6): rows left, right.
        self.readings = np.zeros((2, SENSORS_PER_SIDE))

    @property
    def left(self) -> np.ndarray:
        """Left sensor forces [N], shape (6,)."""
        return self.readings[0]

    @property
    def right(self) -> np.ndarray:
        """Right sensor forces [N], shape (6,)."""
        return self.readings[1]
