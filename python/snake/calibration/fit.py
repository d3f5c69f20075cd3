"""Fit every tactile sensor from load-cell CSV data (:func:`calibrate`, ``snake calibrate``).

All input is read and validated, samples
outside the load-cell and field ranges are dropped (and counted), every sensor is
fitted and its model checked on its own data before anything is written. The output
directory then changes as one transaction: everything is built in a temporary sibling
directory (with ``manifest.json``) which replaces the old one in a rename.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import re
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from snake._core import Mlx90393Config, tactile_basis_size
from snake.calibration import report
from snake.calibration.metrics import heldout_metrics
from snake.calibration.samples import MAX_FIELD_UT, SensorSamples, read_samples
from snake.fileio import dumps_json, loads_json
from snake.progress import expect, tick
from snake.tactile.model import TactileModel
from snake.tactile.selection import DEFAULT_ORDER_CANDIDATES, block_split

log = logging.getLogger(__name__)

#: Fewest training samples per coefficient of the largest order tried.
MIN_SAMPLES_PER_COEFFICIENT = 3
#: Default rated range of the load cell per axis, N. A sample beyond it (or a field
#: component beyond MAX_FIELD_UT) is non-physical (a glitch, a unit slip) and dropped.
DEFAULT_FORCE_RANGE_N = 50.0
#: Sanity bounds of a fitted model on its own training data: RMSE at most this
#: fraction of the per-axis full scale (predicting 0 N scores about 0.3-0.6) and no
#: prediction beyond this multiple of the largest measured |F|.
MAX_TRAIN_RMSE_FRACTION = 1.0
MAX_PREDICTION_RATIO = 3.0
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "snake.calibration_manifest"
#: Files calibrate writes; an output directory holding anything else is refused.
_OUTPUT_FILE = re.compile(r"sensor_\d+(\.json|_heldout\.png)|report\.(md|json)|manifest\.json")


def physical_mask(s: SensorSamples, force_range: float) -> tuple[np.ndarray, dict[str, int]]:
    """Samples inside the load-cell and field ranges.

    Parameters
    ----------
    s : one sensor's samples.
    force_range : N, rated per-axis range of the load cell.

    Returns
    -------
    (m,) bool mask of kept samples and the counts ``{"force": n, "field": n}`` of
    samples dropped for each reason (a sample out on both counts as force).
    """
    bad_force = np.any(np.abs(s.F) > force_range, axis=1)
    bad_field = np.any(np.abs(s.B) > MAX_FIELD_UT, axis=1) & ~bad_force
    return ~(bad_force | bad_field), {"force": int(bad_force.sum()), "field": int(bad_field.sum())}


def sanity_check(model: TactileModel, B: np.ndarray, F: np.ndarray,
                 temperature: np.ndarray | None, where: str) -> None:
    """Check a fitted model on its own training data before it is written.

    Predictions must be finite, within MAX_PREDICTION_RATIO x max |F|, with RMSE at
    most MAX_TRAIN_RMSE_FRACTION of the full scale per axis, and the model must come
    back from its JSON document (the strict schema of :meth:`TactileModel.load`)
    predicting the same forces. Raises ValueError naming ``where``.
    """
    pred = model.predict(B, temperature)
    if not np.all(np.isfinite(pred)):
        raise ValueError(f"{where}: the fitted model predicts NaN/inf on its own data")
    peak = float(np.max(np.abs(F)))
    worst = float(np.max(np.abs(pred)))
    if worst > MAX_PREDICTION_RATIO * peak:
        raise ValueError(
            f"{where}: the fitted model predicts {worst:.3g} N on its own data, whose "
            f"largest force is {peak:.3g} N")
    rmse = np.sqrt(np.mean((pred - F) ** 2, axis=0))
    scale = np.maximum(model.full_scale, 1e-12)
    if np.any(rmse > MAX_TRAIN_RMSE_FRACTION * scale):
        raise ValueError(
            f"{where}: training RMSE {np.round(rmse, 4).tolist()} N exceeds the full "
            f"scale {np.round(scale, 4).tolist()} N: the fit failed")
    try:
        again = TactileModel.from_dict(json_roundtrip(model.to_dict()))
    except ValueError as err:
        raise ValueError(f"{where}: the fitted model fails its file schema: {err}") from err
    # the JSON round trip is exact for doubles (repr), so any difference is a bug
    if not np.allclose(again.predict(B, temperature), pred, rtol=1e-9, atol=1e-9):
        raise ValueError(f"{where}: the model does not survive its JSON round trip")


def json_roundtrip(data: dict) -> dict:
    """``data`` through strict JSON text and back (ValueError on NaN/inf)."""
    return loads_json(dumps_json(data))


def calibrate(
    paths: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    method: str = "mls",
    order: int | str = 3,
    h: float | str = "auto",
    weight: str = "wendland",
    sensor_ids: Sequence[int] = range(12),
    config: Mlx90393Config | None = None,
    full_scale: Sequence[float] | None = None,
    n_blocks: int = 10,
    holdout_every: int = 5,
    alpha: float = 0.0,
    plots: bool = True,
    force_range: float = DEFAULT_FORCE_RANGE_N,
) -> dict[int, dict]:
    """Calibrate all sensors found in ``paths`` and write models and a report.

    Parameters
    ----------
    paths : calibration CSV files (``docs/tactile.md``).
    out_dir : output directory, created if needed. Writes ``sensor_<id>.json``,
        ``report.md``, ``report.json`` and (``plots``) ``sensor_<id>_heldout.png``.
    method, order, h, weight : force model (see :meth:`TactileModel.fit`).
    sensor_ids : accepted sensor ids.
    config : MLX90393 settings (needed for raw-word columns; recorded in the models).
    full_scale : (3,) N per-axis full scale for % figures; default max |F| of the
        training data of each sensor.
    n_blocks, holdout_every : time-block split (:func:`block_split`).
    alpha : 1/degC field temperature coefficient (used with temperature columns).
    force_range : N, rated per-axis range of the load cell; samples beyond it or with
        a field component beyond :data:`~snake.calibration.samples.MAX_FIELD_UT` are
        dropped and counted (``rejected`` in the result and the report).

    Returns
    -------
    dict sensor id -> result (method, order, h, sample counts, rejected samples,
    held-out metrics).

    Raises
    ------
    ValueError
        Malformed input (naming file and line), too few samples, failed fits or
        sanity checks, an output path that is a file or holds foreign files.
        Nothing is written then.
    """
    fs_given = None if full_scale is None else np.asarray(full_scale, dtype=float)
    if fs_given is not None and (
        fs_given.shape != (3,) or not np.all(np.isfinite(fs_given)) or np.any(fs_given <= 0)
    ):
        raise ValueError(f"full_scale must be 3 finite positive numbers, got {full_scale}")
    if not (math.isfinite(force_range) and force_range > 0):
        raise ValueError(f"force_range must be a finite positive number of N, got {force_range}")
    out = _check_out_dir(Path(out_dir))
    samples = read_samples(paths, sensor_ids, config)
    max_order = max(DEFAULT_ORDER_CANDIDATES) if order == "auto" else int(order)
    need = MIN_SAMPLES_PER_COEFFICIENT * tactile_basis_size(max_order)
    results: dict[int, dict] = {}
    models: dict[int, TactileModel] = {}
    pngs: dict[int, bytes] = {}
    expect(len(samples))
    for sid, s in samples.items():
        tick(0, f"calibrate sensor {sid}")
        where = ", ".join(s.sources)
        keep, rejected = physical_mask(s, force_range)
        if not keep.all():
            log.warning("%s: sensor %d: dropped %d of %d samples outside the load-cell range "
                        "(|F| > %g N: %d) or the field range (|B| > %g uT: %d)", where, sid,
                        (~keep).sum(), len(keep), force_range, rejected["force"],
                        MAX_FIELD_UT, rejected["field"])
            s = SensorSamples(sid, s.t[keep], s.B[keep], s.F[keep],
                              None if s.temperature is None else s.temperature[keep], s.sources)
        train, test = block_split(s.t, n_blocks, holdout_every) if len(s.t) >= 2 else ([], [])
        if len(train) < need or len(test) < 1:
            raise ValueError(
                f"{where}: sensor {sid} has {len(s.t)} samples ({len(train)} for training); "
                f"order {max_order} needs at least {need} training samples"
            )
        t_train = None if s.temperature is None else s.temperature[train]
        try:
            model = TactileModel.fit(
                s.B[train],
                s.F[train],
                order,
                method,
                h=h,
                weight=weight,
                temperature=t_train,
                alpha=alpha,
                sensor=config,
            )
        except ValueError as err:
            raise ValueError(f"{where}: sensor {sid}: {err}") from err
        sanity_check(model, s.B[train], s.F[train], t_train, f"{where}: sensor {sid}")
        t_test = None if s.temperature is None else s.temperature[test]
        pred = model.predict(s.B[test], t_test)
        fs = fs_given if fs_given is not None else model.full_scale
        metrics = heldout_metrics(s.t[test], s.F[test], pred, fs)
        model.stats["heldout"] = metrics
        models[sid] = model
        results[sid] = {
            "method": model.method,
            "order": model.order,
            "h": model.h,
            "train_samples": len(train),
            "rejected": {"samples": int((~keep).sum()), **rejected},
            "model": f"sensor_{sid}.json",
            "heldout": metrics,
        }
        if plots:
            pngs[sid] = report.plot_png(sid, s.F[test], pred)
            results[sid]["plot"] = f"sensor_{sid}_heldout.png"
        log.info("sensor %d: held-out RMSE %s %% FS", sid, np.round(metrics["rmse_pct_fs"], 2))
        tick()
    sources = sorted({p for s in samples.values() for p in s.sources})
    files: dict[str, bytes] = {"report.md": report.markdown(results, sources).encode(),
                               "report.json": report.report_json(results, sources).encode()}
    for sid, model in models.items():
        files[f"sensor_{sid}.json"] = dumps_json(model.to_dict()).encode()
    for sid, png in pngs.items():
        files[f"sensor_{sid}_heldout.png"] = png
    _replace_dir(out, files, sorted(models), sources)
    return results


def _check_out_dir(out: Path) -> Path:
    """The output directory must be absent or one that calibrate wrote."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a directory (-o needs a directory)")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if not _OUTPUT_FILE.fullmatch(p.name))
        if foreign:
            raise ValueError(
                f"{out}: holds files calibrate did not write ({', '.join(foreign[:5])}); "
                "give a new or a previous calibration output directory")
    # fail before the fits if the directory cannot be made: probe the nearest existing
    # ancestor with a temporary directory (removed again; nothing else is created)
    existing = next(p for p in [out.parent, *out.parent.parents] if p.exists())
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".snake-probe-", dir=existing))
    except OSError as err:
        raise ValueError(f"{out}: cannot write in {existing}: {err.strerror}") from None
    return out


def _previous_sensors(out: Path) -> set[int]:
    if not out.is_dir():
        return set()
    return {int(p.stem.split("_")[1]) for p in out.glob("sensor_*.json")}


def _replace_dir(out: Path, files: dict[str, bytes], sensors: list[int],
                 sources: list[str]) -> None:
    """Write ``files`` and the manifest to a temporary sibling, then swap it in.

    A failure before the swap leaves the old directory untouched; the swap is two
    renames (old aside, new in), undone if the second fails.
    """
    stale = sorted(_previous_sensors(out) - set(sensors))
    manifest = {
        "format": MANIFEST_FORMAT, "version": 1, "sensors": sensors, "sources": sources,
        "removed_sensors": stale,
        "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())},
    }
    files = {**files, MANIFEST: dumps_json(manifest).encode()}
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    try:
        for name, data in files.items():
            with open(tmp / name, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.replace(out, old)  # onto the empty placeholder directory
            try:
                os.replace(tmp, out)
            except BaseException:
                os.replace(old, out)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if stale:
        log.warning("%s: the previous models of sensor(s) %s were removed: these sensors are "
                    "absent from the new data", out, ", ".join(map(str, stale)))
