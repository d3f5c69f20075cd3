"""Synthetic magnetic tactile sensor: a point-dipole magnet in a linear-elastic hemisphere.

This generator is deliberately *not* the fitting model of :mod:`snake.tactile.model`:
forces move (and tilt) a magnet through the elastomer's stiffness, the field at the
Hall element follows the dipole formula, and the chip adds its offset, noise,
quantization and clipping. Fitting the paper's polynomial basis to this data is
therefore an honest test of the force model.

Physics and defaults (paper: 2 mm x 1 mm magnet disk, MLX90393, Ecoflex 00-30
hemisphere):

* Magnet: NdFeB cylinder, remanence ``remanence`` (T), moment
  ``m = B_r V / mu0`` along +z (pointing away from the chip).
* Elastomer: Ecoflex 00-30, Young's modulus ``youngs_modulus`` (Smooth-On's 100 %
  modulus, 69 kPa), shear modulus ``G = E / (2 (1 + nu))``. The elastomer between
  magnet and chip is a bonded layer of footprint radius ``a`` (the hemisphere
  radius) and thickness ``L`` (magnet height): normal stiffness
  ``k_z = E (1 + 2 S^2) pi a^2 / L`` with shape factor ``S = a / (2 L)`` (bonded
  rubber pad), shear stiffness ``k_s = G pi a^2 / L``.
* Shear rotates material lines by half the shear strain, so the magnet tilts by
  ``d_shear / (2 L)`` towards the shear.
* Ecoflex is viscoelastic: the displacement follows its static value through a
  first-order lag of time constant ``creep_tau`` (s), which makes loading and
  unloading differ (hysteresis).
* Temperature scales the magnet's field by ``1 + remanence_tc (T - 25)`` and moves
  the chip's offset by ``offset_drift`` (uT/degC).
* Noise: white, standard deviation ``noise_ut`` (x/y, z) at OSR = 0, DIG_FILT = 0,
  shrinking as 1 / sqrt(averaged samples) with the chip's averaging
  ``2^OSR (2 + 2^DIG_FILT)`` (the factor in the datasheet's T_CONVM formula).

Sign convention: F_z > 0 presses the magnet towards the chip; the shear force
moves it along (F_x, F_y). Lengths in mm, forces in N, fields in uT, time in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from snake._core import Mlx90393Config

MU0 = 4e-7 * np.pi  # vacuum permeability, T m / A


def default_sensor_config() -> Mlx90393Config:
    """Chip settings of the synthetic sensor: the robot's one configuration.

    ``Mlx90393Config()`` is firmware/common/sensor_config.h (GAIN_SEL 3, RES 2,
    HALLCONF 0xC, OSR 2, DIG_FILT 2, continuous burst): usable +-33.0 mT (x, y)
    and +-53.2 mT (z), chosen so the resting field (~14 mT) plus the design load
    stays in range; see :func:`design_field_envelope` and docs/tactile.md.
    """
    return Mlx90393Config()


DESIGN_NORMAL_FORCE = 3.0  # N, the largest contact force the sensor is sized for
DESIGN_FRICTION = 0.5  # shear up to this times the normal force (press_sequence default)


def design_field_envelope(
    sensor: DipoleTactileSensor | None = None,
    normal_force: float = DESIGN_NORMAL_FORCE,
    friction: float = DESIGN_FRICTION,
    n_directions: int = 72,
) -> tuple[np.ndarray, np.ndarray]:
    """Resting field and the largest |B| per axis over the design loads, uT.

    Loads: every normal force in (0, ``normal_force``] (11 steps) with a shear of
    magnitude 0, 0.5 and 1 times ``friction * F_z`` in ``n_directions`` directions.

    Returns
    -------
    rest : (3,) uT, the field at no contact (including the chip offset).
    peak : (3,) uT, max |B_x|, |B_y|, |B_z| over rest and all design loads.
    """
    sensor = DipoleTactileSensor() if sensor is None else sensor
    rest = sensor.field_at_chip(np.zeros((1, 3)))[0]
    angles = np.linspace(0.0, 2.0 * np.pi, n_directions, endpoint=False)
    loads = [np.zeros(3)]
    for fz in np.linspace(normal_force / 10.0, normal_force, 10):
        for mu in (0.0, 0.5 * friction, friction):
            loads += [np.array([mu * fz * np.cos(a), mu * fz * np.sin(a), fz]) for a in angles]
    field = sensor.field_at_chip(sensor.static_displacement(np.array(loads)))
    return rest, np.abs(field).max(axis=0)


@dataclass
class DipoleTactileSensor:
    """Point-dipole magnet in an Ecoflex hemisphere above an MLX90393.

    Attributes are physical parameters (mm, T, Pa, s, uT, degC); see the module
    docstring for the model.
    """

    magnet_diameter: float = 2.0
    magnet_thickness: float = 1.0
    remanence: float = 1.2
    magnet_height: float = 3.5
    hemisphere_radius: float = 5.0
    youngs_modulus: float = 69e3
    poisson_ratio: float = 0.49
    misalignment: tuple[float, float] = (0.05, -0.03)
    creep_tau: float = 0.01
    chip_offset: tuple[float, float, float] = (25.0, -18.0, 40.0)
    offset_drift: tuple[float, float, float] = (0.3, -0.2, 0.5)
    remanence_tc: float = -0.0012
    noise_ut: tuple[float, float] = (5.0, 8.0)
    config: Mlx90393Config = field(default_factory=default_sensor_config)

    @property
    def moment(self) -> float:
        """Dipole moment of the magnet, A m^2."""
        r = 0.5e-3 * self.magnet_diameter
        volume = np.pi * r * r * 1e-3 * self.magnet_thickness
        return self.remanence * volume / MU0

    @property
    def stiffness(self) -> tuple[float, float]:
        """(shear, normal) stiffness of the elastomer at the magnet, N/mm."""
        a = 1e-3 * self.hemisphere_radius
        length = 1e-3 * self.magnet_height
        area = np.pi * a * a
        shape = a / (2.0 * length)
        k_z = self.youngs_modulus * (1.0 + 2.0 * shape * shape) * area / length
        k_s = self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio)) * area / length
        return 1e-3 * k_s, 1e-3 * k_z

    @property
    def noise_std(self) -> np.ndarray:
        """Noise standard deviation of x, y, z at the configured OSR / DIG_FILT, (3,) uT."""
        averaged = 2.0**self.config.osr * (2.0 + 2.0**self.config.dig_filt)
        scale = np.sqrt(3.0 / averaged)  # 3 = averaging at OSR 0, DIG_FILT 0
        xy, z = self.noise_ut
        return scale * np.array([xy, xy, z])

    def static_displacement(self, force: np.ndarray) -> np.ndarray:
        """Magnet displacement under force (m, 3) N, (m, 3) mm."""
        force = np.atleast_2d(np.asarray(force, dtype=float))
        k_s, k_z = self.stiffness
        d = force / np.array([k_s, k_s, k_z])
        d[:, 2] *= -1.0  # pressing moves the magnet down, towards the chip
        if np.any(d[:, 2] <= -0.8 * self.magnet_height):
            raise ValueError("force compresses the elastomer beyond 80 %: out of the linear range")
        return d

    def displacement(self, t: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Viscoelastic displacement of the magnet for a force history, (m, 3) mm.

        Parameters
        ----------
        t : (m,) s, increasing.
        force : (m, 3) N.
        """
        static = self.static_displacement(force)
        if self.creep_tau <= 0.0:
            return static
        out = np.empty_like(static)
        out[0] = static[0]
        dt = np.diff(t)
        gain = dt / (self.creep_tau + dt)  # backward Euler of tau d' = d_s - d
        for k in range(1, len(t)):
            out[k] = out[k - 1] + gain[k - 1] * (static[k] - out[k - 1])
        return out

    def field_at_chip(self, displacement: np.ndarray, temperature: np.ndarray | None = None):
        """Noise-free field at the Hall element including the chip offset, (m, 3) uT.

        Parameters
        ----------
        displacement : (m, 3) mm, magnet displacement from rest.
        temperature : (m,) degC or None (25 degC).
        """
        d = np.atleast_2d(displacement)
        center = np.array([*self.misalignment, self.magnet_height]) + d  # mm
        tilt = d[:, :2] / (2.0 * self.magnet_height)
        direction = np.column_stack([tilt, np.ones(len(d))])
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        r = -center * 1e-3  # from magnet to chip, m
        dist = np.linalg.norm(r, axis=1, keepdims=True)
        r_hat = r / dist
        m_vec = self.moment * direction
        m_dot = np.sum(m_vec * r_hat, axis=1, keepdims=True)
        b = MU0 / (4.0 * np.pi) * (3.0 * m_dot * r_hat - m_vec) / dist**3 * 1e6
        dtemp = np.zeros(len(d)) if temperature is None else np.asarray(temperature) - 25.0
        b *= (1.0 + self.remanence_tc * dtemp)[:, None]
        return b + np.asarray(self.chip_offset) + np.outer(dtemp, self.offset_drift)

    def measure(
        self,
        t: np.ndarray,
        force: np.ndarray,
        rng: np.random.Generator,
        temperature: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Simulated chip output for a force history.

        Parameters
        ----------
        t : (m,) s.
        force : (m, 3) N.
        rng : noise source.
        temperature : (m,) degC or None.

        Returns
        -------
        words : (m, 3) raw 16-bit output words.
        field : (m, 3) uT, the words converted back (what the chip reports).
        """
        true = self.field_at_chip(self.displacement(t, force), temperature)
        noisy = true + rng.normal(size=true.shape) * self.noise_std
        words = self.config.to_words(noisy)
        return words, self.config.to_microtesla(words)


def press_sequence(
    n_presses: int,
    rng: np.random.Generator,
    rate_hz: float = 100.0,
    fz_max: float = 1.0,
    friction: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Load-cell force history of repeated presses with shear, as on a calibration rig.

    Each press rests 0.2-0.6 s, ramps (raised cosine) over 0.4-1.2 s to a target
    with F_z uniform in [0.05, 1] fz_max and a shear of random direction and
    magnitude up to ``friction * F_z`` (inside the friction cone), holds 0-0.3 s
    and releases over 0.4-1.2 s.

    Returns
    -------
    t : (m,) s.
    force : (m, 3) N.
    """
    if n_presses < 1 or rate_hz <= 0.0 or fz_max <= 0.0 or friction < 0.0:
        raise ValueError("need n_presses >= 1, rate_hz > 0, fz_max > 0, friction >= 0")
    dt = 1.0 / rate_hz
    pieces = []
    for _ in range(n_presses):
        fz = fz_max * rng.uniform(0.05, 1.0)
        angle = rng.uniform(-np.pi, np.pi)
        shear = friction * fz * np.sqrt(rng.uniform())
        target = np.array([shear * np.cos(angle), shear * np.sin(angle), fz])
        rest, up, hold, down = (
            rng.uniform(0.2, 0.6),
            rng.uniform(0.4, 1.2),
            rng.uniform(0.0, 0.3),
            rng.uniform(0.4, 1.2),
        )
        ramp_up = 0.5 - 0.5 * np.cos(np.pi * np.arange(0.0, up, dt) / up)
        ramp_down = 0.5 + 0.5 * np.cos(np.pi * np.arange(0.0, down, dt) / down)
        profile = np.concatenate(
            [np.zeros(int(rest / dt)), ramp_up, np.ones(int(hold / dt)), ramp_down]
        )
        pieces.append(np.outer(profile, target))
    force = np.vstack([*pieces, np.zeros((int(0.3 / dt), 3))])
    return np.arange(len(force)) * dt, force
