"""``snake track``: run the camera tracker and draw what it sees.

Examples::

    snake track --camera 0 --calib camera.json --floor-pose floor_pose.json \\
        --layout layout.json --show
    snake track --camera run.mp4 --calib camera.json --floor-pose floor_pose.json \\
        --layout layout.json --out overlay.mp4
    snake track --camera frames/*.png --calib camera.json --floor-pose floor_pose.json \\
        --out overlay.png                                   # overlay-00000.png, ...

The overlay shows detected markers (green: robot and goal, cyan: floor, red: unknown ids),
the filtered body chain B1..B5 with heading arrows (red when held, not seen), the goal and
C1's observation.  The same camera.json / floor_pose.json / layout.json drive
``snake run --camera``.  See ``docs/tracking.md``.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from snake.argtypes import input_file_from
from snake.hw.tracking.calibration import CameraCalibration
from snake.hw.tracking.homography import FloorProjector
from snake.hw.tracking.layout import NUM_BODIES, MarkerLayout
from snake.hw.tracking.overlay import draw_overlay
from snake.hw.tracking.tracker import Tracker, iter_frames

log = logging.getLogger(__name__)

VIDEO_SUFFIXES = {".mp4": "mp4v", ".avi": "MJPG"}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake track``."""
    ap = subparsers.add_parser("track", help="run the camera tracker with a live/recorded overlay",
                               description=__doc__.splitlines()[0])
    ap.add_argument("--camera", nargs="+", required=True, metavar="DEV|VIDEO|IMAGE",
                    help="camera index / device, a video file, or image files")
    ap.add_argument("--calib", required=True, metavar="camera.json",
                    type=input_file_from("snake camera calibrate"),
                    help="camera intrinsics (snake camera calibrate)")
    ap.add_argument("--floor-pose", required=True, metavar="floor_pose.json",
                    type=input_file_from("snake camera floor"),
                    help="camera pose over the floor (snake camera floor)")
    ap.add_argument("--layout", metavar="layout.json",
                    type=input_file_from("snake markers --write-layout"),
                    help="marker layout (snake markers --write-layout; default: the "
                         "built-in layout)")
    ap.add_argument("--show", action="store_true", help="show the overlay in a window (q quits)")
    ap.add_argument("--out", metavar="overlay.mp4|overlay.avi|overlay.png",
                    help="write the overlay as a video, or one PNG per frame")
    ap.add_argument("--frames", type=int, default=None, help="stop after this many frames")
    ap.add_argument("--fps", type=float, default=30.0,
                    help="frame rate of image lists and of the written video (default: 30)")
    ap.set_defaults(func=run)


class _Sink:
    """Where overlay frames go: a video file, numbered PNGs, a window."""

    def __init__(self, out: str | None, show: bool, fps: float) -> None:
        self.out = Path(out) if out else None
        self.show = show
        self.fps = fps
        self.writer = None
        self.count = 0
        if self.out is not None:
            suffix = self.out.suffix.lower()
            if suffix not in (*VIDEO_SUFFIXES, ".png"):
                raise ValueError(f"--out must end in .mp4, .avi or .png, got {self.out.name!r}")
        if show:
            try:
                cv2.namedWindow("snake track", cv2.WINDOW_AUTOSIZE)
            except cv2.error:
                raise ValueError("--show needs OpenCV with GUI support (opencv-python instead "
                                 "of opencv-python-headless); use --out") from None

    def put(self, img: np.ndarray) -> bool:
        """Write/show one frame; False if the user closed the window."""
        if self.out is not None:
            if self.out.suffix.lower() == ".png":
                cv2.imwrite(str(self.out.with_name(f"{self.out.stem}-{self.count:05d}.png")), img)
            else:
                if self.writer is None:
                    code = VIDEO_SUFFIXES[self.out.suffix.lower()]
                    self.writer = cv2.VideoWriter(str(self.out), cv2.VideoWriter_fourcc(*code),
                                                  self.fps, (img.shape[1], img.shape[0]))
                    if not self.writer.isOpened():
                        raise ValueError(f"cannot write video {self.out}")
                self.writer.write(img)
        self.count += 1
        if self.show:
            cv2.imshow("snake track", img)
            if cv2.waitKey(1) & 0xFF in (ord("q"), 27):
                return False
        return True

    def close(self) -> None:
        if self.writer is not None:
            self.writer.release()
        if self.show:
            cv2.destroyAllWindows()


def run(args: argparse.Namespace) -> int:
    """Track, draw, report detection rates; returns the exit code."""
    if not args.show and not args.out:
        log.info("neither --show nor --out: tracking and reporting only")
    if args.frames is not None and args.frames < 1:
        raise ValueError("--frames must be at least 1")
    if args.fps <= 0:
        raise ValueError("--fps must be positive")
    calib = CameraCalibration.from_json(args.calib)
    projector = FloorProjector.from_json(args.floor_pose, calib)
    layout = MarkerLayout.from_json(args.layout) if args.layout else MarkerLayout()
    tracker = Tracker(projector, layout)
    sink = _Sink(args.out, args.show, args.fps)
    seen = np.zeros(NUM_BODIES + 1)
    frames = valid = 0
    proc = 0.0
    try:
        for frame, t in iter_frames(args.camera, args.fps, args.frames):
            t0 = time.perf_counter()
            res = tracker.process(frame, t)
            proc += time.perf_counter() - t0
            frames += 1
            valid += int(res.state.valid)
            seen += np.isfinite(res.marker_xy[:, 0])
            if (args.show or args.out) and not sink.put(draw_overlay(frame, res, tracker)):
                break
    finally:
        sink.close()
    if frames == 0:
        raise ValueError("no frames read")
    names = [f"B{k + 1}" for k in range(NUM_BODIES)] + ["goal"]
    rates = ", ".join(f"{n} {100 * s / frames:.0f} %" for n, s in zip(names, seen, strict=True))
    sys.stdout.write(f"{frames} frames, valid state in {100 * valid / frames:.0f} %, "
                     f"{frames / max(proc, 1e-9):.0f} frames/s processing\n"
                     f"markers measured: {rates}\n")
    if args.out:
        sys.stdout.write(f"overlay written to {args.out}\n")
    return 0
