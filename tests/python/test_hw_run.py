"""``snake run`` end to end: PyBullet sim, firmware simulator over UDP, camera playback.

Loops are bounded by ``--duration``; the only network traffic is loopback UDP to the
``snk_fw_sim`` process (which exits by itself after ``max_seconds``).
"""

from __future__ import annotations

import dataclasses
import json
import uuid
from pathlib import Path

import numpy as np
import pytest

import snake
from snake import cli
from snake.hw import fwsim


def run_cli(tmp_path: Path, *args: str) -> dict:
    out = tmp_path / "stats.json"
    assert cli.main(["run", *args, "--json", str(out)]) == 0
    return json.loads(out.read_text())


def check_link_stats(st: dict, steps: int) -> None:
    assert st["steps"] == steps
    # the loop keeps absolute 30 Hz deadlines, so it cannot finish early (not a speed test)
    assert st["elapsed_s"] >= (steps - 1) / 30.0
    # as test_hw_link: allow 2 echoes to miss their window on 2 busy shared cores
    assert st["replies"] >= steps - 2 and st["drops"] <= 2
    assert st["bad_frames"] == 0
    assert 0 < st["latency_p50_ms"] <= st["latency_p99_ms"] < 1e3 / 30


def test_run_sim_moves_the_robot_and_vents_at_shutdown(tmp_path: Path, capsys):
    st = run_cli(tmp_path, "--robot", "sim", "--duration", "3", "--method", "open_loop")
    check_link_stats(st, 90)
    assert "latency p50" in capsys.readouterr().out
    sim = st["sim"]
    # Without actuation the COM does not move at all (wheels hold it; no external force).
    # The straight gait (K_f = 1) needs ~1 s to build up and then crawls at ~0.08 m/s
    # (docs/sim.md): measured 0.19 m in 4 s through this path. 5 cm in 3 s is well below
    # that and far above anything a wiggle in place produces.
    forward = sim["com_end"][0] - sim["com_start"][0]
    assert forward > 0.05
    assert abs(sim["com_end"][1] - sim["com_start"][1]) < 0.5 * forward  # straight gait
    assert sim["sim_time_s"] == pytest.approx(sim["accepted"] / 30.0)  # lockstep physics
    # shutdown: all-vent command accepted, then the head's watchdog latched the safe state
    assert sim["last_command"] == [0, 0, 0, 0]
    assert st["shutdown"] == {"safe": True, "watchdog": True, "vented": True}
    assert st["duty_rms"] > 300  # the CPG really drove the valves (saturating gait ~ 900)


def test_run_sim_heading_controller_steers_towards_the_goal(tmp_path: Path):
    left = run_cli(tmp_path, "--robot", "sim", "--duration", "1", "--goal", "1.0", "0.8")
    right = run_cli(tmp_path, "--robot", "sim", "--duration", "1", "--goal", "1.0", "-0.8")
    assert left["obs_steps"] == {"sim": 30} == right["obs_steps"]
    # goal on the left (theta_g ~ +0.7 rad) -> negative bias, and the mirror image; the bias
    # starts clipped at -1 and falls as the robot turns towards the goal (measured mean over
    # the 1 s: -0.48 / +0.30; the start of the gait turns the robot left, towards the left
    # goal and away from the right one)
    assert left["mean_alpha"] < -0.2 and right["mean_alpha"] > 0.2


def test_run_udp_against_the_firmware_simulator(tmp_path: Path, fw_build: Path):
    key = tmp_path / "link.key"
    assert cli.main(["keygen", "-o", str(key)]) == 0
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=key) as sim:
        st = run_cli(tmp_path, "--robot", sim.url, "--key", str(key), "--duration", "2",
                     "--method", "open_loop")
        log = sim.stop()
    check_link_stats(st, 60)
    assert st["shutdown"] == {"safe": True, "watchdog": True, "vented": True}
    assert st["sim"] is None and st["camera"] is None
    # the firmware accepted every command but the sync one and tripped its watchdog once,
    # after the host's final all-vent commands
    assert "wdt_trips 1" in log
    assert "bad_frames 0" in log
    assert st["stopped"] == "" and st["safe_steps"] == 0
    assert st["link"]["loss_periods"] == 0 and st["link"]["watchdog_trips"] == 0


def test_run_can_virtual_against_the_firmware_simulator(tmp_path: Path, fw_build: Path):
    can = pytest.importorskip("can")
    channel = f"snake-run-{uuid.uuid4().hex[:8]}"
    robot_bus = can.Bus(interface="virtual", channel=channel)  # the head node's side
    try:
        with fwsim.CanFirmwareSim(robot_bus, fw_build, max_seconds=20) as sim:
            st = run_cli(
                tmp_path, "--robot", f"can://virtual/{channel}", "--duration", "2",
                "--method", "open_loop",
            )
            counters, pwm = sim.counters(), sim.pwm()
    finally:
        robot_bus.shutdown()
    check_link_stats(st, 60)
    assert st["shutdown"]["safe"] is True
    # every command but the sequence-sync one was accepted by the firmware logic, and the
    # host's final all-vent command left every PWM channel at zero
    assert counters["accepted"] >= 60 - 3
    assert pwm == [0] * 8
    assert st["duty_rms"] > 300  # the CPG drove the valves over CAN as over UDP


def test_run_with_camera_playback_uses_the_tracker_observation(tmp_path: Path):
    cv2 = pytest.importorskip("cv2")
    from support.tracking_scenes import (
        Degradation,
        PinholeCamera,
        SceneRenderer,
        SnakeScene,
        snake_chain_pose,
    )

    from snake.hw.tracking import (
        CameraCalibration,
        MarkerDetector,
        MarkerLayout,
        default_floor_markers,
        estimate_floor_pose,
    )

    layout = MarkerLayout(floor_markers=default_floor_markers(0.6, 0.42, 0.08))
    renderer = SceneRenderer(PinholeCamera.overhead(), layout, seed=5)
    cam = renderer.camera
    calib = CameraCalibration(cam.camera_matrix, cam.dist_coeffs, cam.image_size)
    goal = np.array([0.45, -0.35])  # ahead and to the RIGHT of the robot: theta_g < 0
    fps, n_frames = 120.0, 120
    video = tmp_path / "camera.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), fps, cam.image_size,
                             isColor=False)
    assert writer.isOpened()
    for k in range(n_frames):
        t = k / fps
        xy, yaw = snake_chain_pose((0.2 + 0.08 * t, 0.0), 0.0,
                                   0.3 * np.sin(2 * np.pi * t / 1.8 + np.arange(4)))
        img = renderer.render_scene(SnakeScene(xy, yaw, goal), Degradation(noise_sigma=2.0))
        if k == 0:
            det = MarkerDetector(layout.dictionary).detect(img)
            estimate_floor_pose(det.corners, det.ids, layout, calib).to_json(
                tmp_path / "floor_pose.json")
        writer.write(img)
    writer.release()
    calib.to_json(tmp_path / "camera.json")
    layout.to_json(tmp_path / "layout.json")

    # the sim's own ground-truth goal would be on the LEFT (default 1.5, 0.5): only the
    # camera observation can make the controller steer right
    st = run_cli(tmp_path, "--robot", "sim", "--duration", "1.5", "--camera", str(video),
                 "--calib", str(tmp_path / "camera.json"),
                 "--floor-pose", str(tmp_path / "floor_pose.json"),
                 "--layout", str(tmp_path / "layout.json"))
    camera = st["camera"]
    # all frames are processed unless the tracker fell behind real time (busy shared cores)
    assert 1 <= camera["frames"] <= n_frames and camera["errors"] == 0
    assert camera["ended"] or camera["frames"] < n_frames
    # every marker is in view in every frame: every frame gives a valid state
    assert camera["valid_frames"] >= camera["frames"] - 2
    # 1 s of video in a 1.5 s run: ~30 steps see a valid observation (the others: before
    # the first frame, or once it is > 0.5 s old); 10 leaves room for a slow tracker
    n_cam = st["obs_steps"].get("camera", 0)
    assert n_cam >= 10
    assert n_cam + st["obs_steps"].get("none", 0) == st["steps"]
    # theta_g = atan2(-0.35, 0.17..0.25) ~ -1 rad -> alpha = clip(2 * 1, -1, 1) = +1 on every
    # camera step; without an observation the heading controller sends alpha = 0
    assert st["mean_alpha"] == pytest.approx(n_cam / st["steps"], abs=1e-9)
    assert st["shutdown"]["safe"]


def test_run_with_a_trained_snake_control_policy(tmp_path: Path):
    control = pytest.importorskip("snake.control.controllers")
    try:
        control.load_controller("af-local")
    except FileNotFoundError as err:
        pytest.skip(f"shipped policy missing: {err}")
    # `snake run` defaults to the policy's rate (the shipped C1's: 30 Hz)
    st = run_cli(tmp_path, "--robot", "sim", "--duration", "1", "--method", "af-local")
    assert st["steps"] == 30 and st["obs_steps"] == {"sim": 30}
    assert st["duty_rms"] > 100  # the learned tonic inputs drove the CPG and the valves
    assert st["shutdown"]["safe"] and st["sim"]["last_command"] == [0, 0, 0, 0]


def test_run_refuses_a_policy_at_another_control_period(tmp_path: Path, caplog):
    control = pytest.importorskip("snake.control.controllers")
    try:
        control.load_controller("c1")
    except FileNotFoundError as err:
        pytest.skip(f"shipped policy missing: {err}")
    # the shipped C1 runs at 30 Hz; 50 Hz is refused unless allowed
    assert cli.main(["run", "--robot", "sim", "--duration", "0.2", "--rate", "50",
                     "--method", "c1"]) == 1
    assert "trained at a control period of 0.0333 s" in caplog.text
    st = run_cli(tmp_path, "--robot", "sim", "--duration", "0.2", "--rate", "50",
                 "--method", "c1", "--allow-rate-mismatch")
    assert st["steps"] == 10


@pytest.mark.parametrize("method", ["af-learning", "mpf-learning"])
def test_run_with_a_learned_regulator(tmp_path: Path, method: str):
    control = pytest.importorskip("snake.control.controllers")
    try:
        control.load_controller(method)
    except FileNotFoundError as err:
        pytest.skip(f"shipped policy missing: {err}")
    # The sim behind `snake run` has no cans, so this checks the wiring end to end: the
    # frozen C1 drives the valves from the sim's ground-truth observation, and R2's p stays
    # off because only sensor noise reaches the trigger (the trigger itself is tested below).
    # 3 s: from rest the shipped C1 needs ~2 s to get its wave going
    st = run_cli(tmp_path, "--robot", "sim", "--duration", "3", "--method", method)
    assert st["steps"] == 90 and st["obs_steps"] == {"sim": 90}  # 30 Hz, its training rate
    assert st["duty_rms"] > 100
    assert st["max_force_n"] < 0.05  # chip noise through the default model: ~0.004 N
    assert st["regulator_steps"] == 0
    assert st["sim"]["displacement_m"] > 0.05  # C1 crawls
    assert st["shutdown"]["safe"] and st["sim"]["last_command"] == [0, 0, 0, 0]


def test_regulator_feedback_follows_the_trigger():
    from snake.control.settings import ControllerSettings
    from snake.hw.policies import LearnedRegulatorPolicy, Observation

    class FakeRegulator:  # stands in for the policy files: fixed R2 action and C1 output
        def __init__(self):
            self.seen = []
            # the paper's mapping and five K_f options, as the R2 policies shipped until
            # 2026-12-25 record them
            self.settings = ControllerSettings(control_dt=0.02, trigger="global",
                                               regulator_action="paper", regulator_scale=6.0,
                                               kf_options=(0.25, 0.35, 0.5, 0.6, 0.75))

        def reset(self, seed=None):
            pass

        def act(self, obs):
            self.seen.append(np.asarray(obs))
            return np.array([1.0, -1.0, 0.0, 0.5])

        def tonic(self, c1_obs):
            return np.full(4, 0.2), 3, 0.25

    ctrl = FakeRegulator()
    policy = LearnedRegulatorPolicy(ctrl)  # K_f options 0.25 ... 0.75, eps 0.05, scale 6
    obs = Observation(np.arange(8.0), np.array([0.3, 0, 0, 0, 0]), "sim")
    alpha, kf = policy(obs)
    np.testing.assert_array_equal(alpha, 0.2)
    assert kf == 0.6  # option 3 of the training options
    assert ctrl.seen[0].shape == (19,)  # the maze's R2 observation
    np.testing.assert_array_equal(ctrl.seen[0][8:13], [0, 0, 0, 0, 0.5])  # first step: defaults
    policy(obs)
    np.testing.assert_array_equal(ctrl.seen[1][8:14], [0.2, 0.2, 0.2, 0.2, 0.6, 0.25])
    quiet = policy.feedback(np.zeros(12))
    assert not np.any(quiet[0]) and not np.any(quiet[1])
    p_e, p_f = policy.feedback(np.r_[0.3, np.zeros(11)])  # ||sigma|| = 0.3 > eps
    expected_e, expected_f = snake.decode_regulator_action(6.0 * np.array([1.0, -1.0, 0.0, 0.5]))
    np.testing.assert_allclose(p_e, expected_e)
    np.testing.assert_allclose(p_f, expected_f)
    # per-link trigger (as the env's regulator_trigger="link"): B1's sensor reaches L1 only
    policy.settings = dataclasses.replace(policy.settings, trigger="link")
    p_e, p_f = policy.feedback(np.r_[0.3, np.zeros(11)])
    np.testing.assert_allclose(p_e, [expected_e[0], 0, 0, 0])
    np.testing.assert_allclose(p_f, [expected_f[0], 0, 0, 0])


def test_cpg_driver_applies_the_feedback_gain():
    """The host's CPG gets feedback_gain * local_reflex(N), as EnvConfig.feedback_gain."""
    from snake.actuation import ActuationConfig
    from snake.hw.loop import CpgDriver

    contact = np.array([0.8, -0.6, 0.0, 0.4, 0.0])
    gain = 0.1
    driver = CpgDriver(ActuationConfig(alpha_scale=0.5, feedback_gain=gain), reflex="local")
    ref = snake.MatsuokaNetwork(n_links=4, params=snake.MatsuokaParams(c=0.5), feedback="af",
                                coupling=np.asarray(snake.default_coupling(4)).T)
    p_e, p_f = (np.asarray(v) for v in snake.local_reflex(contact))
    for _ in range(60):
        driver.step(1 / 30, np.full(4, 0.4), 0.35, contact)
        u_e = 2.0 / (1.0 + np.exp(-0.5 * 0.4))
        z = ref.step(1 / 30, np.full(4, u_e), np.full(4, 2.0 - u_e), gain * p_e, gain * p_f, 0.35)
        np.testing.assert_allclose(driver.z, z, atol=1e-12)
    with pytest.raises(ValueError, match="feedback_gain"):
        ActuationConfig(feedback_gain=float("nan"))
    with pytest.raises(ValueError, match="reflex"):
        CpgDriver(reflex="both")


def test_bad_robot_url_and_camera_options_fail_cleanly(caplog, capsys):
    # a bad --robot is a usage error (exit 2) before anything opens, naming the choices
    with pytest.raises(SystemExit) as err:
        cli.main(["run", "--robot", "tcp://127.0.0.1:1", "--duration", "0.1"])
    assert err.value.code == 2
    assert "unknown robot 'tcp://127.0.0.1:1': choose sim" in capsys.readouterr().err
    assert cli.main(["run", "--robot", "sim", "--camera", "x.avi", "--duration", "0.1"]) == 1
    assert "--camera needs --calib" in caplog.text


def test_learned_regulator_uses_the_training_trigger():
    """The host's R2 gates p with the trigger the shipped R2 was trained with."""
    pytest.importorskip("snake.control.controllers")
    from snake.control.registry import policy_metadata
    from snake.hw.policies import make_policy

    try:
        policy = make_policy("af-learning")
    except (FileNotFoundError, ValueError) as err:
        pytest.skip(f"shipped policy missing: {err}")
    recorded = policy_metadata("r2_af")["settings"]
    assert policy.trigger == recorded["trigger"] == "link"
    assert policy.settings.kf_options == tuple(recorded["kf_options"])
    assert policy.prev_kf == 0.6  # the env's start: the middle option of 0.5, 0.6, 0.75
