"""``TactileModel``: field -> force model of one tactile sensor, with save / load.

A model chains the sensor's signal conditioning (no-contact baseline, optional
temperature compensation; :class:`snake._core.TactileConditioning`) and the
paper's force polynomial fitted globally ("poly") or by moving least squares
("mls") (:class:`snake._core.TactileForceModel`). Fields are in uT, forces in N,
temperatures in degC. Files are versioned JSON (see ``docs/tactile.md``).
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from snake import _core
from snake._core import Mlx90393Config, TactileConditioning, TactileForceModel
from snake.tactile.selection import (
    DEFAULT_H_CANDIDATES,
    DEFAULT_ORDER_CANDIDATES,
    full_scale,
    select_hyperparameters,
)

log = logging.getLogger(__name__)

FORMAT = "snake.tactile_model"
FORMAT_VERSION = 1
# the chip settings a model was fitted under; a run with other settings is an error
_SENSOR_FIELDS = ("gain_sel", "res_x", "res_y", "res_z", "hallconf", "osr", "dig_filt", "tref",
                  "osr2", "burst_data_rate")


def sensor_to_dict(config: Mlx90393Config) -> dict[str, float]:
    """MLX90393 settings as a JSON-able dict."""
    return {name: getattr(config, name) for name in _SENSOR_FIELDS}


def sensor_from_dict(data: dict[str, Any]) -> Mlx90393Config:
    """Inverse of :func:`sensor_to_dict`; raises ValueError on unknown or bad fields."""
    unknown = set(data) - set(_SENSOR_FIELDS)
    if unknown:
        raise ValueError(f"unknown MLX90393 setting(s): {sorted(unknown)}")
    return Mlx90393Config(**data)


def _as_samples(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (m, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def _optional_vector(name: str, value: Any, m: int) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    if arr.shape != (m,):
        raise ValueError(f"{name} must have shape ({m},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file in the same directory and rename.

    An existing file is replaced in one step (``os.replace``) and never left
    half-written; on error the temporary file is removed.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class TactileModel:
    """Force model of one magnetic tactile sensor.

    Build with :meth:`fit` or :meth:`load`; evaluate with :meth:`predict` and
    :meth:`magnitude`.

    Attributes
    ----------
    core : snake._core.TactileForceModel
        The force polynomial (poly or MLS) on conditioned fields.
    conditioning : snake._core.TactileConditioning
        Baseline (uT) and temperature compensation applied before ``core``.
    sensor : snake._core.Mlx90393Config or None
        Chip settings the calibration data was taken with.
    stats : dict
        Fit statistics (training RMSE per axis in N, sample count, selection table...).
    full_scale : (3,) N
        Per-axis max |F| of the training forces.
    """

    def __init__(
        self,
        core: TactileForceModel,
        conditioning: TactileConditioning,
        sensor: Mlx90393Config | None = None,
        stats: dict | None = None,
        full_scale: Sequence[float] | None = None,
    ) -> None:
        self.core = core
        self.conditioning = conditioning
        self.sensor = sensor
        self.stats = dict(stats or {})
        self.full_scale = None if full_scale is None else np.asarray(full_scale, dtype=float)

    # ---- fitting -------------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        B: Any,
        F: Any,
        order: int | str = 3,
        method: str = "mls",
        *,
        h: float | str = "auto",
        weight: str = "wendland",
        grid: int = 0,
        min_support: float = 3.0,
        weights: Any = None,
        baseline: Any = "auto",
        temperature: Any = None,
        alpha: float = 0.0,
        contact_threshold: float | None = None,
        sensor: Mlx90393Config | None = None,
    ) -> TactileModel:
        """Fit a sensor's force model.

        Parameters
        ----------
        B : (m, 3) uT
            Measured fields, rows in time order (``"auto"`` choices validate on
            contiguous blocks of rows).
        F : (m, 3) N
            Reference forces (load cell), F_z > 0 pressing.
        order : int in [0, 8] or "auto"
            Polynomial order n; "auto" picks from 1..5 by held-out error.
        method : "mls" or "poly"
        h : float or "auto"
            MLS radius in normalized (Bz, Br) units (each spans 1 over the data);
            "auto" picks from :data:`DEFAULT_H_CANDIDATES` by held-out error.
        weight : "wendland" (compact support h) or "gaussian" (width h, cut at 3 h).
        grid : MLS grid nodes per axis, 0 for ceil(3 / h) + 1 in [8, 64].
        min_support : MLS effective samples per coefficient before a node's radius grows.
        weights : (m,) >= 0 or None, sample weights of the least-squares fits.
        baseline : "auto", (3,) uT, or None
            No-contact field to remove. "auto" averages the samples with
            |F| <= ``contact_threshold``; None removes nothing (B already zeroed).
        temperature : (m,) degC or None
            Enables temperature compensation (drift fitted on no-contact samples).
        alpha : 1/degC, relative field change with temperature (NdFeB: about -0.0012).
        contact_threshold : N, default 1 % of the largest |F|.
        sensor : chip settings to record in the model file.

        Returns
        -------
        TactileModel

        Raises
        ------
        ValueError
            On bad shapes, NaN, too few samples, singular fits, or no no-contact
            samples for ``baseline="auto"``.
        """
        B = _as_samples("B", B)
        F = _as_samples("F", F)
        if len(F) != len(B):
            raise ValueError(f"B has {len(B)} samples but F has {len(F)}")
        temperature = _optional_vector("temperature", temperature, len(B))
        conditioning = cls._baseline(B, F, baseline, temperature, alpha, contact_threshold)
        Bc = conditioning.apply(B, temperature)
        options = {"weight": weight, "grid": grid, "min_support": min_support}
        if weights is not None:
            options["weights"] = _optional_vector("weights", weights, len(B))
        selection = None
        if order == "auto" or (method == "mls" and h == "auto"):
            orders = DEFAULT_ORDER_CANDIDATES if order == "auto" else (order,)
            radii = DEFAULT_H_CANDIDATES if h == "auto" else (h,)
            best, table = select_hyperparameters(Bc, F, method, orders, radii, **options)
            order = best["order"]
            h = best["h"] if method == "mls" else 0.25
            selection = {"best": best, "candidates": table}
        elif isinstance(order, str) or (method == "mls" and isinstance(h, str)):
            raise ValueError(f"order and h must be numbers or 'auto', got {order!r}, {h!r}")
        core, stats = TactileForceModel.fit(
            Bc,
            F,
            method=method,
            order=int(order),
            h=float(h if method == "mls" else 0.25),
            **options,
        )
        stats["rmse"] = stats["rmse"].tolist()
        if selection is not None:
            stats["selection"] = selection
        log.info(
            "fitted %s order %d%s on %d samples: training RMSE %s N",
            method,
            core.order,
            f" h={core.h:.3g}" if method == "mls" else "",
            len(B),
            np.round(stats["rmse"], 4),
        )
        return cls(core, conditioning, sensor, stats, full_scale(F))

    @staticmethod
    def _baseline(B, F, baseline, temperature, alpha, contact_threshold) -> TactileConditioning:
        if isinstance(baseline, str):
            if baseline != "auto":
                raise ValueError(f"baseline must be 'auto', a (3,) field or None, got {baseline!r}")
            magnitude = np.linalg.norm(F, axis=1)
            threshold = 0.01 * magnitude.max() if contact_threshold is None else contact_threshold
            idle = magnitude <= threshold
            if not np.any(idle):
                raise ValueError(
                    f"baseline='auto' needs no-contact samples (|F| <= {threshold:.3g} N); "
                    "record some, or pass baseline= explicitly"
                )
            t_idle = None if temperature is None else temperature[idle]
            return TactileConditioning.from_no_contact(B[idle], t_idle, alpha)
        conditioning = TactileConditioning()
        if baseline is not None:
            conditioning.baseline = np.asarray(baseline, dtype=float)
        if temperature is not None:
            raise ValueError(
                "temperature compensation needs baseline='auto' (fitted on no-contact data)"
            )
        return conditioning

    # ---- evaluation ----------------------------------------------------------------
    def predict(self, B: Any, temperature: Any = None) -> np.ndarray:
        """Forces of measured fields.

        Parameters
        ----------
        B : (3,) or (m, 3) uT.
        temperature : (m,) degC (or a float for one sample) if the model is
            temperature compensated, else None.

        Returns
        -------
        (3,) or (m, 3) N: (F_x, F_y, F_z).
        """
        if temperature is None and not self.conditioning.use_temperature:
            return self.core.predict(self.conditioning.apply(B))
        t = np.atleast_1d(np.asarray(temperature, dtype=float)) if temperature is not None else None
        return self.core.predict(self.conditioning.apply(B, t))

    def magnitude(self, B: Any, temperature: Any = None) -> np.ndarray:
        """|F| = sqrt(F_x^2 + F_y^2 + F_z^2) of fields B (m, 3) uT, (m,) N (float for (3,))."""
        forces = self.predict(B, temperature)
        return np.linalg.norm(forces, axis=-1)

    def rezero(self, B: Any, temperature: Any = None) -> None:
        """Re-estimate the no-contact baseline from fresh no-contact fields B (k, 3) uT."""
        self.conditioning.rezero(_as_samples("B", B), temperature)

    @property
    def method(self) -> str:
        """'poly' or 'mls'."""
        return self.core.method

    @property
    def order(self) -> int:
        """Polynomial order n."""
        return self.core.order

    @property
    def h(self) -> float:
        """MLS radius (normalized units); 0 for poly."""
        return self.core.h

    # ---- persistence ---------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The JSON document of :meth:`save`."""
        state = self.core.state()
        c = self.conditioning
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "snake_version": _core.__version__,
            "units": {"B": "uT", "F": "N", "temperature": "degC", "h": "normalized (Bz, Br)"},
            "method": state["method"],
            "order": state["order"],
            "sensor": None if self.sensor is None else sensor_to_dict(self.sensor),
            "conditioning": {
                "baseline": c.baseline.tolist(),
                "drift": c.drift.tolist(),
                "t_ref": c.t_ref,
                "alpha": c.alpha,
                "use_temperature": c.use_temperature,
            },
            "model": {
                k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in state.items()
            },
            "full_scale": None if self.full_scale is None else self.full_scale.tolist(),
            "fit": self.stats,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TactileModel:
        """Inverse of :meth:`to_dict`; raises ValueError on a foreign or newer document."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"not a {FORMAT} document")
        version = data.get("version")
        if version != FORMAT_VERSION:
            raise ValueError(f"unsupported {FORMAT} version {version!r} (this is {FORMAT_VERSION})")
        try:
            state = dict(data["model"])
            for key in ("offset", "scale", "node_radius", "coef_z", "coef_r"):
                state[key] = np.asarray(state[key], dtype=float)
            state["grid"] = tuple(state["grid"])
            core = TactileForceModel.from_state(state)
            cond = data["conditioning"]
            conditioning = TactileConditioning()
            conditioning.baseline = np.asarray(cond["baseline"], dtype=float)
            conditioning.drift = np.asarray(cond["drift"], dtype=float)
            conditioning.t_ref = float(cond["t_ref"])
            conditioning.alpha = float(cond["alpha"])
            conditioning.use_temperature = bool(cond["use_temperature"])
            sensor = None if data.get("sensor") is None else sensor_from_dict(data["sensor"])
        except (KeyError, TypeError) as err:
            raise ValueError(f"malformed {FORMAT} document: {err!r}") from err
        return cls(core, conditioning, sensor, data.get("fit"), data.get("full_scale"))

    def save(self, path: str | os.PathLike) -> None:
        """Write the model as versioned JSON, atomically (temporary file + rename)."""
        atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike) -> TactileModel:
        """Read a model written by :meth:`save`; ValueError names the file on bad content."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
            return cls.from_dict(data)
        except (json.JSONDecodeError, ValueError) as err:
            raise ValueError(f"{path}: {err}") from err

    def __repr__(self) -> str:
        h = f", h={self.h:.3g}" if self.method == "mls" else ""
        return f"TactileModel(method={self.method!r}, order={self.order}{h})"
