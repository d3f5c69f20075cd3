"""RobotLink end to end against the host build of the firmware (UDP and python-can).

The firmware simulator is the C head/body-node logic of firmware/ (built by
CMake; tools/test.sh's ctest build is reused when present). Its simulated
sensor field is deterministic (firmware/sim/sim_robot.h):
x = 100 - 10 i, y = -7 i, z = 1500 + 40 i + duty(link of the body) / 4.
Only loopback UDP and python-can's in-process ``virtual`` interface are used;
every loop is bounded in count and time.
"""

from __future__ import annotations

import socket
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from snake.hw import fwsim, secoc
from snake.hw import protocol as p
from snake.hw.link import CanTransport, RobotLink, SensorConfigError, UdpTransport, open_link


def expected_counts(applied: np.ndarray) -> np.ndarray:
    """The simulator's field model for the given applied per-link duty."""
    out = np.zeros((p.NUM_SENSORS, 3), int)
    for i in range(p.NUM_SENSORS):
        pos = i % p.SENSORS_PER_SIDE
        body = 1 if pos < 2 else pos
        link = 0 if body <= 2 else body - 2
        out[i] = (100 - 10 * i, -7 * i, 1500 + 40 * i + int(applied[link] / 4))  # C truncation
    return out


def pattern(step: int) -> np.ndarray:
    return np.array([600, -400, 200, -900]) if step >= 5 else np.array([300, 300, -300, -300])


def wait_for(link: RobotLink, cond, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        link.poll(0.005)
        if cond():
            return True
    return cond()


def test_udp_end_to_end_commands_sensors_and_watchdog(fw_build: Path, tmp_path: Path):
    key = secoc.new_key()
    secoc.write_key(tmp_path / "link.key", key)
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=tmp_path / "link.key") as sim:
        link = open_link(sim.url, rate_hz=30.0, key=key)  # authenticated, as on the robot
        steps = 30
        stats = link.run(lambda _state, _t: pattern(link.stats.commands_sent), steps)
        assert stats.commands_sent == steps
        # Loopback answers within a few ms; allow 2 of 30 echoes to miss their
        # 30 ms window when the 2 shared CI cores are busy.
        assert stats.replies >= steps - 2
        assert stats.bad_total == 0
        np.testing.assert_array_equal(link.state.applied_duty, pattern(steps))
        assert not link.state.safe
        # every sensor forwarded, with the field the firmware read over I2C
        assert np.all(np.isfinite(link.state.sensor_stamp))
        np.testing.assert_array_equal(link.state.counts, expected_counts(pattern(steps)))
        assert not np.any(link.state.sensor_flags & p.SENSOR_FLAG_FAULT)
        lat = stats.latency_percentiles()
        assert 0 < lat[50] <= lat[99]
        # host goes silent: the head's watchdog must vent everything (100 ms; the
        # head reports every 100 ms when idle, so 1 s is ample)
        assert wait_for(link, lambda: link.state.head_flags & p.STATUS_WDT_TRIPPED, 1.0)
        assert link.state.safe
        np.testing.assert_array_equal(link.state.applied_duty, 0)
        link.close()
        log = sim.stop()
    assert "wdt_trips 1" in log


def test_udp_bad_frames_are_counted_never_raised():
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.settimeout(1.0)
    link = RobotLink(UdpTransport("127.0.0.1", robot.getsockname()[1]))
    try:
        link.send_command([100, 0, 0, 0])
        _, host_addr = robot.recvfrom(4096)
        good = p.encode(p.SensorData(3, 1, 2, 3, 5))
        corrupt = p.Frame(good.can_id, bytes([good.data[0] ^ 4]) + good.data[1:])
        robot.sendto(b"\x00junk", host_addr)                           # bad header
        robot.sendto(p.udp_pack([good])[:-1], host_addr)               # truncated record
        robot.sendto(p.udp_pack([corrupt, good]), host_addr)           # one bad CRC, one good
        robot.sendto(p.udp_pack([p.Frame(0x7FF, b"\x01")]), host_addr)  # unknown id
        assert wait_for(link, lambda: link.stats.frames_received >= 1 and link.stats.bad_total >= 4,
                        1.0)
        assert link.stats.bad["bad_datagram"] == 2
        assert link.stats.bad["bad_crc"] == 1
        assert link.stats.bad["unknown_id"] == 1
        np.testing.assert_array_equal(link.state.counts[3], [1, 2, 3])
    finally:
        link.close()
        robot.close()


@pytest.fixture
def can_pair():
    can = pytest.importorskip("can")
    channel = f"snake-{uuid.uuid4().hex[:8]}"
    host = can.Bus(interface="virtual", channel=channel)
    robot = can.Bus(interface="virtual", channel=channel)
    yield host, robot
    robot.shutdown()
    host.shutdown()


def test_can_virtual_end_to_end_every_sample_seen(fw_build: Path, can_pair):
    host_bus, robot_bus = can_pair
    with fwsim.CanFirmwareSim(robot_bus, fw_build, max_seconds=20) as sim:
        link = RobotLink(CanTransport(host_bus, own_bus=False), rate_hz=30.0)
        steps = 30
        stats = link.run(lambda _s, _t: pattern(link.stats.commands_sent), steps)
        assert stats.replies >= steps - 2  # as above: scheduler slack on shared cores
        assert stats.bad_total == 0
        assert stats.sensor_seq_gaps == 0  # the virtual bus is lossless: no sample lost
        counters = sim.counters()
        assert counters["accepted"] >= steps - 2
        assert counters["wdt_trips"] == 0
        pwm = sim.pwm()
        cmd = pattern(steps)
        assert pwm == [v for d in cmd for v in (max(d, 0), max(-d, 0))]  # 2i left, 2i+1 right
        np.testing.assert_array_equal(link.state.counts, expected_counts(cmd))
        # clean shutdown vents by command, not by the watchdog
        link.close()
        end = time.monotonic() + 1.0
        while any(sim.pwm()) and time.monotonic() < end:
            time.sleep(0.005)
        assert sim.pwm() == [0] * 8
        assert sim.counters()["wdt_trips"] == 0


def test_can_virtual_watchdog_and_bus_off(fw_build: Path, can_pair):
    host_bus, robot_bus = can_pair
    with fwsim.CanFirmwareSim(robot_bus, fw_build, max_seconds=20) as sim:
        link = RobotLink(CanTransport(host_bus, own_bus=False), rate_hz=30.0)
        link.run(lambda _s, _t: [500, 500, 500, 500], 6)
        assert sim.pwm()[0] == 500
        # host stops: trip within watchdog (100 ms) + one idle report (100 ms)
        assert wait_for(link, lambda: link.state.head_flags & p.STATUS_WDT_TRIPPED, 1.0)
        assert sim.pwm() == [0] * 8
        assert sim.counters()["wdt_trips"] == 1
        # resume, then the bus goes off: safe at once, flagged
        link.run(lambda _s, _t: [500, 0, 0, 0], 4)
        assert sim.pwm()[0] == 500
        sim.set_bus_off(True)
        end = time.monotonic() + 1.0
        while sim.pwm()[0] and time.monotonic() < end:
            time.sleep(0.005)
        assert sim.pwm() == [0] * 8
        sim.set_bus_off(False)
        assert wait_for(link, lambda: link.state.head_flags & p.STATUS_BUS_OFF, 1.0)
        assert sim.counters()["bus_off_events"] >= 1
        link.close()


def test_sensor_configuration_is_sent_and_confirmed_by_every_node(fw_build: Path):
    from snake._core import Mlx90393Config

    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20) as sim:
        link = open_link(sim.url, rate_hz=30.0, insecure=True)
        robot_cfg = Mlx90393Config()
        link.apply_sensor_config(robot_cfg)  # the boot configuration: confirmed
        for b in range(2, p.NUM_BODIES + 1):
            assert link.state.body_status[b].last_cmd_seq == p.sensor_config_fingerprint(
                p.SensorConfig(p.CONFIG_TARGET_ALL, 3, 0xC, 2, 2, 2, 2, 0, 2, 0, 0))
        # another legal configuration is applied by the nodes and confirmed too
        link.apply_sensor_config(Mlx90393Config(gain_sel=2))
        # one too slow for the nodes' 20 ms period (3 x 66.6 ms) is rejected: error
        with pytest.raises(SensorConfigError, match="rejected"):
            link.apply_sensor_config(Mlx90393Config(osr=3, dig_filt=7), timeout=1.5)
        link.close()
        sim.stop()


class _StatusTransport:
    """Answers every recv with one STATUS per body, byte 1 from ``fingerprints``."""

    def __init__(self, fingerprints):
        self.fingerprints = list(fingerprints)  # one list per poll round, bodies 2..5
        self.sent = []
        self.bad = {}
        self.seq = 0

    def send(self, frames):
        self.sent += list(frames)

    def recv(self, timeout):
        fp = self.fingerprints[min(self.seq, len(self.fingerprints) - 1)]
        self.seq += 1
        out = [p.encode(p.Status(1, 0, 7, 0, 0, self.seq & 0xFF))]
        out += [p.encode(p.Status(b, 0, fp, 0, 0, self.seq & 0xFF)) for b in range(2, 6)]
        return out

    def close(self):
        pass


def test_apply_sensor_config_checks_every_nodes_fingerprint():
    from snake._core import Mlx90393Config

    cfg = Mlx90393Config()
    want = p.sensor_config_fingerprint(
        p.SensorConfig(p.CONFIG_TARGET_ALL, 3, 0xC, 2, 2, 2, 2, 0, 2, 0, 0))
    # an in-flight STATUS with the old configuration first, then the new one: confirmed
    t = _StatusTransport([want ^ 1, want])
    RobotLink(t).apply_sensor_config(cfg, timeout=1.0)
    assert isinstance(p.decode_frame(t.sent[0]), p.SensorConfig)
    # a node that keeps running another configuration: error naming it
    with pytest.raises(SensorConfigError, match=f"runs configuration 0x{want ^ 1:02x}"):
        RobotLink(_StatusTransport([want ^ 1])).apply_sensor_config(cfg, timeout=0.2)
