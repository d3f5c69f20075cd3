"""``snake experiment contact-traces``: sensory input and CPG output per link in one escape run.

The paper's joint-space figures (escapingAFlocal, escapingMPFlocal, plearning,
flearning, c1+): for one escape trial per method (seed ``--seed``, c = ``--c``) the
recorded contact vector N (positive = left contact), the feedback
``p_i = p_i^e - p_i^f`` sent to each oscillator (local reflex or R2), the tonic action
``a_i`` (``u_i^e - u_i^f = u_max tanh(alpha_scale a_i / 2)``) and the CPG output ``z_i``.
Positive values are the extensor side (left chamber) of the link.

Outputs in ``--out``: ``traces_<method>.png`` and ``traces_<method>.csv`` (every
``--every``-th control step) for each trained method, ``traces_summary.csv`` (per method:
status, contact statistics, overshoot of z while in contact).
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from snake.argtypes import finite_float, positive_int
from snake.control.controllers import METHODS
from snake.experiments.config import settle
from snake.experiments.runner import (
    NOT_TRAINED,
    format_rows,
    load_method,
    make_task_env,
    method_label,
    run_traced_episode,
    save_figure,
    task_step_limit,
    write_csv,
)

log = logging.getLogger(__name__)

__all__ = ["SUMMARY_COLUMNS", "add_arguments", "main", "run_contact_traces", "trace_columns"]

SUMMARY_COLUMNS = ("method", "status", "seed", "c", "success", "time_s", "contact_fraction",
                   "mean_abs_p", "max_abs_z", "max_abs_z_in_contact", "max_abs_z_free")


def trace_columns() -> tuple[str, ...]:
    """Columns of ``traces_<method>.csv``."""
    cols = ["t_s", "head_x_m", "head_y_m", "distance_m"]
    cols += [f"N{i}" for i in range(1, 6)]
    for name in ("p_e", "p_f", "z", "tonic"):
        cols += [f"{name}{i}" for i in range(1, 5)]
    return tuple(cols)


def _trace_rows(trace: dict, every: int) -> list[dict]:
    rows = []
    for k in range(0, trace["t"].size, every):
        row = {"t_s": trace["t"][k], "head_x_m": trace["head"][k, 0],
               "head_y_m": trace["head"][k, 1], "distance_m": trace["distance"][k]}
        row.update({f"N{i + 1}": trace["N"][k, i] for i in range(5)})
        for name in ("p_e", "p_f", "z", "tonic"):
            row.update({f"{name}{i + 1}": trace[name][k, i] for i in range(4)})
        rows.append(row)
    return rows


def write_traces_figure(trace: dict, title: str, path: str | Path) -> Path:
    """Per-link panels of N, p, tonic action and z against time.

    Parameters
    ----------
    trace : dict of numpy.ndarray
        :attr:`snake.experiments.runner.Episode.trace`.
    title : str
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    t = trace["t"]
    p = trace["p_e"] - trace["p_f"]
    fig = Figure(figsize=(10, 8), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    for i in range(4):
        ax = axes[i]
        ax.fill_between(t, trace["N"][:, i], color="0.6", alpha=0.5, lw=0,
                        label=f"N{i + 1} (sensor)")
        ax.plot(t, p[:, i], color="tab:orange", lw=1.0, label=f"p{i + 1} = p^e - p^f")
        ax.plot(t, trace["tonic"][:, i], color="tab:green", lw=0.8, ls="--",
                label=f"tonic a{i + 1}")
        ax.plot(t, trace["z"][:, i], color="tab:blue", lw=1.0, label=f"z{i + 1} (CPG)")
        ax.set_ylabel(f"link {i + 1}")
        ax.axhline(0, color="k", lw=0.4)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=6, ncol=4)
    ax = axes[4]
    ax.fill_between(t, trace["N"][:, 4], color="0.6", alpha=0.5, lw=0, label="N5 (tail)")
    ax.plot(t, trace["distance"], color="k", lw=1.0, label="distance to goal [m]")
    ax.set_ylabel("tail / goal")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=6, ncol=2)
    axes[0].set_title(title, fontsize=10)
    return save_figure(fig, path)


def run_contact_traces(out: str | Path, seed: int | None = None, quick: bool = False,
                       methods: Sequence[str] | None = None, c: float | None = None,
                       max_steps: int | None = None, every: int | None = None) -> dict:
    """Record one escape run per method and write its figure and CSV.

    Parameters
    ----------
    out : str or pathlib.Path
    seed, methods, c, max_steps, every : optional
        Settings; ``None`` takes the shipped value (``snake/configs/experiments/
        contact_traces.yml``): ``seed`` of the escape pocket and the controller; ``c`` the
        CPG's free-response input; ``max_steps`` null is the task's 120 s (the run also
        ends at the goal); ``every`` the CSV decimation (5 = 10 Hz).
    quick : bool
        The config's ``quick`` values (150 control steps per method, every step in the CSV).

    Returns
    -------
    dict
        ``{"summary": [row, ...], "files": [path, ...]}``.
    """
    out = Path(out)
    settings = settle("contact-traces", quick, {"seed": seed, "methods": methods, "c": c,
                                                 "max_steps": max_steps, "every": every}, out)
    seed, methods, c, every = (settings[k] for k in ("seed", "methods", "c", "every"))
    max_steps = settings["max_steps"] or task_step_limit("escape")
    summary, files = [], []
    for method in methods:
        ctrl = load_method(method)
        if ctrl is None:
            summary.append({"method": method, "status": NOT_TRAINED})
            continue
        env = make_task_env(ctrl, "escape", c=float(c))
        try:
            ep = run_traced_episode(env, ctrl, seed, max_steps, record=True)
        finally:
            env.close()
        tr = ep.trace
        p = tr["p_e"] - tr["p_f"]
        touching = np.any(tr["N"] != 0, axis=1)
        absz = np.abs(tr["z"]).max(axis=1)
        row = {"method": method, "status": "ok", "seed": seed, "c": c, "success": ep.success,
               "time_s": ep.finish_time if ep.success else ep.time,
               "contact_fraction": ep.contact_fraction,
               "mean_abs_p": float(np.abs(p).mean()),
               "max_abs_z": float(absz.max()),
               "max_abs_z_in_contact": float(absz[touching].max()) if touching.any() else np.nan,
               "max_abs_z_free": float(absz[~touching].max()) if (~touching).any() else np.nan}
        summary.append(row)
        log.info("contact-traces %s: %d steps, contact %.0f %% of the time, max |z| %.2f",
                 method, ep.steps, 100 * ep.contact_fraction, row["max_abs_z"])
        stem = method.replace("+", "plus")
        files.append(write_csv(out / f"traces_{stem}.csv", _trace_rows(tr, every),
                               trace_columns()))
        result = f"reached the goal at {ep.finish_time:.1f} s" if ep.success else "no success"
        title = f"{method_label(method)}, escape seed {seed}, c = {c}: {result}"
        files.append(write_traces_figure(tr, title, out / f"traces_{stem}.png"))
    files.append(write_csv(out / "traces_summary.csv", summary, SUMMARY_COLUMNS))
    return {"summary": summary, "files": files}


def main(args: argparse.Namespace, settings: dict) -> int:
    """``snake experiment contact-traces`` with its effective settings; returns the exit code."""
    res = run_contact_traces(args.out, quick=args.quick, **settings)
    print(format_rows(res["summary"]))
    return 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``snake experiment contact-traces``, its settings (the shared ones:
    :mod:`snake.commands.experiment`)."""
    p.add_argument("--methods", nargs="+", choices=METHODS, metavar="METHOD",
                   help="methods to run")
    p.add_argument("--c", type=finite_float, help="free-response input c of the CPG")
    p.add_argument("--max-steps", type=positive_int, help="control steps per run")
    p.add_argument("--every", type=positive_int, help="CSV decimation")
