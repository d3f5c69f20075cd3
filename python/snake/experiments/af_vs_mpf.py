"""``snake experiment af-vs-mpf``: Remark 1, AF versus MPF response to the same contact pulses.

A primitive AF and a primitive MPF oscillator (constant tonic input) receive the same
seeded train of ~1 s contact pulses (:func:`snake.analysis.run_remark1`) on the
extensor side, the flexor side and both sides. Remark 1 predicts that MPF's extra
input ``tau_a b dp/dt`` gives larger overshoot and a longer recovery delay.

Outputs in ``--out``: ``remark1_<side>.png`` (paper Fig. af_mpf_cp, via
:func:`snake.analysis.write_remark1_figure`), ``remark1_pulses.csv`` (every pulse:
overshoot, peak ratio, recovery delay per form) and ``remark1_summary.csv`` (means).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import snake
from snake.analysis import run_remark1, write_remark1_figure
from snake.argtypes import finite_float, positive_float
from snake.experiments.config import settle
from snake.experiments.runner import write_csv

log = logging.getLogger(__name__)

__all__ = ["PULSE_COLUMNS", "SIDES", "SUMMARY_COLUMNS", "add_arguments", "main", "run_af_vs_mpf"]

SIDES = ("e", "f", "both")
PULSE_COLUMNS = ("side", "form", "pulse", "onset_s", "offset_s", "peak", "settled",
                 "overshoot", "peak_ratio", "recovery_delay_s")
SUMMARY_COLUMNS = ("side", "form", "n_pulses", "n_recovered", "mean_overshoot",
                   "mean_peak_ratio", "mean_recovery_delay_s", "free_amplitude",
                   "free_period_s")


def run_af_vs_mpf(out: str | Path, seed: int | None = None, quick: bool = False,
                  sides: Sequence[str] | None = None, c: float | None = None,
                  duration: float | None = None) -> dict:
    """Run Remark 1's comparison for each contact side and write figures and CSVs.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, sides, c, duration : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/
        af_vs_mpf.yml``): ``seed`` of the pulse train; ``sides`` among "e", "f", "both";
        ``c`` the oscillators' free-response input (null: Table I); ``duration`` [s].
    quick : bool
        The config's ``quick`` values (25 s of simulated time: two pulses).

    Returns
    -------
    dict
        ``{"pulses": [...], "summary": [...], "files": [...]}``.
    """
    out = Path(out)
    settings = settle("af-vs-mpf", quick, {"seed": seed, "sides": sides, "c": c,
                                            "duration": duration}, out)
    seed, sides, c, duration = (settings[k] for k in ("seed", "sides", "c", "duration"))
    params = snake.MatsuokaParams() if c is None else snake.MatsuokaParams(c=float(c))
    pulses, summary, files = [], [], []
    for side in sides:
        res = run_remark1(duration, params=params, side=side, seed=seed)
        files.append(write_remark1_figure(res, out / f"remark1_{side}.png"))
        for form, m in res.metrics.items():
            for k in range(m.n_pulses):
                pulses.append({"side": side, "form": form, "pulse": k,
                               "onset_s": m.onsets[k], "offset_s": m.offsets[k],
                               "peak": m.peak[k], "settled": m.settled[k],
                               "overshoot": m.overshoot[k], "peak_ratio": m.peak_ratio[k],
                               "recovery_delay_s": m.recovery_delay[k]})
            s = res.summary()[form]
            summary.append({"side": side, "form": form, **s,
                            "free_amplitude": res.free_amplitude,
                            "free_period_s": res.free_period})
            log.info("remark1 side %s %s: %d pulses, overshoot %.3f, peak ratio %.3f, "
                     "recovery %.2f s (%d recovered)", side, form, s["n_pulses"],
                     s["mean_overshoot"], s["mean_peak_ratio"], s["mean_recovery_delay_s"],
                     s["n_recovered"])
    files.append(write_csv(out / "remark1_pulses.csv", pulses, PULSE_COLUMNS))
    files.append(write_csv(out / "remark1_summary.csv", summary, SUMMARY_COLUMNS))
    return {"pulses": pulses, "summary": summary, "files": files}


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment af-vs-mpf`` with its effective settings; returns the exit code."""
    res = run_af_vs_mpf(args.out, quick=args.quick, **settings)
    by = {(r["side"], r["form"]): r for r in res["summary"]}
    for side in dict.fromkeys(r["side"] for r in res["summary"]):
        af, mpf = by[(side, "af")], by[(side, "mpf")]
        log.info("side %s: overshoot AF %.3f vs MPF %.3f; recovery AF %.2f s vs MPF %.2f s",
                 side, af["mean_overshoot"], mpf["mean_overshoot"],
                 af["mean_recovery_delay_s"], mpf["mean_recovery_delay_s"])
    return 0 if np.isfinite([r["mean_overshoot"] for r in res["summary"]]).all() else 1


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment af-vs-mpf``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--sides", nargs="+", choices=SIDES, help="contact sides of the pulses")
    p.add_argument("--c", type=finite_float, help="free-response input c (the task's: Table I)")
    p.add_argument("--duration", type=positive_float, help="simulated time [s]")
