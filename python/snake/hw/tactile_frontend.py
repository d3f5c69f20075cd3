"""Host-side tactile front end: raw MLX90393 counts of the 12 sensors -> forces -> contact vector.

Per host period: counts -> uT (``counts * Mlx90393Config.sensitivity()``) -> force magnitude
per sensor (:class:`snake.TactileModel`, one per sensor or one for all) ->
contact gate -> ``snake.normalize_force`` -> ``snake.contact_vector`` N (5,)
(:class:`snake.tactile.ContactSignals`, the envs' own step) from the simulated chips.

Without a tactile calibration the force model is :func:`default_tactile_model`: the
paper's polynomial (order 3) fitted to the synthetic dipole sensor
(:class:`snake.DipoleTactileSensor`, default parameters; 60 presses up to 2.5 N with
shear up to 0.3 F_z). On normal presses it reads 0.045 / 0.28 / 1.02 / 1.99 N for
0.05 / 0.3 / 1 / 2 N. It matches the sim's chips exactly and real chips only roughly:
calibrate real sensors (``snake calibrate``) and pass the model files.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence

import numpy as np

import snake
from snake.hw import protocol as p
from snake.hw.link import RobotState
from snake.tactile import (
    CONTACT_OFF_FORCE,
    CONTACT_ON_FORCE,
    ContactSignals,
    DipoleTactileSensor,
    TactileModel,
    press_sequence,
)

__all__ = ["TactileFrontEnd", "TareError", "default_tactile_model", "same_sensor_config"]

#: Largest force [N] a sensor may read during the rest frames, measured against their own
#: mean after the re-zero: more means the reading varied as under contact (or the robot
#: moved), and the tare is refused. 0.1 N is 2.5 x the smallest press the default model
#: resolves (0.045 N for 0.05 N) and far above the chip noise at rest (about 0.01 N).
TARE_MAX_REST_FORCE_N = 0.1


class TareError(ValueError):
    """The rest frames were not at rest (contact, motion, fault): no re-zero."""


@functools.lru_cache(maxsize=4)
def default_tactile_model(seed: int = 0):
    """The documented default force model: fitted to the default dipole sensor.

    Parameters
    ----------
    seed : int
        Seed of the synthetic calibration run (deterministic).

    Returns
    -------
    snake.TactileModel
        Order-3 global polynomial; see the module docstring for its accuracy.
    """
    sensor = DipoleTactileSensor()
    rng = np.random.default_rng(seed)
    t, force = press_sequence(60, rng, rate_hz=100.0, fz_max=2.5, friction=0.3)
    _, field_ut = sensor.measure(t, force, rng)
    return TactileModel.fit(field_ut, force, order=3, method="poly", sensor=sensor.config)


def same_sensor_config(a, b) -> bool:
    """True when two ``Mlx90393Config`` convert counts identically (all fields but TREF)."""
    fields = ("gain_sel", "res_x", "res_y", "res_z", "hallconf", "osr", "dig_filt", "osr2",
              "burst_data_rate")
    return all(getattr(a, f) == getattr(b, f) for f in fields)


class TactileFrontEnd:
    """Raw counts of the 12 sensors -> forces [N] -> normalized signals -> contact vector.

    Parameters
    ----------
    models : TactileModel or sequence of 12 TactileModel, optional
        Force models (one for all sensors, or one per sensor in protocol order);
        :func:`default_tactile_model` when None.
    chip : snake.Mlx90393Config, optional
        Chip settings the counts are taken with: the robot's one configuration
        (``Mlx90393Config()``, firmware/common/sensor_config.h) unless given. A
        model fitted under other settings raises ValueError. A SATURATED sample
        gives the force of the clipped field: a lower bound of the true force.
    force_gain : float
        Gain ``a`` of ``snake.normalize_force`` [1/N] (envs: 4).
    on_force, off_force : float
        Contact gate thresholds [N] (:class:`snake.ContactGate`; a policy's settings give
        them).
    max_age : float
        A sensor whose last frame is older than this [s], never seen, or flagged FAULT
        reads zero force.
    """

    def __init__(self, models=None, chip=None, force_gain: float = 4.0,
                 max_age: float = 0.5, on_force: float = CONTACT_ON_FORCE,
                 off_force: float = CONTACT_OFF_FORCE) -> None:
        if models is None:
            models = default_tactile_model()
        self.models = list(models) if isinstance(models, Sequence) else [models]
        if len(self.models) not in (1, p.NUM_SENSORS):
            raise ValueError(f"need 1 or {p.NUM_SENSORS} tactile models, got {len(self.models)}")
        if chip is None:
            chip = snake.Mlx90393Config()
        for i, m in enumerate(self.models):
            if m.sensor is not None and not same_sensor_config(m.sensor, chip):
                raise ValueError(f"tactile model {i} was fitted under {m.sensor!r}, but the "
                                 f"sensors run with {chip!r}: recalibrate")
        self.chip = chip
        self.sensitivity = np.asarray(chip.sensitivity(), float)
        self.force_gain = float(force_gain)
        self.signals = ContactSignals(self.force_gain, on_force, off_force)
        self.max_age = float(max_age)
        self.faults = 0
        self.tared = False
        self.field_shift = np.zeros((p.NUM_SENSORS, 3))  # uT, set by tare()

    def forces(self, state: RobotState, now: float | None = None) -> np.ndarray:
        """Force magnitude per sensor [N], shape (12,), protocol order (left 0..5, right)."""
        now = time.monotonic() if now is None else now
        field_ut = state.counts.astype(float) * self.sensitivity + self.field_shift
        if len(self.models) == 1:
            f = np.asarray(self.models[0].magnitude(field_ut), float)
        else:
            f = np.array([float(m.magnitude(field_ut[i])) for i, m in enumerate(self.models)])
        ok = (np.isfinite(state.sensor_stamp) & (now - state.sensor_stamp <= self.max_age)
              & ((state.sensor_flags & p.SENSOR_FLAG_FAULT) == 0))
        self.faults += int(np.count_nonzero(~ok & np.isfinite(state.sensor_stamp)))
        return np.where(ok & np.isfinite(f), f, 0.0)

    def tare(self, counts: np.ndarray, flags: np.ndarray | None = None,
             max_rest_force_n: float = TARE_MAX_REST_FORCE_N) -> np.ndarray:
        """Re-zero each sensor's no-contact baseline from frames at rest.

        Parameters
        ----------
        counts : ndarray, shape (k, 12, 3), int
            Raw counts of ``k >= 3`` frame sets taken with nothing touching the robot.
        flags : ndarray, shape (k, 12), int, optional
            Their SENSOR_FLAG_* bits: a FAULT or SATURATED sample refuses the tare.
        max_rest_force_n : float
            A sensor reading more than this [N] in any rest frame after the re-zero
            (i.e. its field varied as under contact) refuses the tare.

        Returns
        -------
        ndarray, shape (12,)
            The largest rest force per sensor after the re-zero [N].

        Raises
        ------
        TareError
            Nothing is changed then.
        """
        counts = np.asarray(counts, float)
        if counts.ndim != 3 or counts.shape[1:] != (p.NUM_SENSORS, 3) or len(counts) < 3:
            raise TareError(f"tare needs (k >= 3, 12, 3) counts, got shape {counts.shape}")
        if flags is not None:
            bad = np.asarray(flags) & (p.SENSOR_FLAG_FAULT | p.SENSOR_FLAG_SATURATED)
            if np.any(bad):
                raise TareError("tare refused: sensors "
                                f"{sorted(set(np.nonzero(bad)[1].tolist()))} faulted or saturated")
        field_ut = counts * self.sensitivity
        # the models subtract their own no-contact baseline: shift each sensor's field so
        # that its mean at rest lands on that baseline (a re-zero in field space)
        baselines = np.array([np.asarray(self._model(i).conditioning.baseline, float)
                              for i in range(p.NUM_SENSORS)])
        shift = baselines - field_ut.mean(axis=0)
        shifted = field_ut + shift
        worst = np.array([float(np.max(self._model(i).magnitude(shifted[:, i])))
                          for i in range(p.NUM_SENSORS)])
        if np.any(worst > max_rest_force_n):
            moving = np.flatnonzero(worst > max_rest_force_n).tolist()
            raise TareError(f"tare refused: sensors {moving} vary as in contact (up to "
                            f"{worst.max():.2f} N > {max_rest_force_n} N); keep the robot "
                            "untouched and still, or run without the tare")
        self.field_shift = shift
        self.tared = True
        return worst

    def _model(self, i: int):
        return self.models[0 if len(self.models) == 1 else i]

    def contact(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(sigma_left (6,), sigma_right (6,), N (5,))`` of forces (12,) [N]; updates the gate."""
        forces = np.asarray(forces, float)
        return self.signals(forces[: p.SENSORS_PER_SIDE], forces[p.SENSORS_PER_SIDE :])
