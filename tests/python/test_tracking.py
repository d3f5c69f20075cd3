"""Camera tracking on synthetic images rendered with known marker poses.

Scale of the synthetic set-up (``PinholeCamera.overhead``): 640x480, f = 600 px, camera 1.6 m
above the floor, so 1 px is 2.7 mm on the floor and a 50 mm body marker is ~19 px wide.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from support.tracking_scenes import (  # noqa: E402
    Degradation,
    PinholeCamera,
    SceneRenderer,
    SnakeScene,
    snake_chain_pose,
)

from snake.hw.tracking.calibration import CameraCalibration  # noqa: E402
from snake.hw.tracking.chain_state import (  # noqa: E402
    ChainEstimator,
    ChainEstimatorConfig,
    goal_relative_state,
    link_curvatures,
)
from snake.hw.tracking.detector import Detections, MarkerDetector  # noqa: E402
from snake.hw.tracking.filters import wrap_angle  # noqa: E402
from snake.hw.tracking.homography import FloorProjector, estimate_floor_pose  # noqa: E402
from snake.hw.tracking.layout import MarkerLayout, default_floor_markers  # noqa: E402
from snake.hw.tracking.tracker import Tracker  # noqa: E402

LINK = 0.0625


@pytest.fixture(scope="module")
def renderer() -> SceneRenderer:
    layout = MarkerLayout(floor_markers=default_floor_markers(0.6, 0.42, 0.08))
    return SceneRenderer(PinholeCamera.overhead(), layout, seed=7)


@pytest.fixture(scope="module")
def projector(renderer: SceneRenderer) -> FloorProjector:
    """Camera pose fitted to the floor markers of a rendered frame (true intrinsics)."""
    cam = renderer.camera
    calib = CameraCalibration(cam.camera_matrix, cam.dist_coeffs, cam.image_size)
    xy, yaw = snake_chain_pose((0.25, 0.0), np.pi, np.zeros(4))
    img = renderer.render_scene(SnakeScene(xy, yaw, np.array([-0.3, 0.3])), Degradation(2.0))
    det = MarkerDetector().detect(img)
    return estimate_floor_pose(det.corners, det.ids, renderer.layout, calib)


def random_scenes(n: int, seed: int) -> list[SnakeScene]:
    """Robots fully in view with random pose and bending, goal clear of the robot."""
    rng = np.random.default_rng(seed)
    out: list[SnakeScene] = []
    while len(out) < n:
        head, yaw0 = rng.uniform([-0.4, -0.3], [0.4, 0.3]), rng.uniform(-np.pi, np.pi)
        xy, yaw = snake_chain_pose(head, yaw0, rng.uniform(-0.6, 0.6, 4))
        goal = rng.uniform([-0.45, -0.3], [0.45, 0.3])
        if np.abs(xy[:, 0]).max() > 0.65 or np.abs(xy[:, 1]).max() > 0.45:
            continue
        if np.linalg.norm(xy - goal, axis=1).min() < 0.15:
            continue
        out.append(SnakeScene(xy, yaw, goal))
    return out


def test_camera_pose_from_floor_markers(projector: FloorProjector) -> None:
    # camera is at (0, 0, 1.6) m; 16 corners at ~0.05 px noise fix it to a millimetre or two
    assert np.linalg.norm(projector.camera_position - [0.0, 0.0, 1.6]) < 3e-3
    assert projector.reprojection_rms < 0.2


def test_homography_round_trip(projector: FloorProjector) -> None:
    pts = np.array([[0.0, 0.0], [0.5, -0.3], [-0.6, 0.4]])
    for h in (0.0, 0.04):
        back = projector.image_to_plane(projector.plane_to_image(pts, h), h)
        np.testing.assert_allclose(back, pts, atol=1e-6)


def test_chain_generator_matches_curvature_definition() -> None:
    angles = np.array([0.4, -0.3, 0.0, 0.25])
    xy, yaw = snake_chain_pose((0.1, -0.2), 0.7, angles)
    np.testing.assert_allclose(link_curvatures(yaw, LINK), angles / LINK, atol=1e-12)
    # body-centre spacing: half bodies + the chord of the arc (2 r sin(a/2), r = L/a)
    lengths = np.array([0.07, 0.05, 0.05, 0.05, 0.06])
    for i, a in enumerate(angles):
        chord = LINK if a == 0 else 2 * LINK / abs(a) * np.sin(abs(a) / 2)
        d = np.linalg.norm(xy[i] - xy[i + 1])
        assert d < 0.5 * (lengths[i] + lengths[i + 1]) + chord + 1e-12
        assert d > 0.5 * (lengths[i] + lengths[i + 1]) + chord - 0.01


DEGRADATIONS = {
    # (degradation, max position error m, max heading error rad, min detection rate)
    # Bounds: clean corners are ~0.02 px off, 0.07 px with noise 3 + blur 0.7 and ~0.2 px in
    # the heavy case; a 19 px marker then has centre errors of 0.05-0.5 px (0.15-1.3 mm) and
    # heading errors of atan(2 x corner error / side) (0.1-1.2 deg).  Measured over 20 other
    # scenes (max position / heading): clean 0.16 mm / 0.52 deg, noise_blur 0.24 / 0.72,
    # motion_blur 0.22 / 0.62 (118/120 found), illumination 0.16 / 0.60, heavy 0.37 / 0.53
    # (82/120 found).  The bounds sit about 2x above those maxima and far below what the
    # controllers could notice (a body is 50 mm wide).
    "clean": (Degradation(), 0.5e-3, np.deg2rad(1.0), 1.0),
    "noise_blur": (Degradation(noise_sigma=3.0, blur_sigma=0.7), 0.6e-3, np.deg2rad(1.5), 1.0),
    "motion_blur": (Degradation(noise_sigma=2.0, motion_blur_px=4.0, motion_angle=0.5), 0.8e-3,
                    np.deg2rad(1.5), 0.95),
    "illumination": (Degradation(noise_sigma=2.0, gain_gradient=0.5), 0.6e-3, np.deg2rad(1.2),
                     1.0),
    "heavy": (Degradation(noise_sigma=6.0, blur_sigma=1.2), 1.5e-3, np.deg2rad(2.0), 0.6),
}


@pytest.mark.parametrize("name", list(DEGRADATIONS))
def test_marker_pose_error_bounds(renderer, projector, name) -> None:
    degradation, max_pos, max_head, min_rate = DEGRADATIONS[name]
    tracker = Tracker(projector, renderer.layout)
    pos_err, head_err, seen, total = [], [], 0, 0
    for scene in random_scenes(6, seed=11):
        img = renderer.render_scene(scene, degradation)
        xy, heading = tracker.measure(tracker.detector.detect(img))
        truth = np.vstack([scene.body_xy, scene.goal_xy])
        ok = np.isfinite(xy[:, 0])
        seen += ok.sum()
        total += len(ok)
        pos_err += list(np.linalg.norm(xy[ok] - truth[ok], axis=1))
        okb = ok[:5]
        head_err += list(np.abs(wrap_angle(heading[:5][okb] - scene.body_yaw[okb])))
    assert seen / total >= min_rate
    assert max(pos_err) < max_pos, max(pos_err)
    assert max(head_err) < max_head, np.rad2deg(max(head_err))


def test_edge_refinement_beats_plain_aruco(renderer, projector) -> None:
    """The edge fit must improve on cv2.aruco's own corners (else it is dead weight)."""
    scene = random_scenes(1, seed=5)[0]
    img = renderer.render_scene(scene, Degradation(noise_sigma=3.0, blur_sigma=0.7))
    errs = {}
    for refine in (False, True):
        p = Tracker(projector, renderer.layout, detector=MarkerDetector(edge_refine=refine))
        xy, _ = p.measure(p.detector.detect(img))
        errs[refine] = np.nanmax(np.linalg.norm(xy[:5] - scene.body_xy, axis=1))
    assert errs[True] < 0.5 * errs[False]


def test_parallax_needs_marker_height(renderer, projector) -> None:
    """Back-projecting a 4 cm high marker onto the floor plane is off by ~r h / H."""
    scene = random_scenes(1, seed=3)[0]
    img = renderer.render_scene(scene)
    det = MarkerDetector().detect(img)
    flat = MarkerLayout(floor_markers=renderer.layout.floor_markers, body_marker_height=0.0)
    wrong, _ = Tracker(projector, flat, size_tolerance=1.0).measure(det)
    right, _ = Tracker(projector, renderer.layout).measure(det)
    r = np.linalg.norm(scene.body_xy - projector.camera_position[:2], axis=1)
    expected = r * 0.04 / (1.6 - 0.04)
    np.testing.assert_allclose(np.linalg.norm(wrong[:5] - scene.body_xy, axis=1), expected,
                               atol=1e-3)
    assert np.linalg.norm(right[:5] - scene.body_xy, axis=1).max() < 1e-3


def test_occluded_marker_is_held_and_flagged(renderer, projector) -> None:
    scene = random_scenes(1, seed=8)[0]
    tracker = Tracker(projector, renderer.layout)
    img = renderer.render_scene(scene, Degradation(noise_sigma=2.0))
    first = tracker.process(img, 0.0).state
    assert first.valid and first.body_visible.all()
    occluded = SnakeScene(scene.body_xy, scene.body_yaw, scene.goal_xy, occluded=(2, 5))
    img_occ = renderer.render_scene(occluded, Degradation(noise_sigma=2.0))
    res = tracker.process(img_occ, 1 / 120)
    st = res.state
    # the occluder covers a corner: the marker must be missing, never reported at a wrong pose
    assert np.isnan(res.marker_xy[2]).all() and np.isnan(res.marker_xy[5]).all()
    assert not st.body_visible[2] and not st.goal_visible
    assert st.body_visible[[0, 1, 3, 4]].all()
    assert any("B3 not seen" in f for f in st.flags) and any("goal not seen" in f for f in st.flags)
    # held at the last estimate (static robot: within a millimetre), state still usable
    assert np.linalg.norm(st.body_xy[2] - scene.body_xy[2]) < 1e-3
    assert st.valid
    obs = tracker.c1_observation(st)
    assert obs.shape == (8,) and np.isfinite(obs).all()
    # occluded for longer than max_hold -> invalid, still no exception
    for k in range(2, 80):
        st = tracker.process(img_occ, k / 120).state
    assert st.body_age[2] > tracker.estimator.config.max_hold and not st.valid
    # reappears -> valid again at once
    st = tracker.process(img, 80 / 120).state
    assert st.valid and st.body_visible.all()


def test_empty_and_colour_frames_never_crash(renderer, projector) -> None:
    tracker = Tracker(projector, renderer.layout)
    st = tracker.process(np.zeros((480, 640), np.uint8), 0.0).state
    assert not st.valid and np.isnan(st.body_xy).all()
    assert np.isnan(tracker.c1_observation(st)).any()
    scene = random_scenes(1, seed=2)[0]
    bgr = cv2.cvtColor(renderer.render_scene(scene), cv2.COLOR_GRAY2BGR)
    st = tracker.process(bgr, 0.01).state
    assert st.valid


def test_duplicate_id_keeps_larger_marker() -> None:
    small = np.array([[0, 0], [5, 0], [5, 5], [0, 5]], float)
    big = small * 4 + 100
    det = Detections(np.array([3, 3]), np.stack([small, big]))
    np.testing.assert_array_equal(det.lookup(3), big)
    assert det.lookup(4) is None


def test_goal_relative_state_geometry() -> None:
    # goal straight ahead, moving towards it at 0.1 m/s
    s = goal_relative_state(np.zeros(2), np.array([0.1, 0.0]), 0.0, 0.0, np.array([1.0, 0.0]))
    np.testing.assert_allclose(s, [1.0, 0.1, 0.0, 0.0], atol=1e-12)
    # goal to the left: theta_g = +pi/2; moving along +x makes the bearing grow
    s = goal_relative_state(np.zeros(2), np.array([0.1, 0.0]), 0.0, 0.2, np.array([0.0, 2.0]))
    np.testing.assert_allclose(s, [2.0, 0.0, np.pi / 2, 0.1 / 2.0 - 0.2], atol=1e-12)
    # v_g from a separate (COM) velocity
    s = goal_relative_state(np.zeros(2), np.zeros(2), 0.0, 0.0, np.array([0.0, 2.0]),
                            approach_velocity=np.array([0.0, 0.05]))
    assert s[1] == pytest.approx(0.05)
    # rate of theta_g equals the finite difference along a curved trajectory
    def pose(t):
        p = np.array([0.3 * t, 0.1 * np.sin(2 * t)])
        v = np.array([0.3, 0.2 * np.cos(2 * t)])
        return p, v, 0.5 * np.sin(3 * t), 1.5 * np.cos(3 * t)

    g = np.array([1.2, 0.4])
    t, h = 0.7, 1e-6
    rate = goal_relative_state(*pose(t), g)[3]
    ahead, behind = goal_relative_state(*pose(t + h), g), goal_relative_state(*pose(t - h), g)
    fd = (ahead[2] - behind[2]) / (2 * h)
    assert abs(rate - fd) < 1e-6


def test_estimator_velocity_and_dropouts() -> None:
    """120 Hz measurements of a gliding, oscillating chain with tracker-level noise."""
    cfg = ChainEstimatorConfig()
    est = ChainEstimator(cfg)
    rng = np.random.default_rng(0)
    v = np.array([0.1, 0.05])
    errs_v, errs_w = [], []
    for k in range(360):
        t = k / 120
        phase = 2 * np.pi * 1.0 * t
        angles = 0.4 * np.sin(phase - np.arange(4))
        xy, yaw = snake_chain_pose(v * t, 0.3 + 0.3 * np.sin(phase), angles)
        z_xy = xy + rng.normal(0, 3e-4, xy.shape)  # 0.3 mm: the heavy-noise error above
        z_yaw = yaw + rng.normal(0, np.deg2rad(0.3), 5)
        if 200 <= k < 206:  # 50 ms dropout of B2
            z_xy[1] = np.nan
        st = est.update(t, z_xy, z_yaw, np.array([1.0, 0.5]))
        if k > 120:  # after 1 s of convergence
            wdot = 0.3 * 2 * np.pi * np.cos(phase)
            errs_w.append(abs(st.body_heading_rate[0] - wdot))
            if not (200 <= k < 215):
                errs_v.append(np.linalg.norm(st.body_velocity[0] - (v + 0)))
        if 200 <= k < 206:
            assert not st.body_visible[1] and st.valid
    # The head translates at v while its heading swings 0.3 rad at 1 Hz (1.9 rad/s peak).
    # Plain differencing at 120 Hz would give 0.3 deg x 120 x sqrt(2) = 0.9 rad/s of noise;
    # the filter (time constant ~50 ms) must stay below 0.3 rad/s RMS (measured 0.22) and
    # 0.9 rad/s peak (measured 0.64, noise plus lag on the 12 rad/s^2 swing).
    assert np.sqrt(np.mean(np.square(errs_w))) < 0.3
    assert max(errs_w) < 0.9
    # 0.3 mm position noise differenced would be 5 cm/s; filtered: RMS 1.4, peak 2.8 cm/s
    # measured; bounds 2 and 4 cm/s (the real robot moves at ~12 cm/s)
    assert np.sqrt(np.mean(np.square(errs_v))) < 0.02
    assert max(errs_v) < 0.04
    # curvature follows the link angle to within the heading noise (0.3 deg x 2 / 62.5 mm)
    assert np.abs(st.curvatures - link_curvatures(yaw, LINK)).max() < 0.25


def test_estimator_rejects_jumps_and_old_frames() -> None:
    est = ChainEstimator()
    xy, yaw = snake_chain_pose((0.0, 0.0), 0.0, np.zeros(4))
    for k in range(10):
        est.update(k / 120, xy, yaw, np.zeros(2))
    bad = xy.copy()
    bad[3] += [0.3, 0.0]  # a misread id on the other side of the arena
    st = est.update(10 / 120, bad, yaw, np.zeros(2))
    assert not st.body_visible[3] and np.linalg.norm(st.body_xy[3] - xy[3]) < 1e-3
    assert est.rejected == 1
    st = est.update(5 / 120, xy, yaw, np.zeros(2))
    assert any("backwards" in f for f in st.flags)


def test_image_sequence_gives_c1_observation(renderer, projector) -> None:
    """End to end: moving robot in rendered frames -> the 8 values C1 observes."""
    tracker = Tracker(projector, renderer.layout)
    goal = np.array([0.45, 0.3])
    v = np.array([0.12, 0.0])  # real-robot speed, 0.12 m/s
    angles = np.array([0.3, -0.2, 0.25, -0.1])
    for k in range(24):
        t = k / 120
        xy, yaw = snake_chain_pose(np.array([-0.05, -0.1]) + v * t, 0.0, angles)
        img = renderer.render_scene(SnakeScene(xy, yaw, goal), Degradation(noise_sigma=3.0,
                                                                          blur_sigma=0.7))
        st = tracker.process(img, t).state
    obs = tracker.c1_observation(st)
    # env conventions: heading = direction COM -> head, v_g from the COM velocity (= v here)
    w = np.asarray(tracker.estimator.config.com_weights)
    com = (w / w.sum()) @ xy
    heading = np.arctan2(*(xy[0] - com)[::-1])
    truth = np.r_[goal_relative_state(xy[0], v, heading, 0.0, goal, approach_velocity=v),
                  angles / LINK]
    # distance: 1 mm (sub-mm markers); speed: 1.5 cm/s after 0.2 s of filtering (the filter
    # starts at zero velocity and its rate variance converges within ~0.1 s); heading error:
    # 1 deg; its rate 0.1 rad/s; curvatures: 1 deg heading error / 62.5 mm = 0.3 rad/m.
    tol = np.r_[1e-3, 0.015, np.deg2rad(1.0), 0.1, np.full(4, 0.3)]
    assert st.valid
    assert (np.abs(obs - truth) < tol).all(), (obs, truth)


def test_layout_json_round_trip(tmp_path) -> None:
    lay = MarkerLayout(floor_markers=default_floor_markers(), body_offsets=((0.01, 0.0),) * 5)
    lay.to_json(tmp_path / "layout.json")
    assert MarkerLayout.from_json(tmp_path / "layout.json") == lay
    with pytest.raises(ValueError, match="unique"):
        MarkerLayout(body_ids=(1, 2, 3, 4, 10))


def test_importing_snake_does_not_import_cv2() -> None:
    code = (
        "import sys, snake, snake.hw.tracking, snake.hw.tracking.chain_state; "
        "assert 'cv2' not in sys.modules, 'cv2 imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
