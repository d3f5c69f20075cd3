"""Run recordings of ``snake run --record FILE`` and their reader for ``snake replay``.

A recording is JSON Lines (one object per line, UTF-8), written as the run goes:

* ``{"kind": "header", "format": "snake.run_recording", "version": 1, "robot": ...,
  "rate_hz": ...}`` first;
* ``{"kind": "frame", "t": s, "dir": "tx"|"rx", "id": int, "data": hex}`` for every
  frame sent to or accepted from the robot (``t`` from the start, [s]);
* ``{"kind": "step", "t": s, "duty": [4], "alpha": [4], "kf": float, "contact": [5],
  "forces": [12], "drive": bool, "source": str, "body_xy": [[x, y] x 5] | null}`` per
  control period (``drive`` false: the supervisor sent the safe state; ``body_xy``: the
  bodies' positions [m] when known, the sim's ground truth);
* ``{"kind": "summary", ...}`` last (the run's statistics).

:func:`read_recording` checks every line against this schema (a recording is a file
from outside: never trusted) and :func:`envelope_trajectory` turns the steps into the
``snake envelope --from-recording`` trajectory of one trial.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from snake.analysis.locomotion import Trajectory
from snake.hw import protocol as p

FORMAT = "snake.run_recording"
VERSION = 1
#: A recording larger than this is refused by the reader (about 2 h at 30 Hz).
MAX_BYTES = 512 * 1024 * 1024


class RunRecorder:
    """Append the frames and loop states of one run to a JSON Lines file.

    Parameters
    ----------
    path : path
        Output file (overwritten).
    robot : str
        Robot description for the header.
    rate_hz : float
        Control rate [Hz].
    """

    def __init__(self, path: str | Path, robot: str, rate_hz: float) -> None:
        self._fh: TextIO = Path(path).open("w", encoding="utf-8")
        self._t0 = time.monotonic()
        self._write({"kind": "header", "format": FORMAT, "version": VERSION, "robot": robot,
                     "rate_hz": float(rate_hz)})

    def _write(self, obj: dict) -> None:
        self._fh.write(json.dumps(obj, separators=(",", ":")) + "\n")

    def frame(self, direction: str, frame: p.Frame, now: float | None = None) -> None:
        """Log one frame (``direction`` ``"tx"`` or ``"rx"``)."""
        t = (time.monotonic() if now is None else now) - self._t0
        self._write({"kind": "frame", "t": round(t, 6), "dir": direction, "id": frame.can_id,
                     "data": frame.data.hex()})

    def step(self, now: float, duty, alpha, kf: float, contact, forces, drive: bool,
             source: str, body_xy=None) -> None:
        """Log one control period."""
        self._write({"kind": "step", "t": round(now - self._t0, 6),
                     "duty": [int(d) for d in duty], "alpha": [float(a) for a in alpha],
                     "kf": float(kf), "contact": [float(c) for c in contact],
                     "forces": [round(float(f), 5) for f in forces], "drive": bool(drive),
                     "source": str(source),
                     "body_xy": None if body_xy is None else np.round(
                         np.asarray(body_xy, float), 5).tolist()})

    def close(self, summary: dict | None = None) -> None:
        """Write the summary line and close the file."""
        if self._fh.closed:
            return
        if summary is not None:
            self._write({"kind": "summary", **summary})
        self._fh.close()


def _num_list(v: Any, n: int, where: str) -> list[float]:
    if (not isinstance(v, list) or len(v) != n
            or not all(isinstance(x, int | float) and not isinstance(x, bool)
                       and math.isfinite(x) for x in v)):
        raise ValueError(f"{where}: expected {n} finite numbers")
    return [float(x) for x in v]


def read_recording(path: str | Path) -> tuple[dict, list[dict], list[dict]]:
    """Read and check a recording: ``(header, steps, frames)``; ValueError on any flaw."""
    path = Path(path)
    if path.stat().st_size > MAX_BYTES:
        raise ValueError(f"{path}: larger than {MAX_BYTES >> 20} MiB")
    header, steps, frames = None, [], []
    with path.open(encoding="utf-8") as fh:
        for n, line in enumerate(fh, start=1):
            where = f"{path}:{n}"
            try:
                obj = json.loads(line)
            except (json.JSONDecodeError, RecursionError):
                raise ValueError(f"{where}: not a JSON object") from None
            if not isinstance(obj, dict):
                raise ValueError(f"{where}: not a JSON object")
            kind = obj.get("kind")
            if n == 1:
                if (kind != "header" or obj.get("format") != FORMAT
                        or obj.get("version") != VERSION):
                    raise ValueError(f"{where}: not a {FORMAT} version {VERSION} file")
                header = obj
                continue
            if kind == "step":
                t = _num_list([obj.get("t")], 1, f"{where} t")[0]
                step = {"t": t, "duty": _num_list(obj.get("duty"), p.NUM_LINKS, f"{where} duty"),
                        "contact": _num_list(obj.get("contact"), 5, f"{where} contact"),
                        "forces": _num_list(obj.get("forces"), p.NUM_SENSORS, f"{where} forces"),
                        "drive": bool(obj.get("drive", True))}
                xy = obj.get("body_xy")
                if xy is not None:
                    if not isinstance(xy, list) or len(xy) != p.NUM_BODIES:
                        raise ValueError(f"{where} body_xy: expected 5 [x, y] pairs")
                    xy = [_num_list(b, 2, f"{where} body_xy") for b in xy]
                step["body_xy"] = xy
                if steps and t <= steps[-1]["t"]:
                    raise ValueError(f"{where}: time does not increase")
                steps.append(step)
            elif kind == "frame":
                t = _num_list([obj.get("t")], 1, f"{where} t")[0]
                cid, data, d = obj.get("id"), obj.get("data"), obj.get("dir")
                if (d not in ("tx", "rx") or not isinstance(cid, int) or not 0 <= cid <= 0x7FF
                        or not isinstance(data, str) or len(data) > 2 * p.MAX_LEN):
                    raise ValueError(f"{where}: bad frame record")
                try:
                    raw = bytes.fromhex(data)
                except ValueError:
                    raise ValueError(f"{where}: bad frame data") from None
                frames.append({"t": t, "dir": d, "frame": p.Frame(cid, raw)})
            elif kind != "summary":
                raise ValueError(f"{where}: unknown record kind {kind!r}")
    if header is None:
        raise ValueError(f"{path}: empty")
    return header, steps, frames


def envelope_trajectory(steps: list[dict]):
    """The recorded bodies' positions as an envelope ``Trajectory`` (t, (n, 5, 2))."""
    rows = [(s["t"], s["body_xy"]) for s in steps if s["body_xy"] is not None]
    if len(rows) < 2:
        raise ValueError("the recording has no body positions (a run with the sim's ground "
                         "truth or a camera records them)")
    return Trajectory(np.array([r[0] for r in rows]), np.array([r[1] for r in rows], float))
