"""Calibration report: console table, Markdown / JSON summary and PNG plots."""

from __future__ import annotations

import io
import json

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from snake.calibration.metrics import AXES


def table(results: dict[int, dict]) -> str:
    """Fixed-width table of held-out errors, one row per sensor."""
    head = (
        f"{'sensor':>6} {'method':>6} {'n':>2} {'h':>5} {'train':>7} {'test':>6}"
        + "".join(f" {a + ' %FS':>8}" for a in AXES)
        + "".join(f" {a + ' max N':>9}" for a in AXES)
        + f" {'hyst %':>7} {'dropped':>7}"
    )
    lines = [head, "-" * len(head)]
    for sid, r in sorted(results.items()):
        m = r["heldout"]
        lines.append(
            f"{sid:>6} {r['method']:>6} {r['order']:>2} {r['h']:>5.2f} {r['train_samples']:>7}"
            f" {m['samples']:>6}"
            + "".join(f" {v:>8.2f}" for v in m["rmse_pct_fs"])
            + "".join(f" {v:>9.4f}" for v in m["max_error_n"])
            + f" {m['hysteresis_pct_fs']:>7.2f} {_dropped(r):>7}"
        )
    return "\n".join(lines)


def _dropped(result: dict) -> int:
    return int(result.get("rejected", {}).get("samples", 0))


def markdown(results: dict[int, dict], sources: list[str]) -> str:
    """The Markdown report."""
    out = [
        "# Tactile calibration report",
        "",
        "Inputs: " + ", ".join(f"`{s}`" for s in sources),
        "",
        "Held-out samples are whole blocks of time, never seen by the fit. RMSE and max",
        "error per axis; % FS is of the per-axis full scale; hysteresis is the largest",
        "gap between loading and unloading mean |F| error at equal reference force, in %",
        "of the force-magnitude full scale. Dropped: non-physical samples outside the",
        "load-cell or field range, left out of fit and test.",
        "",
        "| sensor | method | n | h | train | test | dropped | RMSE fx N (%FS) | RMSE fy N (%FS) "
        "| RMSE fz N (%FS) | max err fx/fy/fz N | hysteresis N (%) | plot |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for sid, r in sorted(results.items()):
        m = r["heldout"]
        cells = [f"{m['rmse_n'][k]:.4f} ({m['rmse_pct_fs'][k]:.2f})" for k in range(3)]
        out.append(
            f"| {sid} | {r['method']} | {r['order']} | {r['h']:.3g} | {r['train_samples']} "
            f"| {m['samples']} | {_dropped(r)} | "
            + " | ".join(cells)
            + " | "
            + "/".join(f"{v:.4f}" for v in m["max_error_n"])
            + f" | {m['hysteresis_n']:.4f} ({m['hysteresis_pct_fs']:.2f})"
            + (f" | ![]({r['plot']}) |" if r.get("plot") else " | |")
        )
    return "\n".join(out) + "\n"


def report_json(results: dict[int, dict], sources: list[str]) -> str:
    """The JSON report (all numbers of :func:`markdown` and the model files)."""
    return (
        json.dumps(
            {"sources": sources, "sensors": {str(k): v for k, v in results.items()}}, indent=1,
            allow_nan=False,
        )
        + "\n"
    )


def plot_png(sensor_id: int, ref: np.ndarray, pred: np.ndarray) -> bytes:
    """PNG of predicted vs reference force per axis on held-out samples.

    Parameters
    ----------
    ref, pred : (m, 3) N.
    """
    fig = Figure(figsize=(10.5, 3.6), dpi=100)
    FigureCanvasAgg(fig)
    lo, hi = float(min(ref.min(), pred.min())), float(max(ref.max(), pred.max()))
    for k, name in enumerate(AXES):
        ax = fig.add_subplot(1, 3, k + 1)
        ax.plot([lo, hi], [lo, hi], color="0.6", lw=1)
        ax.scatter(ref[:, k], pred[:, k], s=3, alpha=0.5)
        rmse = float(np.sqrt(np.mean((pred[:, k] - ref[:, k]) ** 2)))
        ax.set_title(f"{name}: RMSE {rmse:.4f} N")
        ax.set_xlabel("reference force [N]")
        if k == 0:
            ax.set_ylabel("predicted force [N]")
    fig.suptitle(f"sensor {sensor_id}: held-out predicted vs reference")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()
