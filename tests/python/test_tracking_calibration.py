"""Intrinsic calibration from synthetic checkerboard and ChArUco views with known intrinsics."""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from support.tracking_scenes import (  # noqa: E402
    Degradation,
    PinholeCamera,
    SceneRenderer,
    SnakeScene,
    checkerboard_texture,
    snake_chain_pose,
)

from snake.hw.tracking.calibration import (  # noqa: E402
    CameraCalibration,
    calibrate_charuco,
    calibrate_checkerboard,
    charuco_board,
)
from snake.hw.tracking.detector import MarkerDetector  # noqa: E402
from snake.hw.tracking.homography import estimate_floor_pose  # noqa: E402
from snake.hw.tracking.layout import MarkerLayout, default_floor_markers  # noqa: E402


@pytest.fixture(scope="module")
def renderer() -> SceneRenderer:
    layout = MarkerLayout(floor_markers=default_floor_markers(0.6, 0.42, 0.08))
    return SceneRenderer(PinholeCamera.overhead(), layout, seed=3)


def _board_poses(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Board orientations (columns u, v, normal) and centres spread over the field of view."""
    rng = np.random.default_rng(seed)
    poses = []
    for k in range(n):
        ax, ay = rng.uniform(-0.6, 0.6, 2)  # up to ~35 deg tilt: needed to separate f from depth
        rot, _ = cv2.Rodrigues(np.array([ax, ay, rng.uniform(-0.4, 0.4)]))
        # spiral of centres so that the corners of the image are covered (distortion)
        ang = 2 * np.pi * k / n
        centre = np.array([0.3 * np.cos(ang), 0.22 * np.sin(ang), rng.uniform(0.6, 0.8)])
        poses.append((rot, centre))
    return poses


def _check(calib: CameraCalibration, renderer: SceneRenderer) -> None:
    cam = renderer.camera
    k_true = cam.camera_matrix
    # Intrinsics: corner noise is ~0.05 px, so the fit's RMS residual must be far below
    # 0.3 px; f and the principal point are correlated with the board tilts and trade off
    # against each other by ~0.5 % and a few px in 14 views, so 1.5 % and 5 px are the bounds.
    assert calib.rms < 0.3
    assert abs(calib.camera_matrix[0, 0] / k_true[0, 0] - 1) < 0.015
    assert abs(calib.camera_matrix[1, 1] / k_true[1, 1] - 1) < 0.015
    assert np.abs(calib.camera_matrix[:2, 2] - k_true[:2, 2]).max() < 5.0
    # What the tracker needs: floor coordinates.  A principal-point error is absorbed by the
    # camera rotation fitted to the floor markers with the same intrinsics, so the check is
    # end to end: floor pose from a rendered image with the estimated intrinsics, then
    # back-projection of exact image points of a floor grid at the body-marker height.
    img = renderer.render_patches(renderer.scene_patches(_empty_scene()), Degradation(2.0))
    det = MarkerDetector().detect(img)
    proj = estimate_floor_pose(det.corners, det.ids, renderer.layout, calib)
    h = renderer.layout.body_marker_height
    gx, gy = np.meshgrid(np.linspace(-0.55, 0.55, 9), np.linspace(-0.4, 0.4, 7))
    truth = np.column_stack([gx.ravel(), gy.ravel()])
    px = cam.project(np.column_stack([truth, np.full(len(truth), h)]))
    err = np.linalg.norm(proj.image_to_plane(px, h) - truth, axis=1)
    # 2 mm = 0.8 px at 2.5 mm/px over the whole tracked area, far below a body width (50 mm)
    assert err.max() < 2e-3, err.max()


def _empty_scene() -> SnakeScene:
    """A straight robot and the goal, used only for their floor markers."""
    xy, yaw = snake_chain_pose((0.25, 0.0), np.pi, np.zeros(4))
    return SnakeScene(xy, yaw, np.array([-0.3, 0.3]))


def test_checkerboard_calibration_recovers_intrinsics(renderer: SceneRenderer, tmp_path) -> None:
    inner, square = (8, 6), 0.025
    tex = checkerboard_texture(inner, square_px=40)
    size = (tex.shape[1] / 40 * square, tex.shape[0] / 40 * square)
    images = [
        renderer.render_board(tex, size, rot, centre, Degradation(noise_sigma=2, blur_sigma=0.6))
        for rot, centre in _board_poses(14, seed=1)
    ]
    calib = calibrate_checkerboard(images, inner, square)
    _check(calib, renderer)
    calib.to_json(tmp_path / "cam.json")
    back = CameraCalibration.from_json(tmp_path / "cam.json")
    np.testing.assert_allclose(back.camera_matrix, calib.camera_matrix)
    np.testing.assert_allclose(back.dist_coeffs, calib.dist_coeffs)


def test_charuco_calibration_recovers_intrinsics(renderer: SceneRenderer) -> None:
    board = charuco_board((9, 7), 0.035, 0.026, "DICT_5X5_50")
    px_per_m = 2000
    w, h = 9 * 0.035, 7 * 0.035
    tex = board.generateImage((int(w * px_per_m), int(h * px_per_m)), marginSize=0)
    images = [
        renderer.render_board(tex, (w, h), rot, centre, Degradation(noise_sigma=2, blur_sigma=0.6))
        for rot, centre in _board_poses(14, seed=2)
    ]
    calib = calibrate_charuco(images, board)
    _check(calib, renderer)


def test_calibration_needs_enough_views(renderer: SceneRenderer) -> None:
    blank = renderer.render_patches([])
    with pytest.raises(ValueError, match="board found in 0 images"):
        calibrate_checkerboard([blank, blank], (8, 6), 0.025)
