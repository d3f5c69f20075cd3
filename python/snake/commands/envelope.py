"""``snake envelope``: measure the simulator's (or score a recorded robot's) locomotion envelope.

The trials, their scoring and the files: :mod:`snake.experiments.envelope`.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path

import numpy as np

import snake.experiments.envelope as envelope_module
from snake.argtypes import input_file, nonnegative_int, number, output_dir, output_file
from snake.commands.experiment import written_line
from snake.experiments.envelope import (
    ENVELOPE_KEYS,
    EnvelopeSettings,
    band_verdicts,
    envelope_from_recording,
    json_safe,
    measure_envelope,
    plot_envelope,
    read_recording,
    write_recording,
)
from snake.sim.randomization import DomainRandomization, PhysicsParams
from snake.sim.robot import CONTACT_MODELS, robot_with_contact

log = logging.getLogger(__name__)


def _summary_lines(envelope: dict) -> list[str]:
    lines = []
    for key in ENVELOPE_KEYS:
        if key in envelope:
            v = envelope[key]
            lines.append(f"{key:32s} {v:10.4f}" if isinstance(v, float) else f"{key:32s} {v}")
    return lines


def _command_line(args: argparse.Namespace) -> str:
    """The ``snake envelope`` call that reproduces this output."""
    parts = ["snake", "envelope"]
    if args.from_recording:
        parts += ["--from-recording", str(args.from_recording)]
    if args.quick:
        parts.append("--quick")
    if args.dr:
        parts += ["--dr", "--samples", str(args.samples), "--seed", str(args.seed)]
    if not args.from_recording and args.contact != "compliant":
        parts += ["--contact", args.contact]
    parts += ["--out", str(args.out)]
    return " ".join(parts)


def run_command(args: argparse.Namespace) -> int:
    """``snake envelope``: measure (or score a recording), print, write JSON and PNG."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.from_recording:
        try:
            records = read_recording(args.from_recording)
            envelope = envelope_from_recording(records)
        except (OSError, ValueError) as exc:
            log.error("snake envelope: %s", exc)
            return 2
        result = {"source": str(args.from_recording), **envelope}
    else:
        settings = EnvelopeSettings.quick() if args.quick else EnvelopeSettings()
        nominal = PhysicsParams(robot=robot_with_contact(args.contact))
        if args.dr:
            rng = np.random.default_rng(args.seed)
            draws = [measure_envelope(DomainRandomization().sample(rng, nominal), settings)[0]
                     for _ in range(args.samples)]
            stats = {}
            for key in ENVELOPE_KEYS:
                vals = np.array([d[key] for d in draws], float)
                fin = vals[np.isfinite(vals)]
                stats[key] = {"mean": float(fin.mean()) if len(fin) else math.inf,
                              "std": float(fin.std()) if len(fin) else math.inf,
                              "finite": len(fin), "samples": len(vals)}
            result = {"source": "sim", "randomization": "Table II", "samples": args.samples,
                      "seed": args.seed, "stats": stats, "draws": draws}
            envelope = {k: v["mean"] for k, v in stats.items()}
            records = {}
        else:
            envelope, records = measure_envelope(nominal, settings=settings)
            result = {"source": "sim", "randomization": None, **envelope}
            write_recording(out / "envelope_recording.csv", records)
            plot_envelope(envelope, records, out / "envelope.png")
    if not args.from_recording:
        result["contact"] = args.contact
    result["command"] = _command_line(args)
    result["outside_robot_band"] = band_verdicts(envelope)
    # the result on stdout (logs go to stderr): the envelope, the band verdicts, the files
    for line in _summary_lines(envelope) + result["outside_robot_band"]:
        print(line)
    json_path = Path(args.json) if args.json else out / "envelope.json"
    json_path.write_text(json.dumps(json_safe(result), indent=2, allow_nan=False) + "\n")
    written = [f for f in (out / "envelope_recording.csv", out / "envelope.png")
               if f.is_file() and not args.from_recording and not args.dr]
    if json_path.parent.resolve() == out.resolve():
        print(written_line(out, [*written, json_path]))
    else:
        if written:
            print(written_line(out, written))
        print(f"wrote {json_path}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake envelope``."""
    parser = subparsers.add_parser(
        "envelope", help="measure the simulator's (or a recorded robot's) locomotion envelope",
        description=envelope_module.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", metavar="FILE", type=output_file,
                        help="JSON output (default: OUT/envelope.json)")
    parser.add_argument("--dr", action="store_true",
                        help="over Table II domain randomization draws (mean and std)")
    parser.add_argument("--samples", type=number(1, 1000, integer=True), default=5,
                        help="draws with --dr (default: 5)")
    parser.add_argument("--seed", type=nonnegative_int, default=0,
                        help="seed of the --dr draws (default: 0)")
    parser.add_argument("--from-recording", metavar="FILE", type=input_file,
                        help="score a recorded run (envelope_recording.csv format) instead")
    parser.add_argument("--quick", action="store_true", help="short trials (seconds)")
    parser.add_argument("--contact", choices=CONTACT_MODELS, default="compliant",
                        help="robot-can contact: the model's compliant one, or PyBullet's "
                             "rigid contact (the model before it) (default: compliant)")
    parser.add_argument("--out", type=output_dir, default=Path("out/envelope"),
                        help="output directory (default: out/envelope)")
    parser.set_defaults(func=run_command)
