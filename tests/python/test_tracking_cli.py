"""Round trip of the set-up commands on frames rendered with OpenCV's marker generator:
``snake markers`` -> photographs of the printed board -> ``snake camera calibrate`` ->
``snake camera floor`` -> ``snake track`` -> the files ``snake run --camera`` loads."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

import aruco_scenes as sc  # noqa: E402

from snake.cli import main  # noqa: E402
from snake.hw import observers  # noqa: E402
from snake.hw.tracking.calibration import (  # noqa: E402
    CameraCalibration,
    calibration_problems,
    charuco_board,
)
from snake.hw.tracking.layout import FloorMarker, MarkerLayout  # noqa: E402
from snake.hw.tracking.sheet import marker_sheets, rasterize  # noqa: E402


def write_frames(folder, frames, stem="f") -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, f in enumerate(frames):
        p = folder / f"{stem}{k:03d}.png"
        cv2.imwrite(str(p), f)
        paths.append(str(p))
    return paths


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """camera.json from photographed sheet pages, a layout matching the scenes."""
    d = tmp_path_factory.mktemp("cam")
    page = rasterize(marker_sheets(MarkerLayout(), charuco_board())[-1], 100.0)
    k_true, views = sc.board_views(page, page.shape[1] / 100.0 * 0.0254, n=14)
    paths = write_frames(d / "views", views, "view")
    code = main(["camera", "calibrate", *paths, "-o", str(d / "camera.json")])
    layout = MarkerLayout(floor_markers=tuple(
        FloorMarker(i, x, y, 0.0, sc.FLOOR_SIDE)
        for i, (x, y) in zip(sc.FLOOR_IDS, sc.FLOOR_XY, strict=True)))
    layout.to_json(d / "layout.json")
    return d, code, k_true


def test_calibrate_from_photographed_sheet(setup, capsys) -> None:
    """Board views (14, tilted up to ~30 deg, noise 2): f within 1 % and the principal point
    within 3 px (the views pin both down to ~0.3 % / 1 px; margins for view geometry)."""
    d, code, k_true = setup
    assert code == 0
    calib = CameraCalibration.from_json(d / "camera.json")
    assert calib.rms < 0.5
    assert abs(calib.camera_matrix[0, 0] / k_true[0, 0] - 1) < 0.01
    assert np.abs(calib.camera_matrix[:2, 2] - k_true[:2, 2]).max() < 3.0


def test_calibration_verdicts() -> None:
    k = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
    good = CameraCalibration(k, np.zeros(5), (640, 480), 0.2)
    assert calibration_problems(good, 20) == ([], [])
    errors, _ = calibration_problems(CameraCalibration(k, np.zeros(5), (640, 480), 1.7), 20)
    assert "RMS" in errors[0]
    k_bad = k.copy()
    k_bad[0, 2] = 500
    errors, warnings = calibration_problems(CameraCalibration(k_bad, np.zeros(5), (640, 480),
                                                              0.6), 6)
    assert any("principal point" in e for e in errors) and len(warnings) == 2


def robot_frames(n: int) -> tuple[list, list]:
    """A robot gliding 4 mm per frame along +x, slightly bent."""
    cam = sc.OverheadCamera.default()
    scenes = [sc.robot_scene(np.array([0.05 + 0.004 * k, 0.02]), 0.1,
                             np.array([0.2, -0.2, 0.2, -0.2]), np.array([0.4, -0.25]))
              for k in range(n)]
    return [sc.render(cam, s, seed=k) for k, s in enumerate(scenes)], scenes


@pytest.fixture(scope="module")
def floor(setup):
    d, _, _ = setup
    frames, scenes = robot_frames(12)
    paths = write_frames(d / "run", frames)
    code = main(["camera", "floor", "--camera", str(d / "camera.json"), "--layout",
                 str(d / "layout.json"), "-o", str(d / "floor_pose.json"), paths[0]])
    return d, code, paths, scenes


def test_floor_pose_reports_camera_height(floor, capsys) -> None:
    d, code, paths, _ = floor
    assert code == 0
    pose = json.loads((d / "floor_pose.json").read_text())
    cam = sc.OverheadCamera.default()
    centre = -np.array(pose["rotation"]).T @ np.array(pose["translation"])
    # the rendered camera is 1.6 m up; calibrated intrinsics put it within ~1 %
    assert abs(centre[2] - sc.CAMERA_HEIGHT) < 0.02
    assert np.allclose(-cam.rotation.T @ cam.translation, centre, atol=0.02)
    # a wrong expected height (e.g. markers printed at the wrong scale) is a clear failure
    out = d / "bad_pose.json"
    assert main(["camera", "floor", "--camera", str(d / "camera.json"), "--layout",
                 str(d / "layout.json"), "-o", str(out), "--expect-height", "2.0",
                 paths[0]]) == 1
    assert not out.exists()
    text = capsys.readouterr().out
    assert "camera height: 1.6" in text and "verdict: BAD" in text


def test_floor_needs_floor_markers(setup, tmp_path) -> None:
    d, _, _ = setup
    MarkerLayout().to_json(tmp_path / "nofloor.json")
    frames, _ = robot_frames(1)
    paths = write_frames(tmp_path, frames)
    assert main(["camera", "floor", "--camera", str(d / "camera.json"), "--layout",
                 str(tmp_path / "nofloor.json"), "-o", str(tmp_path / "p.json"), *paths]) == 1


def test_track_writes_overlay_and_tracks_every_body(floor, capsys) -> None:
    d, _, paths, _ = floor
    code = main(["track", "--camera", *paths, "--calib", str(d / "camera.json"),
                 "--floor-pose", str(d / "floor_pose.json"), "--layout", str(d / "layout.json"),
                 "--out", str(d / "overlay.png")])
    assert code == 0
    out = capsys.readouterr().out
    assert "valid state in 100 %" in out
    assert "B1 100 %, B2 100 %, B3 100 %, B4 100 %, B5 100 %, goal 100 %" in out
    overlays = sorted(d.glob("overlay-*.png"))
    assert len(overlays) == len(paths)
    # the overlay differs from the frame where it draws (chain, text), same size
    a = cv2.imread(str(overlays[-1]))
    b = cv2.imread(paths[-1])
    assert a.shape == b.shape and np.mean(np.any(a != b, axis=2)) > 0.01
    # video output
    assert main(["track", "--camera", *paths, "--calib", str(d / "camera.json"),
                 "--floor-pose", str(d / "floor_pose.json"), "--layout", str(d / "layout.json"),
                 "--out", str(d / "overlay.mp4")]) == 0
    cap = cv2.VideoCapture(str(d / "overlay.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == len(paths)


def test_run_camera_loads_the_same_files(floor) -> None:
    """``snake run --camera`` path: observers.load_camera on a recorded video with the files the
    set-up commands wrote yields valid C1 observations close to the truth."""
    d, _, paths, scenes = floor
    video = d / "run.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for p in paths:
        w.write(cv2.imread(p))
    w.release()
    obs = observers.load_camera(str(video), d / "camera.json", d / "floor_pose.json",
                           d / "layout.json", pace=False, max_age=60.0).start()
    try:
        deadline = time.monotonic() + 30
        while not obs.ended and time.monotonic() < deadline:
            time.sleep(0.05)
        stats = obs.stats()
        c1 = obs.observation()
    finally:
        obs.close()
    assert stats["frames"] == len(paths) and stats["valid_frames"] >= len(paths) - 1
    assert c1 is not None
    head = np.array([scenes[-1].markers[0].x, scenes[-1].markers[0].y])
    goal = np.array([scenes[-1].markers[5].x, scenes[-1].markers[5].y])
    # rho_g within 2 mm (pose errors ~0.2 mm, MJPG compression and filter lag on 4 mm/frame)
    assert abs(c1[0] - np.linalg.norm(goal - head)) < 2e-3


def test_calibrate_and_floor_from_a_video_source(setup, floor, tmp_path, capsys) -> None:
    """``--source`` reads a camera or a video: views are taken only when the board has moved,
    and ``camera floor`` keeps the best of the frames."""
    d, _, k_true = setup
    page = rasterize(marker_sheets(MarkerLayout(), charuco_board())[-1], 100.0)
    _, views = sc.board_views(page, page.shape[1] / 100.0 * 0.0254, n=14, seed=4)
    video = tmp_path / "board.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for v in views:
        for _ in range(3):  # each pose held for 3 frames: only one of them becomes a view
            w.write(cv2.cvtColor(v, cv2.COLOR_GRAY2BGR))
    w.release()
    out = tmp_path / "camera.json"
    assert main(["camera", "calibrate", "--source", str(video), "--views", "12", "-o",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "views: 12 with the board" in text
    calib = CameraCalibration.from_json(out)
    assert abs(calib.camera_matrix[0, 0] / k_true[0, 0] - 1) < 0.015
    _, _, paths, _ = floor
    run = tmp_path / "run.avi"
    w = cv2.VideoWriter(str(run), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for p in paths[:4]:
        w.write(cv2.imread(p))
    w.release()
    assert main(["camera", "floor", "--camera", str(d / "camera.json"), "--layout",
                 str(d / "layout.json"), "-o", str(tmp_path / "pose.json"), "--source",
                 str(run), "--expect-height", "1.6"]) == 0
    assert "best of 4 frame(s)" in capsys.readouterr().out


@pytest.mark.parametrize("name, edit, message", [
    ("layout.json", lambda d: d.update(body_marker_heigth=0.04), "unknown keys"),
    ("layout.json", lambda d: d.update(body_ids=[1, 2, 3]), "need 5 body ids"),
    ("layout.json", lambda d: d["floor_markers"][0].update(x="0.6"), "expected a number"),
    ("layout.json", lambda d: d.update(body_marker_size=-0.05), "must be positive"),
    ("camera.json", lambda d: d.update(camera_matrix=[[1, 0], [0, 1]]), "shape (3, 3)"),
    ("camera.json", lambda d: d.update(image_size=[640, 480.5]), "image_size"),
    ("floor_pose.json", lambda d: d.update(rotation=[[2, 0, 0], [0, 1, 0], [0, 0, 1]]),
     "not a rotation"),
    ("floor_pose.json", lambda d: d.update(translation=[0, 0, float("inf")]), "finite"),
])
def test_tracking_files_are_read_strictly(floor, tmp_path, caplog, name, edit, message) -> None:
    """Hand-edited files with typos, wrong shapes or types fail with a clear message (exit 1),
    never with a traceback or a silent default."""
    d, _, paths, _ = floor
    files = {n: json.loads((d / n).read_text())
             for n in ("layout.json", "camera.json", "floor_pose.json")}
    edit(files[name])
    for n, data in files.items():
        (tmp_path / n).write_text(json.dumps(data))
    code = main(["track", "--camera", paths[0], "--calib", str(tmp_path / "camera.json"),
                 "--floor-pose", str(tmp_path / "floor_pose.json"), "--layout",
                 str(tmp_path / "layout.json")])
    assert code == 1
    assert message in caplog.text


def test_show_without_gui_is_a_clear_error(floor, caplog) -> None:
    """The project installs headless OpenCV: ``--show`` must say so and exit 1."""
    try:
        cv2.namedWindow("probe")
        cv2.destroyAllWindows()
        pytest.skip("this OpenCV has a GUI")
    except cv2.error:
        pass
    d, _, paths, _ = floor
    assert main(["track", "--camera", paths[0], "--calib", str(d / "camera.json"),
                 "--floor-pose", str(d / "floor_pose.json"), "--show"]) == 1
    assert "GUI support" in caplog.text
