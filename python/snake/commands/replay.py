"""``snake replay``: plot a run recorded with ``snake run --record FILE``.

Plots the valve duty per link, the contact vector N and the largest sensor force over
time, shading the periods in which the link supervision sent the safe state, and
prints a summary. ``--envelope-csv`` writes the recorded bodies' positions as a trial
of ``snake envelope --from-recording``.
"""

from __future__ import annotations

import argparse
import logging
import sys

import numpy as np

from snake.argtypes import input_file, output_file
from snake.experiments.envelope import write_recording
from snake.hw.recording import envelope_trajectory, read_recording

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake replay``."""
    ap = subparsers.add_parser("replay", help="plot a run recorded by snake run --record",
                               description=__doc__.splitlines()[0])
    ap.add_argument("recording", type=input_file, metavar="FILE")
    ap.add_argument("--plot", type=output_file, default=None, metavar="PNG",
                    help="write the figure here (default: FILE with .png)")
    ap.add_argument("--envelope-csv", type=output_file, default=None, metavar="CSV",
                    help="write the body positions as an envelope recording")
    ap.add_argument("--trial", default="free",
                    help="trial name in the envelope recording (free, turn_s0.5, uturn, ...)")
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``snake replay``; returns the exit code."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    header, steps, frames = read_recording(args.recording)
    if not steps:
        raise ValueError(f"{args.recording}: no control periods recorded")
    t = np.array([s["t"] for s in steps])
    duty = np.array([s["duty"] for s in steps])
    contact = np.array([s["contact"] for s in steps])
    force = np.array([max(s["forces"]) for s in steps])
    vented = np.array([not s["drive"] for s in steps])
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7), constrained_layout=True)
    for i in range(duty.shape[1]):
        axes[0].plot(t, duty[:, i], lw=0.8, label=f"L{i + 1}")
    axes[0].set_ylabel("duty [per-mille]")
    axes[0].legend(ncol=4, fontsize="small")
    for i in range(contact.shape[1]):
        axes[1].plot(t, contact[:, i], lw=0.8, label=f"N{i + 1}")
    axes[1].set_ylabel("contact N")
    axes[1].legend(ncol=5, fontsize="small")
    axes[2].plot(t, force, lw=0.8, color="k")
    axes[2].set_ylabel("max force [N]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.fill_between(t, 0, 1, where=vented, transform=ax.get_xaxis_transform(),
                        color="tab:red", alpha=0.15, lw=0)
    fig.suptitle(f"{header.get('robot', '?')} at {header.get('rate_hz', 0):g} Hz "
                 "(red: safe state sent)")
    out = args.plot or str(args.recording).rsplit(".", 1)[0] + ".png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    tx = sum(f["dir"] == "tx" for f in frames)
    sys.stdout.write(f"{len(steps)} periods over {t[-1] - t[0]:.2f} s, {int(vented.sum())} "
                     f"vented by the supervisor; frames sent {tx}, received {len(frames) - tx}; "
                     f"max force {force.max():.3f} N; plot {out}\n")
    if args.envelope_csv:
        write_recording(args.envelope_csv, {args.trial: envelope_trajectory(steps)})
        sys.stdout.write(f"envelope recording ({args.trial}) {args.envelope_csv}\n")
    return 0
