"""Pneumatic actuation of the soft links: valve command, chamber pressure, bending moment.

Each link has a left and a right chamber; only one is pressurized at a time.
The CPG actuation ``psi_i = a_psi * z_i`` selects the chamber by its sign
(psi > 0: left chamber) and its magnitude sets the PWM duty of the solenoid
valve, ``duty = min(1, |psi| / psi_full)``, i.e. the target pressure
``P* = duty * P_max``; the other chamber vents (target 0). The pressure follows
the target with a first-order lag, time constant ``tau_inflate`` when rising and
``tau_deflate`` when falling. The link bending moment is
``M = moment_per_psi * (P_left - P_right)`` [N m], > 0 bends the link towards
the right (see :mod:`snake.sim.robot`). Constants: ``docs/sim.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake.actuation import PSI_FULL


@dataclass
class PneumaticParams:
    """Chamber and valve constants.

    Attributes
    ----------
    max_pressure : float
        Maximum link pressure P_max [psi] (Table II: 5..12; nominal 8.5).
    tau_inflate, tau_deflate : float
        First-order time constants of inflation / deflation [s].
    moment_per_psi : float
        Bending moment per psi of pressure difference [N m/psi].
    psi_full : float
        |psi| giving 100 % valve duty [-].
    """

    max_pressure: float = 8.5
    tau_inflate: float = 0.12
    tau_deflate: float = 0.20
    moment_per_psi: float = 0.024
    psi_full: float = PSI_FULL

    def __post_init__(self) -> None:
        for name in ("max_pressure", "tau_inflate", "tau_deflate", "moment_per_psi", "psi_full"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")


class PneumaticLinks:
    """Pressure state of the 2 x ``n_links`` chambers.

    Parameters
    ----------
    params : PneumaticParams
    n_links : int
    """

    def __init__(self, params: PneumaticParams, n_links: int = 4):
        self.params = params
        self.n_links = n_links
        #: Chamber pressures [psi], shape (n_links, 2): columns left, right.
        self.pressure = np.zeros((n_links, 2))
        self._k: np.ndarray | None = None

    def reset(self) -> None:
        """Vent every chamber."""
        self.pressure[:] = 0.0

    def target_pressure(self, psi: np.ndarray) -> np.ndarray:
        """Target chamber pressures [psi], shape (n_links, 2), for actuation ``psi`` (n_links,)."""
        psi = np.asarray(psi, dtype=float)
        if psi.shape != (self.n_links,) or not np.isfinite(psi).all():
            raise ValueError(f"psi must be {self.n_links} finite values, got {psi!r}")
        pr = self.params
        duty = np.minimum(1.0, np.abs(psi) * (1.0 / pr.psi_full)) * pr.max_pressure
        target = np.empty((self.n_links, 2))
        target[:, 0] = duty * (psi > 0)
        target[:, 1] = duty * (psi < 0)
        return target

    def advance(self, psi: np.ndarray, dt: float, n_steps: int) -> np.ndarray:
        """Integrate the pressures exactly over ``n_steps`` steps of ``dt`` [s].

        The valve command is held over the interval (zero-order hold at the
        control rate). Returns the link bending moments [N m] at the start of
        every physics step, shape (n_steps, n_links); :attr:`pressure` ends at
        the value after the last step.
        """
        pr = self.params
        target = self.target_pressure(psi)
        p0 = self.pressure
        decay = np.exp(np.where(target > p0, -dt / pr.tau_inflate, -dt / pr.tau_deflate))
        powers = decay ** self._steps(n_steps)  # (n_steps + 1, n, 2)
        traj = target + (p0 - target) * powers
        self.pressure = traj[-1]
        return pr.moment_per_psi * (traj[:-1, :, 0] - traj[:-1, :, 1])

    def _steps(self, n_steps: int) -> np.ndarray:
        if self._k is None or len(self._k) != n_steps + 1:
            self._k = np.arange(n_steps + 1, dtype=float)[:, None, None]
        return self._k
