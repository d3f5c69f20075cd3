"""Anisotropic ground friction of the elastic one-direction wheels.

PyBullet's ``anisotropicFriction`` scales friction symmetrically along the body
axes, so it cannot block one direction only. The ground contact of the robot is
therefore not modelled by PyBullet (the robot is a planar multibody without a
ground contact) and the friction of every rigid body B_i is an explicit force
at its COM, computed in the body's heading frame from the body velocity:

* forward (v_t > 0): the wheels roll, coefficient ``wheel_mu`` (0.05..0.10);
* backward (v_t < 0): the one-way wheels lock and slide, ``backward_mu``
  (default: the ground coefficient);
* lateral: the wheels slide sideways, ``ground_mu`` (0.1..1.5).

Each component is Coulomb friction ``-mu N sign(v)`` with the normal load
``N = m_support g``, capped by the force that would stop the body within one
physics step, ``stick_gain * m_support |v| / dt``. The cap is the explicit
(stable) stand-in for static friction: a force larger than that would reverse
the velocity in one step and make the integration chatter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FrictionParams:
    """Friction coefficients [-] and the stick regularisation.

    Attributes
    ----------
    ground_mu : float
        Lateral sliding coefficient (Table II: 0.1..1.5).
    wheel_mu : float
        Forward rolling coefficient (Table II: 0.05..0.10).
    backward_mu : float or None
        Coefficient of the locked wheels sliding backwards; None = ``ground_mu``.
    stick_gain : float
        Fraction of the body's velocity the friction may remove per physics step.
    """

    ground_mu: float = 0.8
    wheel_mu: float = 0.075
    backward_mu: float | None = None
    stick_gain: float = 0.8

    def __post_init__(self) -> None:
        for name in ("ground_mu", "wheel_mu"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if self.backward_mu is not None and not (
            np.isfinite(self.backward_mu) and self.backward_mu >= 0
        ):
            raise ValueError(f"backward_mu must be finite and >= 0, got {self.backward_mu}")
        if not 0 < self.stick_gain <= 1:
            raise ValueError(f"stick_gain must be in (0, 1], got {self.stick_gain}")

    @property
    def effective_backward_mu(self) -> float:
        """Backward coefficient actually used [-]."""
        return self.ground_mu if self.backward_mu is None else self.backward_mu


class WheelFriction:
    """Per-body constants of the anisotropic friction forces.

    The forces themselves are computed at every physics step by the compiled
    :class:`snake._core.PlanarSnakeKernel` (``cpp/src/planar_snake.cpp``) from these
    constants, with the rule of the module docstring.

    Parameters
    ----------
    params : FrictionParams
    support_masses : ndarray, shape (5,)
        Mass carried by each body's wheels [kg].
    gravity_z : float
        Magnitude of the gravity component normal to the ground [m/s^2].
    dt : float
        Physics step [s].
    """

    def __init__(
        self, params: FrictionParams, support_masses: np.ndarray, gravity_z: float, dt: float
    ):
        self.params = params
        m = np.asarray(support_masses, dtype=float)
        #: Normal load of each body's wheels [N], shape (5,).
        self.normal = m * gravity_z
        #: Stick cap gain [N s/m], shape (5,): no component exceeds ``stick |v|``.
        self.stick = params.stick_gain * m / dt
