"""Overhead-camera tracking of the robot and the goal with ArUco markers.

Pipeline: :class:`CameraSource` frames -> :class:`MarkerDetector` (``cv2.aruco``) ->
:class:`FloorProjector` (intrinsics from :mod:`~snake.hw.tracking.calibration`, camera pose
from surveyed floor markers, one plane homography per marker height) -> per-marker floor pose
-> :class:`ChainEstimator` (Kalman-filtered positions, headings, velocities; occluded markers
held and flagged) -> :func:`c1_observation` / :func:`r2_observation`.
:mod:`~snake.hw.tracking.sheet` prints the markers and the calibration board,
:mod:`~snake.hw.tracking.overlay` draws what the tracker sees; the ``snake markers``,
``snake camera`` and ``snake track`` commands drive them.

Attributes are loaded lazily, so ``import snake.hw.tracking`` does not import OpenCV;
:mod:`snake.hw.tracking.chain_state`, :mod:`~snake.hw.tracking.filters` and
:mod:`~snake.hw.tracking.layout` never do.  See ``docs/tracking.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "CameraCalibration": "calibration",
    "calibrate_charuco": "calibration",
    "calibrate_checkerboard": "calibration",
    "calibration_problems": "calibration",
    "charuco_board": "calibration",
    "ChainEstimator": "chain_state",
    "ChainEstimatorConfig": "chain_state",
    "ChainState": "chain_state",
    "c1_observation": "chain_state",
    "goal_relative_state": "chain_state",
    "link_curvatures": "chain_state",
    "r2_observation": "chain_state",
    "Detections": "detector",
    "MarkerDetector": "detector",
    "default_parameters": "detector",
    "rescue_parameters": "detector",
    "marker_plane_pose": "detector",
    "ConstantVelocityFilter": "filters",
    "wrap_angle": "filters",
    "FloorProjector": "homography",
    "estimate_floor_pose": "homography",
    "floor_pose_problems": "homography",
    "FloorMarker": "layout",
    "MarkerLayout": "layout",
    "default_floor_markers": "layout",
    "draw_overlay": "overlay",
    "marker_sheets": "sheet",
    "write_sheets": "sheet",
    "CameraSource": "tracker",
    "iter_frames": "tracker",
    "Tracker": "tracker",
    "TrackingResult": "tracker",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
