"""Detection against plain ``cv2.aruco`` on scenes rendered with OpenCV's marker generator.

The scenes (``aruco_scenes``) share no code with ``snake.hw.tracking``: 640x480, camera 1.6 m
up (f = 600 px), 50 mm body markers at 40 mm height (~19 px), blur 0.7 px, noise 3 -- the set
of issue 20 -- and a harder set with the camera at 2.0 m (16 px markers).
"""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

import aruco_scenes as sc  # noqa: E402

from snake.hw.tracking.calibration import CameraCalibration  # noqa: E402
from snake.hw.tracking.detector import MarkerDetector  # noqa: E402
from snake.hw.tracking.filters import wrap_angle  # noqa: E402
from snake.hw.tracking.homography import FloorProjector  # noqa: E402
from snake.hw.tracking.layout import MarkerLayout  # noqa: E402
from snake.hw.tracking.tracker import Tracker  # noqa: E402

DICT = cv2.aruco.DICT_4X4_50


def scene_set(height: float, n: int, seed: int, noise: float = 3.0, blur: float = 0.7):
    cam = sc.OverheadCamera.default(height=height)
    scenes = sc.overhead_scenes(n, seed=seed)
    frames = [sc.render(cam, s, blur=blur, noise=noise, seed=k) for k, s in enumerate(scenes)]
    return cam, scenes, frames


@pytest.fixture(scope="module")
def issue_set():
    return scene_set(1.6, 6, 20)


def tracker_for(cam: sc.OverheadCamera) -> Tracker:
    calib = CameraCalibration(cam.camera_matrix, np.zeros(5), cam.image_size)
    return Tracker(FloorProjector(calib, cam.rotation, cam.translation), MarkerLayout())


def plain_ids(frame: np.ndarray, method: int = cv2.aruco.CORNER_REFINE_NONE) -> set[int]:
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = method
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(DICT), p)
    _, ids, _ = det.detectMarkers(frame)
    return set() if ids is None else set(ids.ravel().tolist())


@pytest.mark.parametrize("height, n, seed", [(1.6, 6, 20), (2.0, 12, 5)])
def test_no_body_marker_lost_that_plain_aruco_finds(height, n, seed) -> None:
    """Per frame, every body marker of a default ArucoDetector survives detection, the edge
    refinement and the tracker's 25 % size check."""
    cam, _, frames = scene_set(height, n, seed)
    tracker = tracker_for(cam)
    plain_total = ours_total = 0
    for f in frames:
        plain = plain_ids(f) & set(sc.BODY_IDS)
        xy, _ = tracker.measure(tracker.detector.detect(f))
        ours = {sc.BODY_IDS[k] for k in range(5) if np.isfinite(xy[k, 0])}
        assert plain <= ours, f"lost {sorted(plain - ours)}"
        plain_total += len(plain)
        ours_total += len(ours)
    # the scenes are not trivially empty: plain OpenCV finds most markers
    assert plain_total >= 0.9 * 5 * n
    assert ours_total >= plain_total


def test_rescue_pass_finds_more_small_noisy_markers() -> None:
    """16 px markers at noise 5 + blur 1 px: OpenCV's defaults find ~45 %; the second pass
    (bits read at 8 px per cell) finds clearly more (bench: 72 vs 45 of 100) and never
    reports an id outside the expected ones."""
    _, _, frames = scene_set(2.0, 12, 5, noise=5.0, blur=1.0)
    expected = (*sc.BODY_IDS, sc.GOAL_ID)
    md = MarkerDetector(expected_ids=expected)
    plain_n = ours_n = 0
    for f in frames:
        plain = plain_ids(f)
        ours = set(md.detect(f).ids.tolist())
        assert plain <= ours
        assert ours - plain <= set(expected)
        plain_n += len(plain & set(sc.BODY_IDS))
        ours_n += len(ours & set(sc.BODY_IDS))
    assert ours_n >= plain_n + 5
    assert md.rescued >= ours_n - plain_n


def test_pose_errors_on_opencv_rendered_scenes(issue_set) -> None:
    """Bench on this set: max 0.18 mm and 0.47 deg; the bounds leave ~2.5x margin for other
    OpenCV versions (plain cv2.aruco corners give 1.35 mm and 3.1 deg)."""
    cam, scenes, frames = issue_set
    tracker = tracker_for(cam)
    pe, he = [], []
    for f, s in zip(frames, scenes, strict=True):
        xy, hd = tracker.measure(tracker.detector.detect(f))
        for k, m in enumerate(s.markers[:5]):
            assert np.isfinite(xy[k, 0])
            pe.append(np.hypot(xy[k, 0] - m.x, xy[k, 1] - m.y))
            he.append(abs(float(wrap_angle(hd[k] - m.yaw))))
    assert max(pe) < 0.5e-3
    assert np.rad2deg(max(he)) < 1.2


def test_edge_fit_beats_opencv_corner_refinements(issue_set) -> None:
    """Corner RMS against the true projection: edge fit 0.09 px; OpenCV's SUBPIX 0.56 px,
    CONTOUR 0.82 px, none 0.78 px (bench).  Require at least 3x better than the best."""
    cam, scenes, frames = issue_set

    def corner_rms(detect) -> float:
        errs = []
        for f, s in zip(frames, scenes, strict=True):
            ids, corners = detect(f)
            for m in s.markers[:5]:
                k = np.flatnonzero(ids == m.marker_id)
                errs.append(np.linalg.norm(corners[k[0]] - sc.true_corners(cam, m), axis=1))
        return float(np.sqrt(np.mean(np.concatenate(errs) ** 2)))

    def opencv(method):
        p = cv2.aruco.DetectorParameters()
        p.cornerRefinementMethod = method
        det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(DICT), p)

        def run(f):
            c, i, _ = det.detectMarkers(f)
            return i.ravel(), np.asarray(c, float).reshape(-1, 4, 2)
        return run

    md = MarkerDetector()
    ours = corner_rms(lambda f: (md.detect(f).ids, md.detect(f).corners))
    best_opencv = min(corner_rms(opencv(m)) for m in (cv2.aruco.CORNER_REFINE_NONE,
                                                       cv2.aruco.CORNER_REFINE_SUBPIX,
                                                       cv2.aruco.CORNER_REFINE_CONTOUR))
    assert ours < best_opencv / 3
    assert ours < 0.2  # px; 0.09 measured
