"""``snake camera``: intrinsic calibration and the camera's pose over the floor.

Examples::

    snake camera calibrate views/*.png -o camera.json                 # ChArUco 7x5 (sheet)
    snake camera calibrate --source 0 --views 20 -o camera.json       # live, board waved
    snake camera calibrate views/*.png --checkerboard 8x6 --square 25 -o camera.json
    snake camera floor --camera camera.json --layout layout.json -o floor_pose.json --source 0
    snake camera floor --camera camera.json --layout layout.json -o floor_pose.json floor.png

Both print the RMS reprojection error and a verdict; they exit with status 1 (and write
nothing) when the result is out of range.  See ``docs/tracking.md``.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable

import cv2
import numpy as np

from snake.commands.markers import add_board_arguments, board_from_args, parse_grid
from snake.hw.tracking.calibration import (
    CameraCalibration,
    calibrate_charuco,
    calibrate_checkerboard,
    calibration_problems,
    find_checkerboard,
)
from snake.hw.tracking.detector import MarkerDetector
from snake.hw.tracking.homography import (
    camera_tilt_deg,
    estimate_floor_pose,
    floor_pose_problems,
)
from snake.hw.tracking.layout import MarkerLayout
from snake.hw.tracking.tracker import iter_frames

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake camera calibrate`` and ``snake camera floor``."""
    ap = subparsers.add_parser("camera", help="camera intrinsics and floor pose",
                               description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="camera_command", metavar="STEP", required=True)

    cal = sub.add_parser("calibrate", help="intrinsics from checkerboard or ChArUco views",
                         description="Intrinsic calibration from images, a video or a camera.")
    cal.add_argument("images", nargs="*", metavar="IMAGE",
                     help="board views (png/jpg); or use --source")
    cal.add_argument("--source", metavar="DEV|VIDEO",
                     help="camera index / device or video file to take views from")
    cal.add_argument("--views", type=int, default=20,
                     help="views to collect from --source (default: 20)")
    cal.add_argument("-o", "--out", required=True, metavar="camera.json",
                     help="where to write the intrinsics (--calib of snake track / run)")
    cal.add_argument("--checkerboard", type=parse_grid, metavar="COLSxROWS",
                     help="use a checkerboard with this many inner corners instead of ChArUco")
    add_board_arguments(cal)
    cal.add_argument("--force", action="store_true",
                     help="write the result even if the verdict is bad")
    cal.set_defaults(func=run_calibrate)

    fl = sub.add_parser("floor", help="camera pose from the surveyed floor markers",
                        description="Camera pose over the floor from surveyed floor markers.")
    fl.add_argument("images", nargs="*", metavar="IMAGE",
                    help="frames with the floor markers in view; or use --source")
    fl.add_argument("--source", metavar="DEV|VIDEO", help="camera index / device or video file")
    fl.add_argument("--frames", type=int, default=30,
                    help="frames to try from --source (default: 30); the best fit is kept")
    fl.add_argument("--camera", "--calib", dest="calib", required=True, metavar="camera.json",
                    help="intrinsics from 'snake camera calibrate'")
    fl.add_argument("--layout", required=True, metavar="layout.json",
                    help="layout with the surveyed floor_markers")
    fl.add_argument("--expect-height", type=float, metavar="M",
                    help="measured camera height above the floor [m], checked to 10 %%")
    fl.add_argument("-o", "--out", required=True, metavar="floor_pose.json",
                    help="where to write the floor pose (--floor-pose of snake track / run)")
    fl.add_argument("--force", action="store_true",
                    help="write the result even if the verdict is bad")
    fl.set_defaults(func=run_floor)


def _sources(args: argparse.Namespace) -> list[str]:
    if bool(args.images) == bool(args.source):
        raise ValueError("give IMAGE files or --source, not both or neither")
    return list(args.images) if args.images else [str(args.source)]


def _say(line: str) -> None:
    """Command result on stdout (logging goes to stderr)."""
    sys.stdout.write(line + "\n")


def _report(title: str, lines: list[str], errors: list[str], warnings: list[str],
            args: argparse.Namespace, save: Callable[[str], None]) -> int:
    """Print the result and its verdict, write ``args.out`` unless it is bad (or ``--force``);
    returns the exit code."""
    _say(title)
    for line in lines:
        _say(f"  {line}")
    for w in warnings:
        _say(f"  warning: {w}")
    for e in errors:
        _say(f"  PROBLEM: {e}")
    _say("  verdict: " + ("BAD, not usable" if errors else
                           "usable, see warnings" if warnings else "good"))
    if errors and not args.force:
        _say(f"  {args.out} not written (use --force to write it anyway)")
        return 1
    save(args.out)
    _say(f"  wrote {args.out}")
    return 0


def _board_found(gray: np.ndarray, args: argparse.Namespace,
                 detector: cv2.aruco.CharucoDetector | None) -> np.ndarray | None:
    """Image points of the board in a frame (for view selection), or None."""
    if args.checkerboard:
        return find_checkerboard(gray, args.checkerboard)
    corners, ids, _, _ = detector.detectBoard(gray)
    return None if ids is None or len(ids) < 6 else corners.reshape(-1, 2)


def run_calibrate(args: argparse.Namespace) -> int:
    """``snake camera calibrate``; returns the exit code."""
    if args.views < 5:
        raise ValueError("--views must be at least 5")
    board = None if args.checkerboard else board_from_args(args)
    detector = None if board is None else cv2.aruco.CharucoDetector(board)
    views: list[np.ndarray] = []
    last_centre = None
    live = args.source is not None
    seen = 0
    for frame, _ in iter_frames(_sources(args)):
        seen += 1
        gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        if views and gray.shape != views[0].shape:
            raise ValueError("all views must have the same size")
        pts = _board_found(gray, args, detector) if live else True
        if pts is None:
            continue
        if live:
            # keep a frame only if the board moved by 5 % of the image since the last view
            centre = pts.mean(axis=0)
            if last_centre is not None and np.linalg.norm(centre - last_centre) < 0.05 * max(
                    gray.shape):
                continue
            last_centre = centre
            log.info("view %d/%d taken", len(views) + 1, args.views)
        views.append(gray)
        if live and len(views) >= args.views:
            break
    if not views:
        raise ValueError("no frames read")
    if args.checkerboard:
        calib = calibrate_checkerboard(views, args.checkerboard, args.square * 1e-3)
        used = sum(find_checkerboard(v, args.checkerboard) is not None for v in views)
    else:
        calib = calibrate_charuco(views, board)
        used = sum(_board_found(v, args, detector) is not None for v in views)
    errors, warnings = calibration_problems(calib, used)
    k = calib.camera_matrix
    w, h = calib.image_size
    lines = [f"views: {used} with the board of {seen} frames read, image {w}x{h} px",
             f"RMS reprojection error: {calib.rms:.3f} px (good < 0.5 px)",
             f"focal length: fx {k[0, 0]:.1f} px, fy {k[1, 1]:.1f} px; principal point "
             f"({k[0, 2]:.1f}, {k[1, 2]:.1f}) px; "
             f"horizontal field of view {np.degrees(2 * np.arctan(w / 2 / k[0, 0])):.1f} deg",
             f"distortion k1 {calib.dist_coeffs[0]:+.4f}, k2 {calib.dist_coeffs[1]:+.4f}",
             "camera height: set by 'snake camera floor'; at 1.6 m a 50 mm marker is "
             f"{k[0, 0] * 0.05 / 1.56:.0f} px wide"]
    return _report("camera calibration", lines, errors, warnings, args, calib.to_json)


def run_floor(args: argparse.Namespace) -> int:
    """``snake camera floor``; returns the exit code."""
    calib = CameraCalibration.from_json(args.calib)
    layout = MarkerLayout.from_json(args.layout)
    if not layout.floor_markers:
        raise ValueError(f"{args.layout} lists no floor_markers: write one with "
                         "'snake markers --write-layout layout.json' and enter the survey")
    detector = MarkerDetector(layout.dictionary, expected_ids=layout.floor_ids)
    best = None
    frames = 0
    seen_ids: set[int] = set()
    max_frames = args.frames if args.source is not None else None
    for frame, _ in iter_frames(_sources(args), max_frames=max_frames):
        frames += 1
        size = (frame.shape[1], frame.shape[0])
        if size != calib.image_size:
            raise ValueError(f"frame is {size[0]}x{size[1]} px but {args.calib} was "
                             f"calibrated at {calib.image_size[0]}x{calib.image_size[1]} px")
        det = detector.detect(frame)
        floor = [i for i in det.ids.tolist() if i in layout.floor_ids]
        seen_ids.update(floor)
        if len(floor) < 2:
            continue
        proj = estimate_floor_pose(det.corners, det.ids, layout, calib)
        key = (len(set(floor)), -proj.reprojection_rms)
        if best is None or key > best[0]:
            best = (key, proj, sorted(set(floor)))
    if best is None:
        raise ValueError(f"fewer than 2 floor markers of {list(layout.floor_ids)} seen in "
                         f"{frames} frame(s) (seen: {sorted(seen_ids) or 'none'})")
    _, proj, ids = best
    errors, warnings = floor_pose_problems(proj, layout, args.expect_height)
    pos = proj.camera_position
    lines = [f"floor markers used: {ids} (best of {frames} frame(s))",
             f"RMS reprojection error: {proj.reprojection_rms:.3f} px (good < 0.5 px)",
             f"camera height: {pos[2]:.3f} m above the floor, over floor point "
             f"({pos[0]:+.3f}, {pos[1]:+.3f}) m; optical axis {camera_tilt_deg(proj):.1f} deg "
             "from vertical"]
    return _report("floor pose", lines, errors, warnings, args, proj.to_json)
