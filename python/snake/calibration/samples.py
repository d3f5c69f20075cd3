"""Reading calibration CSV files (format: ``docs/tactile.md``).

Every problem is reported as a ValueError naming the file and the line.
"""

from __future__ import annotations

import csv
import logging
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from snake._core import Mlx90393Config

log = logging.getLogger(__name__)

FIELD_UT = ("bx", "by", "bz")
FIELD_RAW = ("bx_raw", "by_raw", "bz_raw")
FORCE = ("fx", "fy", "fz")
REQUIRED = ("timestamp", "sensor_id", *FORCE)
OPTIONAL = ("temperature", "t_raw")
PROGRESS_ROWS = 100_000
#: Most sensor ids one --sensors expression may name (the robot has 12; a bound
#: keeps "0-2000000000" from building a set of 2e9 ids).
MAX_SENSOR_IDS = 4096
#: Decimal numbers as written by instruments: no underscores, hex, nan or inf, which
#: Python's float() would also take.
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")
#: Plausible |B| of a magnetic tactile sensor in uT: the embedded magnet gives mT-scale
#: fields, the earth alone about 25-65 uT. A sensor whose largest |B| stays below this
#: was almost certainly logged in mT; above MAX_FIELD_UT (beyond any MLX90393 range,
#: +-50 mT per axis) in nT.
MIN_PEAK_FIELD_UT = 100.0
MAX_FIELD_UT = 1.0e5


@dataclass
class SensorSamples:
    """All samples of one sensor, sorted by time.

    Attributes
    ----------
    sensor_id : int
    t : (m,) s
    B : (m, 3) uT
    F : (m, 3) N
    temperature : (m,) degC or None
    sources : files the samples came from
    """

    sensor_id: int
    t: np.ndarray
    B: np.ndarray
    F: np.ndarray
    temperature: np.ndarray | None
    sources: list[str]


def parse_sensor_ids(text: str) -> list[int]:
    """'0-11' or '0,2,5-7' -> sorted list of ids (non-negative, at most MAX_SENSOR_IDS)."""
    usage = f"sensor ids must look like '0-11' or '0,2,5' (ids >= 0), got {text!r}"
    ranges = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        if not _INTEGER.fullmatch(lo) or (dash and not _INTEGER.fullmatch(hi)):
            raise ValueError(usage)
        a, b = int(lo), int(hi) if dash else int(lo)
        if a < 0 or b < a:
            raise ValueError(usage)
        ranges.append((a, b))
    if sum(b - a + 1 for a, b in ranges) > MAX_SENSOR_IDS:
        raise ValueError(f"{text!r} names more than {MAX_SENSOR_IDS} sensor ids")
    return sorted({k for a, b in ranges for k in range(a, b + 1)})


def _decoded_lines(handle, path: str) -> Iterator[str]:
    """Lines of a binary file as text: a UTF-8 BOM is dropped, bad bytes name the line."""
    for n, raw in enumerate(handle, start=1):
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise ValueError(
                f"{path}:{n}: not UTF-8 text (byte {err.start + 1} of the line)") from None
        yield line[1:] if n == 1 and line.startswith("\ufeff") else line


def _lines_with_progress(handle, path: str, size: int) -> Iterator[str]:
    done = 0
    for count, line in enumerate(handle, start=1):
        done += len(line)
        if count % PROGRESS_ROWS == 0:
            log.info("%s: %d lines read (%.0f %%)", path, count, 100.0 * done / max(size, 1))
        yield line


def read_csv(
    path: str | os.PathLike, known_ids: Iterable[int], config: Mlx90393Config | None
) -> dict[int, dict[str, list]]:
    """Parse one file into per-sensor column lists (still unsorted).

    Raw-word columns (``bx_raw`` ...) need ``config``; ``t_raw`` (temperature word)
    too. Raises ValueError ``"<file>:<line>: <problem>"``.
    """
    path = str(path)
    known = set(known_ids)
    out: dict[int, dict[str, list]] = {}
    try:
        if Path(path).is_dir():
            raise IsADirectoryError(21, "is a directory, expected a CSV file")
        size = Path(path).stat().st_size
        handle = open(path, "rb")  # closed by the with below
    except OSError as err:
        raise ValueError(f"{path}: cannot read: {err.strerror or err}") from None
    with handle:
        lines = _lines_with_progress(_decoded_lines(handle, path), path, size)
        numbered = ((n, ln) for n, ln in enumerate(lines, start=1))
        content = ((n, ln) for n, ln in numbered if ln.strip() and not ln.lstrip().startswith("#"))
        line_numbers: list[int] = []

        def rows() -> Iterator[str]:
            for n, ln in content:
                line_numbers.append(n)
                yield ln

        reader = csv.reader(rows())
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: empty file (no header line)")
        header = [h.strip().lower() for h in header]
        where = f"{path}:{line_numbers[-1]}"
        repeated = sorted({h for h in header if header.count(h) > 1})
        if repeated:
            raise ValueError(f"{where}: duplicated column(s) {', '.join(repeated)}")
        missing = [c for c in REQUIRED if c not in header]
        if missing:
            raise ValueError(f"{where}: missing column(s) {', '.join(missing)}")
        has_ut = all(c in header for c in FIELD_UT)
        has_raw = all(c in header for c in FIELD_RAW)
        if has_ut == has_raw:
            raise ValueError(
                f"{where}: need either the columns bx, by, bz (uT) or bx_raw, by_raw, bz_raw "
                "(MLX90393 words), exactly one of the two sets"
            )
        if (has_raw or "t_raw" in header) and config is None:
            raise ValueError(f"{where}: raw-word columns need the MLX90393 settings")
        field_cols = FIELD_UT if has_ut else FIELD_RAW
        temp_col = (
            "temperature" if "temperature" in header else ("t_raw" if "t_raw" in header else None)
        )
        columns = ["timestamp", *field_cols, *FORCE] + ([temp_col] if temp_col else [])
        index = {c: header.index(c) for c in [*columns, "sensor_id"]}
        for row in reader:
            where = f"{path}:{line_numbers[-1]}"
            if len(row) != len(header):
                raise ValueError(f"{where}: {len(row)} cells, the header has {len(header)}")
            cell = row[index["sensor_id"]].strip()
            if not _INTEGER.fullmatch(cell):
                raise ValueError(f"{where}: sensor_id {cell!r} is not an integer")
            sid = int(cell)
            if sid not in known:
                raise ValueError(f"{where}: unknown sensor id {sid} (known: {sorted(known)})")
            values = []
            for c in columns:
                cell = row[index[c]].strip()
                if not _NUMBER.fullmatch(cell):
                    raise ValueError(f"{where}: column {c}: {cell!r} is not a decimal number")
                v = float(cell)
                if not np.isfinite(v):
                    raise ValueError(f"{where}: column {c}: {cell!r} is out of range")
                values.append(v)
            cols = out.setdefault(sid, {"t": [], "B": [], "F": [], "T": [], "lines": []})
            cols["t"].append(values[0])
            cols["B"].append(values[1:4])
            cols["F"].append(values[4:7])
            if temp_col:
                cols["T"].append(values[7])
            cols["lines"].append(line_numbers[-1])
        if not out:
            raise ValueError(f"{path}: no data rows after the header")
        for sid, cols in out.items():
            cols["raw"] = has_raw
            cols["temp_kind"] = temp_col
            cols["path"] = path
            if has_raw:
                try:
                    cols["B"] = config.to_microtesla(np.asarray(cols["B"])).tolist()
                except ValueError as err:
                    raise ValueError(f"{path}: sensor {sid}: {err}") from err
            if temp_col == "t_raw":
                cols["T"] = config.temperature(np.asarray(cols["T"])).tolist()
            _check_field_units(np.asarray(cols["B"], dtype=float), f"{path}: sensor {sid}")
    return out


def _check_field_units(B: np.ndarray, where: str) -> None:
    """Catch fields logged in mT (or nT) under the uT columns: ValueError."""
    magnitude = np.max(np.abs(B), axis=1)  # largest component: no overflow on 1e300 glitches
    peak = float(np.median(np.sort(magnitude)[-max(1, len(magnitude) // 100):]))
    if peak < MIN_PEAK_FIELD_UT:
        raise ValueError(
            f"{where}: the largest field components are only about {peak:.3g} uT; a sensor "
            f"with its magnet reads at least {MIN_PEAK_FIELD_UT:g} uT, so these look like mT "
            "(the bx, by, bz columns are in uT: multiply by 1000)")
    typical = float(np.median(magnitude))
    if typical > MAX_FIELD_UT:
        raise ValueError(
            f"{where}: the typical field component is {typical:.3g} uT, beyond any MLX90393 range "
            f"({MAX_FIELD_UT:g} uT); are these nT? (the columns are in uT)")


def read_samples(
    paths: Sequence[str | os.PathLike],
    known_ids: Iterable[int] = range(12),
    config: Mlx90393Config | None = None,
) -> dict[int, SensorSamples]:
    """Read and merge calibration files, per sensor, sorted by time.

    Parameters
    ----------
    paths : CSV files.
    known_ids : accepted sensor ids (the robot has 12: 0..11).
    config : MLX90393 settings, needed for raw-word columns.

    Returns
    -------
    dict sensor id -> :class:`SensorSamples`.
    """
    if not paths:
        raise ValueError("no input files given")
    known = list(known_ids)
    merged: dict[int, list[dict]] = {}
    for path in paths:
        for sid, cols in read_csv(path, known, config).items():
            merged.setdefault(sid, []).append(cols)
    result: dict[int, SensorSamples] = {}
    for sid, parts in sorted(merged.items()):
        with_t = [bool(p["T"]) for p in parts]
        if any(with_t) and not all(with_t):
            names = ", ".join(p["path"] for p in parts)
            raise ValueError(f"{names}: sensor {sid} has temperatures in some files but not all")
        t = np.concatenate([np.asarray(p["t"]) for p in parts])
        order = np.argsort(t, kind="stable")
        B = np.concatenate([np.asarray(p["B"], dtype=float) for p in parts])[order]
        F = np.concatenate([np.asarray(p["F"], dtype=float) for p in parts])[order]
        T = np.concatenate([np.asarray(p["T"]) for p in parts])[order] if all(with_t) else None
        t = t[order]
        dup = np.flatnonzero(np.diff(t) == 0.0)
        if len(dup):
            lines = np.concatenate([np.asarray(p["lines"]) for p in parts])[order]
            paths_of = np.concatenate([[p["path"]] * len(p["t"]) for p in parts])[order]
            k = dup[0] + 1
            raise ValueError(
                f"{paths_of[k]}:{lines[k]}: sensor {sid} has two samples at timestamp {t[k]}"
            )
        result[sid] = SensorSamples(sid, t, B, F, T, sorted({p["path"] for p in parts}))
    return result
