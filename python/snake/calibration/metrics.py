"""Held-out error metrics of a calibrated tactile sensor."""

from __future__ import annotations

import numpy as np

AXES = ("fx", "fy", "fz")


def hysteresis(t: np.ndarray, ref: np.ndarray, pred: np.ndarray, n_bins: int = 10) -> float:
    """Hysteresis estimate from loading vs unloading errors, N.

    Samples are labelled loading (d|F_ref|/dt > 0) or unloading (< 0); |F_ref| is
    cut into ``n_bins`` bins. In each bin with at least 5 samples of each kind the
    gap between the mean error of |F| while loading and while unloading is taken;
    the estimate is the largest gap (0 if no bin qualifies). A sensor without
    hysteresis errs the same way on the way up and down, so its gap is noise.

    Parameters
    ----------
    t : (m,) s, increasing.
    ref, pred : (m, 3) N.
    """
    mag_ref = np.linalg.norm(ref, axis=1)
    err = np.linalg.norm(pred, axis=1) - mag_ref
    if len(t) < 3 or np.ptp(mag_ref) == 0.0:
        return 0.0
    rate = np.gradient(mag_ref, t)
    edges = np.linspace(0.0, mag_ref.max(), n_bins + 1)
    which = np.clip(np.digitize(mag_ref, edges) - 1, 0, n_bins - 1)
    worst = 0.0
    for b in range(n_bins):
        up = (which == b) & (rate > 0.0)
        down = (which == b) & (rate < 0.0)
        if up.sum() >= 5 and down.sum() >= 5:
            worst = max(worst, abs(err[up].mean() - err[down].mean()))
    return float(worst)


def heldout_metrics(
    t: np.ndarray, ref: np.ndarray, pred: np.ndarray, full_scale: np.ndarray
) -> dict:
    """Error summary of predictions on held-out samples.

    Parameters
    ----------
    t : (m,) s.
    ref, pred : (m, 3) N.
    full_scale : (3,) N per axis (percentages are of these).

    Returns
    -------
    dict with per-axis ``rmse_n``, ``rmse_pct_fs``, ``max_error_n`` (lists of 3),
    ``rmse_magnitude_n``, ``hysteresis_n``, ``hysteresis_pct_fs`` (of the
    magnitude full scale |full_scale|... taken as max |F_ref| of the axes' norm),
    ``samples`` and ``full_scale_n``.
    """
    err = pred - ref
    rmse = np.sqrt(np.mean(err**2, axis=0))
    fs_mag = float(np.linalg.norm(full_scale))
    hyst = hysteresis(t, ref, pred)
    return {
        "samples": len(t),
        "full_scale_n": full_scale.tolist(),
        "rmse_n": rmse.tolist(),
        "rmse_pct_fs": (100.0 * rmse / full_scale).tolist(),
        "max_error_n": np.max(np.abs(err), axis=0).tolist(),
        "rmse_magnitude_n": float(
            np.sqrt(np.mean((np.linalg.norm(pred, axis=1) - np.linalg.norm(ref, axis=1)) ** 2))
        ),
        "hysteresis_n": hyst,
        "hysteresis_pct_fs": 100.0 * hyst / fs_mag,
    }
