"""``TactileModel``: field -> force model of one tactile sensor, with save / load.

A model chains the sensor's signal conditioning (no-contact baseline, optional
temperature compensation; :class:`snake._core.TactileConditioning`) and the
paper's force polynomial fitted globally ("poly") or by moving least squares
("mls") (:class:`snake._core.TactileForceModel`). Fields are in uT, forces in N,
temperatures in degC. Files are versioned JSON (see ``docs/tactile.md``).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from snake import _core
from snake._core import Mlx90393Config, TactileConditioning, TactileForceModel
from snake.fileio import atomic_write_text, dumps_json, loads_json, read_text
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


# ---- strict schema of the model file ------------------------------------------------
# Each entry: field -> check(value) raising ValueError with the problem; a dict is a
# nested record. A new field of the document is one more line here (and in to_dict),
# wrapped in may_be_absent() if files written before it must still load. Bounds are
# generous physical limits: they catch corrupt files, not unusual calibrations.
MAX_FIELD_UT = 1.0e5  # |B| of any MLX90393 setting is below 50 mT
MAX_COEFFICIENT = 1.0e9  # coefficients act on normalized (Bz, Br) in [0, 1]; N-scale outputs
MAX_FORCE_N = 1.0e4


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(lo: float, hi: float) -> Callable[[Any], None]:
    def check(value: Any) -> None:
        if not _is_number(value):
            raise ValueError(f"must be a number, got {type(value).__name__}")
        if not np.isfinite(value) or not lo <= value <= hi:
            raise ValueError(f"must be finite and in [{lo:g}, {hi:g}], got {value!r}")

    return check


def _integer(lo: int, hi: int) -> Callable[[Any], None]:
    def check(value: Any) -> None:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ValueError(f"must be an integer, got {value!r}")
        if not lo <= value <= hi:
            raise ValueError(f"must be in [{lo}, {hi}], got {value}")

    return check


def _array(shape: tuple, bound: float, positive: bool = False) -> Callable[[Any], None]:
    """A nested list of numbers; ``None`` in ``shape`` is any length >= 1."""

    def check(value: Any) -> None:
        def walk(v: Any, depth: int) -> None:
            if depth == len(shape):
                if not _is_number(v):
                    raise ValueError(f"must hold numbers only, got {type(v).__name__}")
                return
            if not isinstance(v, list) or (shape[depth] or len(v) or 1) != len(v) or not v:
                raise ValueError(f"must be a nested list of shape {shape}")
            for item in v:
                walk(item, depth + 1)

        walk(value, 0)
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError("contains NaN or inf")
        if np.any(np.abs(arr) > bound):
            raise ValueError(f"has |value| {np.abs(arr).max():.3g} above {bound:g}")
        if positive and np.any(arr <= 0):
            raise ValueError("must be > 0 everywhere")

    return check


def _one_of(*choices: Any) -> Callable[[Any], None]:
    def check(value: Any) -> None:
        if not any(type(value) is type(c) and value == c for c in choices):
            raise ValueError(f"must be one of {list(choices)}, got {value!r}")

    return check


def _of_type(kind: type, optional: bool = False) -> Callable[[Any], None]:
    def check(value: Any) -> None:
        if not (isinstance(value, kind) or (optional and value is None)):
            raise ValueError(f"must be a {kind.__name__}{' or null' if optional else ''}")

    return check


def _optional(check: Callable[[Any], None]) -> Callable[[Any], None]:
    return lambda value: None if value is None else check(value)


def may_be_absent(check: Callable[[Any], None]) -> Callable[[Any], None]:
    """Mark a field that older files lack (a field added after version 1 was released)."""

    def wrapped(value: Any) -> None:
        check(value)

    wrapped.may_be_absent = True  # type: ignore[attr-defined]
    return wrapped


def _record(fields: dict[str, Callable[[Any], None]], optional: bool = False):
    def check(value: Any) -> None:
        if value is None and optional:
            return
        _check_record(value, fields, "")

    return check


def _check_record(value: Any, fields: dict, where: str) -> None:
    if not isinstance(value, dict):
        raise ValueError(f"{where.rstrip('.') or 'document'}: must be a JSON object")
    unknown = sorted(set(value) - set(fields))
    if unknown:
        raise ValueError(f"{where}{unknown[0]}: unknown field")
    for name, check in fields.items():
        if name not in value:
            if getattr(check, "may_be_absent", False):
                continue
            raise ValueError(f"{where}{name}: missing")
        if isinstance(check, dict):
            _check_record(value[name], check, f"{where}{name}.")
            continue
        try:
            check(value[name])
        except ValueError as err:
            raise ValueError(f"{where}{name}: {err}") from None


SENSOR_SCHEMA: dict[str, Any] = {
    "gain_sel": _integer(0, 7), "res_x": _integer(0, 3), "res_y": _integer(0, 3),
    "res_z": _integer(0, 3), "hallconf": _integer(0, 15), "osr": _integer(0, 3),
    "dig_filt": _integer(0, 7), "tref": _number(0.0, 65535.0),
    # optional: a model file without the MLX90393 configuration record lacks them
    "osr2": may_be_absent(_integer(0, 3)), "burst_data_rate": may_be_absent(_integer(0, 63)),
}

SCHEMA: dict[str, Any] = {
    "format": _one_of(FORMAT),
    "version": _one_of(FORMAT_VERSION),
    "snake_version": _of_type(str),
    "units": _of_type(dict),
    "method": _one_of("poly", "mls"),
    "order": _integer(0, 8),
    "sensor": _record(SENSOR_SCHEMA, optional=True),
    "conditioning": {
        "baseline": _array((3,), MAX_FIELD_UT),
        "drift": _array((3,), MAX_FIELD_UT),
        "t_ref": _number(-100.0, 200.0),  # degC, beyond any chip's operating range
        "alpha": _number(-0.1, 0.1),  # 1/degC; NdFeB is about -0.0012
        "use_temperature": _one_of(True, False),
    },
    "model": {
        "method": _one_of("poly", "mls"),
        "order": _integer(0, 8),
        "weight": _one_of("wendland", "gaussian"),
        "h": _number(0.0, 1.0e3),
        "offset": _array((2,), MAX_FIELD_UT),
        "scale": _array((2,), MAX_FIELD_UT, positive=True),
        "br_epsilon": _number(0.0, 1.0),
        "grid": _array((2,), 4096, positive=True),
        "node_radius": _array((None,), 1.0e3, positive=True),
        "coef_z": _array((None, None), MAX_COEFFICIENT),
        "coef_r": _array((None, None), MAX_COEFFICIENT),
    },
    "full_scale": _optional(_array((3,), MAX_FORCE_N, positive=True)),
    "fit": _of_type(dict, optional=True),
}


def _check_document(data: Any) -> None:
    """Validate a model document against :data:`SCHEMA`; ValueError names the field."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} document")
    version = data.get("version")
    if version != FORMAT_VERSION or not isinstance(version, int) or isinstance(version, bool):
        raise ValueError(
            f"version: unsupported {FORMAT} version {version!r} (this is {FORMAT_VERSION})")
    _check_record(data, SCHEMA, "")
    if data["model"]["method"] != data["method"] or data["model"]["order"] != data["order"]:
        raise ValueError("method/order: differ between the document and its model")
    grid = data["model"]["grid"]
    if any(not isinstance(g, int) or isinstance(g, bool) for g in grid):
        raise ValueError("model.grid: must be two integers")


def _check_predictions(model: TactileModel) -> None:
    """Forces over the calibrated field range must be finite and of plausible size.

    Probes the corners and centre of the normalized (Bz, Br) box the model was
    fitted on (offset + [0, 1] * scale), mapped back to fields around the baseline.
    """
    state = model.core.state()
    bz0, br0 = state["offset"]
    sz, sr = state["scale"]
    probes = []
    for u in (0.0, 0.5, 1.0):
        for v in (0.0, 0.5, 1.0):
            bz, br = bz0 + u * sz, max(br0 + v * sr, 0.0)
            probes.append((br, 0.0, bz))
    fields = np.asarray(probes) + model.conditioning.baseline
    temperature = (np.full(len(fields), model.conditioning.t_ref)
                   if model.conditioning.use_temperature else None)
    forces = model.predict(fields, temperature)
    worst = float(np.max(np.abs(forces))) if np.all(np.isfinite(forces)) else np.inf
    if not worst <= MAX_FORCE_N:
        raise ValueError(
            f"model: predictions over the calibrated range reach {worst:.3g} N "
            f"(limit {MAX_FORCE_N:g} N); the coefficients are corrupt")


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
    def from_dict(cls, data: Any) -> TactileModel:
        """Inverse of :meth:`to_dict`, checked against the strict schema (:data:`SCHEMA`).

        Raises ValueError naming the first bad field (``conditioning.t_ref: ...``)
        on a foreign or newer document, a wrong type, a non-finite or out-of-range
        number, or a model whose predictions over its calibrated range are not finite.
        """
        _check_document(data)
        state = dict(data["model"])
        for key in ("offset", "scale", "node_radius", "coef_z", "coef_r"):
            state[key] = np.asarray(state[key], dtype=float)
        state["grid"] = tuple(state["grid"])
        try:
            core = TactileForceModel.from_state(state)
        except ValueError as err:
            raise ValueError(f"model: {err}") from err
        cond = data["conditioning"]
        conditioning = TactileConditioning()
        conditioning.baseline = np.asarray(cond["baseline"], dtype=float)
        conditioning.drift = np.asarray(cond["drift"], dtype=float)
        conditioning.t_ref = float(cond["t_ref"])
        conditioning.alpha = float(cond["alpha"])
        conditioning.use_temperature = cond["use_temperature"]
        try:
            sensor = None if data.get("sensor") is None else sensor_from_dict(data["sensor"])
        except (ValueError, TypeError) as err:
            raise ValueError(f"sensor: {err}") from err
        model = cls(core, conditioning, sensor, data.get("fit"), data.get("full_scale"))
        _check_predictions(model)
        return model

    def save(self, path: str | os.PathLike) -> None:
        """Write the model as strict versioned JSON, atomically (temporary file + rename).

        Raises ValueError (nothing written) if the document would not pass :meth:`load`.
        """
        text = dumps_json(self.to_dict())
        _check_document(loads_json(text))
        atomic_write_text(path, text)

    @classmethod
    def load(cls, path: str | os.PathLike) -> TactileModel:
        """Read a model written by :meth:`save`.

        Raises
        ------
        ValueError
            ``"<file>: <field>: <problem>"`` on unreadable, non-strict or invalid
            content (also a directory, a permission error or deep nesting).
        """
        try:
            return cls.from_dict(loads_json(read_text(path)))
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from err

    def __repr__(self) -> str:
        h = f", h={self.h:.3g}" if self.method == "mls" else ""
        return f"TactileModel(method={self.method!r}, order={self.order}{h})"
