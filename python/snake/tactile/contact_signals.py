"""Forces of the 12 tactile sensors -> gated forces -> normalized signals -> contact vector N.

The one implementation of this step for the simulator's envs and the robot host
(:class:`snake.hw.tactile_frontend.TactileFrontEnd`): a :class:`snake.ContactGate`
(force threshold with hysteresis, docs/controllers.md "Contact conditioning"), then
:func:`snake.normalize_force` and :func:`snake.contact_vector`.
"""

from __future__ import annotations

import numpy as np

from snake._core import SENSORS_PER_SIDE, ContactGate, contact_vector, normalize_force

__all__ = ["CONTACT_OFF_FORCE", "CONTACT_ON_FORCE", "ContactSignals"]

#: A sensor starts touching at this force [N]: ten times the largest at-rest reading of the
#: default dipole sensor through its force model (2.6 mN over 20 s at 100 Hz), i.e. about
#: 0.02 mm of the sim's 1564 N/m tactile field.
CONTACT_ON_FORCE = 0.03
#: ... and stops below this force [N] (half of the on force: a reading hovering at one
#: threshold does not chatter).
CONTACT_OFF_FORCE = 0.015


class ContactSignals:
    """Per control step: forces (12,) [N] -> ``(sigma_left (6,), sigma_right (6,), N (5,))``.

    Parameters
    ----------
    force_gain : float
        Gain ``a`` of :func:`snake.normalize_force` [1/N].
    on_force, off_force : float
        Thresholds of the :class:`snake.ContactGate` [N], ``0 <= off_force <= on_force``.
    """

    def __init__(self, force_gain: float, on_force: float = CONTACT_ON_FORCE,
                 off_force: float = CONTACT_OFF_FORCE) -> None:
        self.force_gain = float(force_gain)
        self.gate = ContactGate(2 * SENSORS_PER_SIDE, float(on_force), float(off_force))

    def reset(self) -> None:
        """New episode: every sensor released."""
        self.gate.reset()

    def __call__(self, left: np.ndarray, right: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signals of the left and right forces, each (6,) [N] (protocol/sensor order).

        Returns
        -------
        sigma_left, sigma_right : numpy.ndarray, shape (6,)
            Normalized signals in [0, 1).
        contact : numpy.ndarray, shape (5,)
            Contact vector N per body.
        """
        gated = self.gate.apply(np.concatenate([np.asarray(left, float).ravel(),
                                                np.asarray(right, float).ravel()]))
        sigma = np.asarray(normalize_force(gated, self.force_gain), float)
        sigma_left, sigma_right = sigma[:SENSORS_PER_SIDE], sigma[SENSORS_PER_SIDE:]
        return sigma_left, sigma_right, np.asarray(contact_vector(sigma_left, sigma_right), float)
