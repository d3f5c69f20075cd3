"""Constant-velocity Kalman filters for noisy, irregularly sampled, sometimes missing tracks.

No OpenCV here.  Each channel (a coordinate or an unwrapped angle) is an independent
2-state filter ``[value, rate]`` driven by white acceleration noise, vectorised over channels.
"""

from __future__ import annotations

import numpy as np

from snake.observation import wrap_angle  # re-exported: the one angle wrap of the package


class ConstantVelocityFilter:
    """Bank of independent constant-velocity Kalman filters.

    State per channel ``[q, dq/dt]``; process model ``q'' = w`` with white acceleration of
    spectral density ``accel_psd``; measurement ``z = q + v``, ``v ~ N(0, meas_std^2)``.

    Parameters
    ----------
    num_channels : int
        Number of independent channels.
    accel_psd : float or numpy.ndarray, shape (num_channels,)
        Acceleration noise spectral density, (unit/s^2)^2 s.  Sets how fast the rate estimate
        follows real accelerations versus how much it smooths noise.
    meas_std : float or numpy.ndarray, shape (num_channels,)
        Measurement noise std, unit.
    angular : numpy.ndarray of bool, shape (num_channels,), optional
        Channels whose innovations are wrapped to ``[-pi, pi)`` (angles are then tracked
        unwrapped, so rates stay continuous across ``+-pi``).
    """

    def __init__(self, num_channels: int, accel_psd: float | np.ndarray,
                 meas_std: float | np.ndarray, angular: np.ndarray | None = None) -> None:
        self.n = int(num_channels)
        self.accel_psd = np.broadcast_to(np.asarray(accel_psd, float), (self.n,)).copy()
        self.meas_var = np.broadcast_to(np.asarray(meas_std, float) ** 2, (self.n,)).copy()
        self.angular = (np.zeros(self.n, bool) if angular is None
                        else np.asarray(angular, bool).reshape(self.n))
        self.x = np.zeros((self.n, 2))
        self.p = np.zeros((self.n, 2, 2))
        self.initialised = np.zeros(self.n, bool)

    def reset(self, channels: np.ndarray | None = None) -> None:
        """Forget the given channels (all if None); the next measurement re-initialises them."""
        sel = slice(None) if channels is None else np.asarray(channels)
        self.initialised[sel] = False

    def predict(self, dt: float) -> None:
        """Propagate all channels by ``dt`` seconds (``dt >= 0``)."""
        if dt <= 0:
            return
        q = self.accel_psd
        self.x[:, 0] += dt * self.x[:, 1]
        p = self.p
        p00 = p[:, 0, 0] + dt * (p[:, 0, 1] + p[:, 1, 0]) + dt * dt * p[:, 1, 1]
        p01 = p[:, 0, 1] + dt * p[:, 1, 1]
        p11 = p[:, 1, 1]
        p[:, 0, 0] = p00 + q * dt**3 / 3.0
        p[:, 0, 1] = p[:, 1, 0] = p01 + q * dt**2 / 2.0
        p[:, 1, 1] = p11 + q * dt

    def innovation(self, z: np.ndarray) -> np.ndarray:
        """Measurement minus predicted value (wrapped on angular channels), shape (n,)."""
        nu = np.asarray(z, float) - self.x[:, 0]
        return np.where(self.angular, wrap_angle(nu), nu)

    def update(self, z: np.ndarray, mask: np.ndarray) -> None:
        """Fuse measurements ``z`` (shape (n,)) on the channels where ``mask`` is True.

        Uninitialised channels take the measurement as value, zero rate, and a rate variance
        large enough that the first few updates set the rate.
        """
        z = np.asarray(z, float)
        mask = np.asarray(mask, bool) & np.isfinite(z)
        new = mask & ~self.initialised
        if new.any():
            self.x[new, 0] = z[new]
            self.x[new, 1] = 0.0
            self.p[new] = 0.0
            self.p[new, 0, 0] = self.meas_var[new]
            self.p[new, 1, 1] = 1e2 * np.maximum(self.meas_var[new], 1e-6) + 1.0
            self.initialised[new] = True
        upd = mask & ~new
        if not upd.any():
            return
        nu = self.innovation(z)[upd]
        p = self.p[upd]
        s = p[:, 0, 0] + self.meas_var[upd]
        k0 = p[:, 0, 0] / s
        k1 = p[:, 1, 0] / s
        self.x[upd, 0] += k0 * nu
        self.x[upd, 1] += k1 * nu
        p00, p01, p11 = p[:, 0, 0].copy(), p[:, 0, 1].copy(), p[:, 1, 1].copy()
        p[:, 0, 0] = (1 - k0) * p00
        p[:, 0, 1] = p[:, 1, 0] = (1 - k0) * p01
        p[:, 1, 1] = p11 - k1 * p01
        self.p[upd] = p

    @property
    def value(self) -> np.ndarray:
        """Filtered values, shape (n,) (angles unwrapped)."""
        return self.x[:, 0]

    @property
    def rate(self) -> np.ndarray:
        """Filtered rates, shape (n,), unit/s."""
        return self.x[:, 1]
