"""``snake experiment bias``: Proposition 1, bias(z) linear in bias(u) and bias(p) (AF form).

A duty-cycle grid of complementary square-wave tonic inputs ``u`` and feedback ``p``
drives a primitive AF oscillator (:func:`snake.analysis.run_proposition1`); a least
squares fit of ``bias(z) = k_u bias(u) + k_p bias(p) + k_0`` is compared with the
proposition's ``(1 + 2m) / (b - a + 2)`` and ``b / (b - a + 2)``.

The seed is accepted for a uniform interface; the grid is deterministic.

Outputs in ``--out``: ``proposition1.png`` (via
:func:`snake.analysis.write_proposition1_figure`), ``proposition1_runs.csv`` (every
simulation: duties, biases, period, amplitude) and ``proposition1_summary.csv``
(fitted and theoretical coefficients).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

import snake
from snake.analysis import run_proposition1, write_proposition1_figure
from snake.argtypes import finite_float, nonnegative_float, positive_float, positive_int
from snake.experiments.config import settle
from snake.experiments.runner import write_csv

log = logging.getLogger(__name__)

__all__ = ["RUN_COLUMNS", "SUMMARY_COLUMNS", "add_arguments", "main", "run_bias"]

RUN_COLUMNS = ("duty_u", "duty_p", "bias_u", "bias_p", "bias_z", "bias_x", "period_s",
               "amplitude", "alignment")
SUMMARY_COLUMNS = ("c", "n_runs", "n_oscillating", "fit_u", "fit_p", "fit_0", "r_squared",
                   "theory_u", "theory_p", "rel_error_u", "rel_error_p", "kn", "kn_measured",
                   "theory_u_measured_kn", "m_theory", "x_slope", "m_fit",
                   "identity_residual")


def run_bias(out: str | Path, seed: int | None = None, quick: bool = False,
             c: float | None = None, duties: int | None = None, duration: float | None = None,
             transient: float | None = None) -> dict:
    """Run the Proposition 1 check and write its figure and CSVs.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, c, duties, duration, transient : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/bias.yml``):
        ``seed`` is unused (the duty grid is deterministic; kept for the common interface);
        ``c`` the free-response input (null: Table I); ``duties`` grid points per axis over
        duty 0.3 .. 0.7; ``duration`` of each run and its start-up ``transient`` [s].
    quick : bool
        The config's ``quick`` values (3 x 3 grid of 40 s runs).

    Returns
    -------
    dict
        ``{"runs": [...], "summary": {...}, "files": [...]}``.
    """
    out = Path(out)
    settings = settle("bias", quick, {"seed": seed, "c": c, "duties": duties,
                                       "duration": duration, "transient": transient}, out)
    c = settings["c"]
    params = snake.MatsuokaParams() if c is None else snake.MatsuokaParams(c=float(c))
    res = run_proposition1(np.linspace(0.3, 0.7, settings["duties"]), params=params,
                           duration=settings["duration"], transient=settings["transient"])
    runs = [{"duty_u": res.duty_u[k], "duty_p": res.duty_p[k], "bias_u": res.bias_u[k],
             "bias_p": res.bias_p[k], "bias_z": res.bias_z[k], "bias_x": res.bias_x[k],
             "period_s": res.period[k], "amplitude": res.amplitude[k],
             "alignment": res.alignment[k]} for k in range(res.duty_u.size)]
    summary = {"c": params.c, "n_runs": res.duty_u.size,
               "n_oscillating": int(np.isfinite(res.bias_z).sum()), **res.summary()}
    log.info("proposition 1: fit k_u %.4f (theory %.4f, %+.1f %%), k_p %.4f (theory %.4f, "
             "%+.1f %%), R^2 %.4f", res.fit_u, res.theory_u, 100 * res.rel_error_u, res.fit_p,
             res.theory_p, 100 * res.rel_error_p, res.r_squared)
    files = [write_proposition1_figure(res, out / "proposition1.png"),
             write_csv(out / "proposition1_runs.csv", runs, RUN_COLUMNS),
             write_csv(out / "proposition1_summary.csv", [summary], SUMMARY_COLUMNS)]
    return {"runs": runs, "summary": summary, "files": files}


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment bias`` with its effective settings; returns the exit code."""
    run_bias(args.out, quick=args.quick, **settings)
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment bias``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--c", type=finite_float, help="free-response input c (the task's: Table I)")
    p.add_argument("--duties", type=positive_int, help="grid points per axis")
    p.add_argument("--duration", type=positive_float, help="simulated time of each run [s]")
    p.add_argument("--transient", type=nonnegative_float,
                   help="start-up time left out of the averages [s]")
