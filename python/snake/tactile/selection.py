"""Held-out selection of the force model's order and MLS radius.

Samples are split by contiguous blocks in time (never by random rows: neighbouring
samples of one press are nearly identical, so a random split would score the model
on data it has effectively seen).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from snake._core import TactileForceModel

log = logging.getLogger(__name__)

#: MLS radii tried by ``h="auto"``, in normalized (Bz, Br) units (each axis spans 1).
DEFAULT_H_CANDIDATES: tuple[float, ...] = (0.15, 0.25, 0.4, 0.6)
#: Orders tried by ``order="auto"``.
DEFAULT_ORDER_CANDIDATES: tuple[int, ...] = (1, 2, 3, 4, 5)


def block_split(
    times: np.ndarray, n_blocks: int = 10, holdout_every: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """Split samples into train / held-out index sets by blocks of time.

    The time span is cut into ``n_blocks`` equal-duration blocks; every
    ``holdout_every``-th block (the last of each group, so blocks 4, 9, ... for the
    defaults: 20 % of the time) is held out.

    Parameters
    ----------
    times : (m,) s, any order; ties allowed.
    n_blocks, holdout_every : block count and hold-out period, ``n_blocks >= holdout_every >= 2``.

    Returns
    -------
    train, held_out : integer index arrays into ``times``, both non-empty.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or len(times) < 2:
        raise ValueError(f"times must be 1-D with at least 2 samples, got shape {times.shape}")
    if not np.all(np.isfinite(times)):
        raise ValueError("times contain NaN or inf")
    if holdout_every < 2 or n_blocks < holdout_every:
        raise ValueError(f"need n_blocks >= holdout_every >= 2, got {n_blocks}, {holdout_every}")
    lo, hi = times.min(), times.max()
    if hi <= lo:
        raise ValueError("all samples have the same time: cannot split by time block")
    block = np.minimum(((times - lo) / (hi - lo) * n_blocks).astype(int), n_blocks - 1)
    held = block % holdout_every == holdout_every - 1
    train, test = np.flatnonzero(~held), np.flatnonzero(held)
    if len(train) == 0 or len(test) == 0:
        raise ValueError("time-block split left the train or held-out set empty")
    return train, test


def full_scale(force: np.ndarray) -> np.ndarray:
    """Per-axis full scale max |F| of reference forces (m, 3) N, (3,) N (floored at 1e-12)."""
    return np.maximum(np.max(np.abs(force), axis=0), 1e-12)


def relative_rmse(pred: np.ndarray, ref: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Per-axis RMSE of ``pred`` against ``ref`` (m, 3) N in % of ``scale`` (3,) N."""
    return 100.0 * np.sqrt(np.mean((pred - ref) ** 2, axis=0)) / scale


def select_hyperparameters(
    B: np.ndarray,
    F: np.ndarray,
    method: str,
    orders: Sequence[int],
    radii: Sequence[float],
    **fit_options,
) -> tuple[dict, list[dict]]:
    """Pick (order, h) minimising the mean held-out per-axis RMSE (% of full scale).

    The rows of ``B`` and ``F`` are taken to be in time order; the validation split
    is :func:`block_split` on the row index. Candidates whose fit fails (too few
    samples, singular) are skipped.

    Parameters
    ----------
    B : (m, 3) uT, conditioned fields.
    F : (m, 3) N.
    method : "poly" or "mls" (``radii`` is ignored for "poly").
    orders, radii : candidates.

    Returns
    -------
    best : dict with ``order``, ``h`` and ``score`` (mean held-out % FS).
    table : one dict per candidate tried, with ``error`` set for failed fits.
    """
    train, test = block_split(np.arange(len(B), dtype=float))
    scale = full_scale(F[train])
    table: list[dict] = []
    for order in orders:
        for h in radii if method == "mls" else (0.0,):
            row = {"order": int(order), "h": float(h)}
            try:
                model, _ = TactileForceModel.fit(
                    B[train], F[train], method=method, order=order, h=h or 0.25, **fit_options
                )
            except ValueError as err:
                row["error"] = str(err)
                table.append(row)
                continue
            row["score"] = float(np.mean(relative_rmse(model.predict(B[test]), F[test], scale)))
            table.append(row)
            log.debug("candidate order=%d h=%.3g: %.3f %% FS", order, h, row["score"])
    scored = [r for r in table if "score" in r]
    if not scored:
        raise ValueError(f"no candidate model could be fitted: {table[0].get('error', '')}")
    best = min(scored, key=lambda r: r["score"])
    return dict(best), table
