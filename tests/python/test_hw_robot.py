"""SimRobot: the PyBullet sim behind the wire protocol, and the host's tactile front end.

Everything runs in-process (no sockets): the host's RobotLink talks to SimRobotNode through
UDP datagram bytes (snake.hw.robot.SimTransport).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from snake.hw import protocol as p
from snake.hw.link import RobotState
from snake.hw.robot import SimRobot, SimRobotNode, counts_from_words
from snake.hw.tactile_frontend import TactileFrontEnd, default_tactile_model
from snake.tactile import DipoleTactileSensor, Mlx90393Config


def test_counts_from_words_undo_the_chip_word_encoding():
    rng = np.random.default_rng(1)
    field_ut = rng.uniform(-5000, 5000, (50, 3))
    for res in (0, 1, 2, 3):
        cfg = Mlx90393Config(gain_sel=1, res_x=res, res_y=res, res_z=res)
        counts = counts_from_words(cfg, cfg.to_words(field_ut))
        # counts * sensitivity is the field to within half an LSB (rounding)
        err = np.abs(counts * cfg.sensitivity() - field_ut)
        assert np.all(err <= 0.5 * cfg.sensitivity() + 1e-9)


def test_default_tactile_model_reads_normal_presses():
    sensor = DipoleTactileSensor()
    model = default_tactile_model()
    rng = np.random.default_rng(2)
    for f in (0.1, 0.5, 1.0, 1.5):
        _, field_ut = sensor.measure(np.arange(50) * 0.01, np.tile([0.0, 0.0, f], (50, 1)), rng)
        # docs: 0.3 N -> 0.28, 1 N -> 1.02, 2 N -> 1.99; 10 % + 0.02 N covers the fit error
        assert abs(model.magnitude(field_ut).mean() - f) < 0.1 * f + 0.02


def test_front_end_zeroes_faulted_stale_and_unseen_sensors():
    fe = TactileFrontEnd()
    sensor = DipoleTactileSensor()
    words, _ = sensor.measure(np.zeros(12), np.tile([0.0, 0.0, 1.0], (12, 1)),
                              np.random.default_rng(3))
    st = RobotState()
    st.counts[:] = counts_from_words(sensor.config, words)
    now = 100.0
    st.sensor_stamp[:] = now
    st.sensor_stamp[3] = now - 2.0            # stale (> max_age 0.5 s)
    st.sensor_stamp[4] = np.nan               # never seen
    st.sensor_flags[5] = p.SENSOR_FLAG_FAULT  # node reports a failed chip
    f = fe.forces(st, now)
    assert np.all(f[[3, 4, 5]] == 0.0)
    ok = np.delete(f, [3, 4, 5])
    np.testing.assert_allclose(ok, 1.0, atol=0.12)  # 1 N press, model error ~ 2 %
    left, right, n = fe.contact(f)
    # all left sensors but 3, 4, 5 pressed equally hard as the right ones: N = l - r
    np.testing.assert_allclose(n, np.asarray([left[0] + left[1] - right[0] - right[1],
                                              *(left[2:] - right[2:])]), atol=1e-12)


def test_sim_robot_follows_the_head_node_rules_over_bytes():
    robot = SimRobot()
    try:
        node = robot.node
        s0 = robot.send([500, 500, 500, 500])
        assert robot.wait_reply(s0, 0.5)
        # the first command after boot only synchronises the sequence (firmware rule)
        assert node.counters["accepted"] == 0 and np.all(robot.state.applied_duty == 0)
        duty = [600, -400, 200, -900]
        s1 = robot.send(duty)
        assert robot.wait_reply(s1, 0.5)
        np.testing.assert_array_equal(robot.state.applied_duty, duty)
        assert not robot.state.safe
        assert node.counters["physics_periods"] == 1  # lockstep: one period per command
        # a replayed (non-advancing) sequence number is rejected by the node
        robot.link.transport.send([p.encode(p.ValveCommand((0, 0, 0, 0), s1))])
        assert node.counters["seq_rejects"] == 1
        # garbage into the node, garbage out of the node: counted, never raised
        node.receive(b"\x00junk")
        assert node.counters["bad_frames"] == 1
        good = p.encode(p.SensorData(3, 1, 2, 3, 5))
        corrupt = p.Frame(good.can_id, bytes([good.data[0] ^ 1]) + good.data[1:])
        node._out.append(p.udp_pack([corrupt]))
        node._out.append(b"SK\x01\x05")
        robot.poll(0.01)
        assert robot.stats.bad["bad_crc"] == 1
        assert robot.stats.bad["bad_datagram"] == 1
        # every sensor forwarded as a raw-count frame
        assert np.all(np.isfinite(robot.state.sensor_stamp))
    finally:
        robot.close()


def test_sim_node_estop_release_must_be_newer_than_the_engage():
    """The PyBullet node follows the head's ESTOP rule (firmware/head_node)."""
    node = SimRobotNode()
    try:
        def send(*msgs):
            node.receive(p.udp_pack([p.encode(m) for m in msgs]))

        send(p.ValveCommand((0, 0, 0, 0), 0), p.ValveCommand((300, 0, 0, 0), 1))
        assert node.applied[0] == 300
        send(p.Estop(1, 20))
        for seq in (20, 19, 20 - 100 & 0xFF):  # duplicate, reordered, replayed
            send(p.Estop(0, seq))
        send(p.ValveCommand((300, 0, 0, 0), 2))
        assert node.estop and node.applied[0] == 0
        assert node.counters["estop_rejects"] == 3
        send(p.Estop(0, 21), p.ValveCommand((0, 0, 0, 0), 3), p.ValveCommand((400, 0, 0, 0), 4))
        assert not node.estop and node.applied[0] == 400
    finally:
        node.close()


def test_sim_contact_goes_out_as_counts_and_comes_back_as_force():
    # a cylinder (r = 5 cm) whose surface is 4.5 mm from B3's left side: 1.5 mm inside the
    # 6 mm hemisphere fields of sensor 3 (left B3), so the sim reads about 2 N there
    body_x = -(0.07 / 2 + 0.0625 + 0.05 + 0.0625 + 0.05 / 2)  # B3 centre, head at 0, heading 0
    obstacle = np.array([[body_x, 0.025 + 0.0045 + 0.05]])
    robot = SimRobot(obstacles=obstacle)
    try:
        seq = robot.send([0, 0, 0, 0])
        assert robot.wait_reply(seq, 0.5)
        truth = robot.sim.tactile.readings.reshape(-1).copy()
        assert truth[3] > 0.2 and np.count_nonzero(truth) == 1
        forces = TactileFrontEnd().forces(robot.state)
        # chip noise (~3 uT) + fit error of the default model (< 10 %)
        np.testing.assert_allclose(forces, truth, atol=0.1 * truth.max() + 0.03)
        _, _, n = TactileFrontEnd().contact(forces)
        assert n[2] > 0.3 and np.all(np.abs(np.delete(n, 2)) < 0.15)  # left contact on B3
    finally:
        robot.close()


def test_realtime_sim_watchdog_vents_when_the_host_goes_silent():
    robot = SimRobot(mode="realtime")
    try:
        for _ in range(4):
            seq = robot.send([700, 700, -700, -700])
            robot.wait_reply(seq, 0.05)
            time.sleep(0.02)
        assert robot.node.counters["accepted"] == 3
        assert not robot.state.safe
        end = time.monotonic() + 1.0  # watchdog 100 ms + one idle report period 100 ms
        while time.monotonic() < end and not robot.state.head_flags & p.STATUS_WDT_TRIPPED:
            robot.poll(0.01)
        assert robot.state.head_flags & p.STATUS_WDT_TRIPPED
        assert robot.state.safe and np.all(robot.node.applied == 0)
        assert robot.node.counters["physics_periods"] > 0  # physics follows the wall clock
    finally:
        robot.close()


def test_unknown_sim_mode_is_rejected():
    with pytest.raises(ValueError, match="mode"):
        SimRobot(mode="warp")


def test_sim_node_clips_and_flags_saturated_sensors_like_the_nodes():
    from types import SimpleNamespace


    node = SimRobotNode(max_force=8.0)
    # left sensors pressed at 2 N (in range), right ones at 6 N (Bz beyond 53.2 mT)
    readings = np.array([[2.0] * 6, [6.0] * 6])
    node.sim = SimpleNamespace(tactile=SimpleNamespace(readings=readings))
    counts, flags = node.sensor_counts()
    cfg = node.sensor.config
    limit = int(cfg.word_range()[2] / cfg.sensitivity()[2] + 0.5)
    assert limit == 22000
    np.testing.assert_array_equal(flags[:6], 0)
    np.testing.assert_array_equal(flags[6:], p.SENSOR_FLAG_SATURATED)
    np.testing.assert_array_equal(counts[6:, 2], limit)  # clipped, never wrapped
    assert np.all(counts[:6, 2] < limit)


def test_head_node_timing_constants_match_their_python_twins():
    """SimRobotNode times the watchdog and idle reports with the firmware's constants."""
    import re
    from pathlib import Path

    from snake.actuation import DUTY_MAX
    from snake.hw import robot

    header = (Path(__file__).resolve().parents[2] / "firmware" / "head_node"
              / "head_node.h").read_text()
    defines = dict(re.findall(r"^#define (SNK_\w+) (\d+)\b", header, re.M))
    assert int(defines["SNK_WATCHDOG_MS"]) == round(robot.WATCHDOG_S * 1000)
    assert int(defines["SNK_IDLE_REPORT_MS"]) == round(robot.IDLE_REPORT_S * 1000)
    # the actuation's duty scale is the wire protocol's VALVE_CMD range
    assert DUTY_MAX == p.DUTY_MAX
