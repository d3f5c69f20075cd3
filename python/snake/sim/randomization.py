"""Domain randomization of the physical parameters (paper Table II)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from snake.sim.friction import FrictionParams
from snake.sim.pneumatics import PneumaticParams
from snake.sim.robot import RobotParams


@dataclass
class PhysicsParams:
    """Everything one episode's physics needs.

    Attributes
    ----------
    robot, friction, pneumatics : parameter blocks
    gravity_angle : float
        Tilt of gravity from the vertical about the world y axis [rad]; the
        in-plane component ``g sin(angle)`` points along +x.
    gravity : float
        Magnitude of gravity [m/s^2].
    """

    robot: RobotParams = dataclasses.field(default_factory=RobotParams)
    friction: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    pneumatics: PneumaticParams = dataclasses.field(default_factory=PneumaticParams)
    gravity_angle: float = 0.0
    gravity: float = 9.81

    @property
    def gravity_vector(self) -> tuple[float, float, float]:
        """Gravity in world coordinates [m/s^2]."""
        a = self.gravity_angle
        return (self.gravity * np.sin(a), 0.0, -self.gravity * np.cos(a))


@dataclass
class DomainRandomization:
    """Uniform ranges (low, high) of Table II; ``None`` keeps the nominal value.

    Units: friction coefficients [-], masses [kg], pressure [psi], angle [rad].
    ``body_mass`` ("rigid body mass") is drawn once per episode and used for all
    of B2..B4. Every field consumes exactly one uniform draw, so the random
    stream does not depend on which ranges are ``None``.
    """

    ground_friction: tuple[float, float] | None = (0.1, 1.5)
    wheel_friction: tuple[float, float] | None = (0.05, 0.10)
    body_mass: tuple[float, float] | None = (0.035, 0.075)
    tail_mass: tuple[float, float] | None = (0.065, 0.085)
    head_mass: tuple[float, float] | None = (0.075, 0.125)
    max_pressure: tuple[float, float] | None = (5.0, 12.0)
    gravity_angle: tuple[float, float] | None = (-0.001, 0.001)

    def sample(
        self, rng: np.random.Generator, nominal: PhysicsParams | None = None
    ) -> PhysicsParams:
        """Draw one parameter set; fields with ``None`` ranges keep ``nominal``'s value."""
        nominal = nominal or PhysicsParams()

        def draw(rng_range, value):
            # always consume one draw so that the stream does not depend on the None pattern
            u = rng.uniform()
            if rng_range is None:
                return value
            lo, hi = rng_range
            return float(lo + (hi - lo) * u)

        robot = dataclasses.replace(
            nominal.robot,
            body_mass=draw(self.body_mass, nominal.robot.body_mass),
            tail_mass=draw(self.tail_mass, nominal.robot.tail_mass),
            head_mass=draw(self.head_mass, nominal.robot.head_mass),
        )
        friction = dataclasses.replace(
            nominal.friction,
            ground_mu=draw(self.ground_friction, nominal.friction.ground_mu),
            wheel_mu=draw(self.wheel_friction, nominal.friction.wheel_mu),
        )
        pneu = dataclasses.replace(
            nominal.pneumatics,
            max_pressure=draw(self.max_pressure, nominal.pneumatics.max_pressure),
        )
        angle = draw(self.gravity_angle, nominal.gravity_angle)
        return PhysicsParams(
            robot=robot,
            friction=friction,
            pneumatics=pneu,
            gravity_angle=angle,
            gravity=nominal.gravity,
        )
