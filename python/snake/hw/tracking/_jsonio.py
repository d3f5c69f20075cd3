"""Strict reading of the tracking JSON files (camera.json, floor_pose.json, layout.json).

The files come from outside (edited by hand, copied between machines): every key is checked,
unknown keys are refused (a typo such as ``body_marker_heigth`` must not silently fall back to
a default), numbers must be finite and arrays must have the documented shape.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from snake.fileio import read_json

#: Larger tracking files are refused (they are a few kB).
MAX_BYTES = 1 << 20


def read_object(path: str | Path, required: set[str], optional: set[str]) -> dict:
    """The JSON object in ``path`` with exactly the allowed keys; ValueError otherwise.

    NaN is read (an unknown RMS is written as NaN); :func:`number` refuses it elsewhere.
    """
    data = read_json(path, max_bytes=MAX_BYTES, allow_nan=True)
    return check_keys(data, required, optional, str(path))


def check_keys(data: object, required: set[str], optional: set[str], where: str) -> dict:
    """``data`` as a dict with all ``required`` and only allowed keys; ValueError otherwise."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a JSON object")
    missing = required - data.keys()
    unknown = data.keys() - required - optional
    if missing:
        raise ValueError(f"{where}: missing {sorted(missing)}")
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)} (allowed: "
                         f"{sorted(required | optional)})")
    return data


def number(value: object, where: str, allow_nan: bool = False) -> float:
    """A finite JSON number (``NaN`` too if ``allow_nan``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{where}: expected a number, got {value!r}")
    if not math.isfinite(value) and not (allow_nan and math.isnan(value)):
        raise ValueError(f"{where}: not finite")
    return float(value)


def integer(value: object, where: str, low: int = 0, high: int = 1 << 20) -> int:
    """A JSON integer in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{where}: expected an integer in [{low}, {high}], got {value!r}")
    return int(value)


def array(value: object, shape: tuple[int, ...], where: str) -> np.ndarray:
    """A finite float array of exactly ``shape`` from nested JSON lists."""
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected numbers of shape {shape}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: expected finite numbers of shape {shape}, got shape "
                         f"{a.shape}")
    return a
