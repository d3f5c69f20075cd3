"""Link supervision of the host loop with real faults on loopback.

The firmware simulator process is frozen (SIGSTOP) and thawed (SIGCONT) to cut the
link both ways, as a robot out of Wi-Fi range would; a bound socket that never
answers stands for a robot that is not there.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from pathlib import Path

import pytest

from snake import cli
from snake.hw import fwsim, secoc
from snake.hw import protocol as p
from snake.hw.link import RobotState
from snake.hw.loop import CpgDriver, HostLoop
from snake.hw.policies import make_policy
from snake.hw.robot import LinkRobot
from snake.hw.supervisor import LinkSupervisor


def _freeze(proc, at_s: float, for_s: float | None) -> threading.Thread:
    def run() -> None:
        time.sleep(at_s)
        os.kill(proc.pid, signal.SIGSTOP)
        if for_s is not None:
            time.sleep(for_s)
            os.kill(proc.pid, signal.SIGCONT)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


@pytest.fixture
def keyed_sim(fw_build: Path, tmp_path: Path):
    key = secoc.new_key()
    secoc.write_key(tmp_path / "k", key)
    sim = fwsim.UdpFirmwareSim(fw_build, max_seconds=30, key_file=tmp_path / "k")
    yield sim, key
    if sim.proc.poll() is None:
        os.kill(sim.proc.pid, signal.SIGCONT)
    sim.stop()


def _loop(url: str, key: bytes, **sup) -> HostLoop:
    robot = LinkRobot(url, 30.0, key=key)
    return HostLoop(robot, make_policy("open_loop"), CpgDriver(), supervisor=LinkSupervisor(**sup))


def test_a_loss_vents_then_the_loop_resumes_when_the_link_is_back(keyed_sim):
    sim, key = keyed_sim
    loop = _loop(sim.url, key)
    t = _freeze(sim.proc, 1.0, 0.6)
    stats = loop.run(3.0)
    t.join()
    loop.robot.close()
    assert stats.stopped == ""
    link = stats.link
    assert link["loss_periods"] == 1
    # frozen 0.6 s; the loss is declared after the 0.2 s timeout and ends on the first
    # fresh reply: 0.4 s of loss, +-0.15 s for scheduling on 2 shared cores
    assert 0.25 <= link["lost_s"] <= 0.75
    assert stats.safe_steps >= 0.25 * 30
    # (the frozen simulator finds the queued commands on thawing, so its watchdog need
    # not trip: trips and vented time are checked in test_stale_sensors_alone_stop_driving)
    assert stats.steps == 90
    assert stats.duty_rms > 100  # and it drove again after the loss


def test_a_loss_longer_than_allowed_stops_the_run(keyed_sim):
    sim, key = keyed_sim
    loop = _loop(sim.url, key, max_loss_s=0.5)
    _freeze(sim.proc, 0.5, None)
    t0 = time.monotonic()
    stats = loop.run(5.0)
    loop.robot.close()
    assert "link lost for" in stats.stopped
    # stopped 0.2 s (timeout) + 0.5 s (allowed) after the freeze, not after 5 s
    assert time.monotonic() - t0 < 3.0
    assert stats.steps < 60


def test_snake_run_exits_non_zero_when_the_robot_never_answers(caplog):
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))  # takes the datagrams, answers nothing
    t0 = time.monotonic()
    rc = cli.main(["run", "--robot", f"udp://127.0.0.1:{silent.getsockname()[1]}", "--insecure",
                   "--duration", "10", "--method", "open_loop"])
    assert rc == 3
    assert time.monotonic() - t0 < 5.0  # gave up after the 2 s sensor-configuration wait
    assert "the robot never answered" in caplog.text
    # the loop itself gives up after its 1 s first-reply limit
    robot = LinkRobot(f"udp://127.0.0.1:{silent.getsockname()[1]}", 30.0, insecure=True)
    t0 = time.monotonic()
    stats = HostLoop(robot, make_policy("open_loop"), CpgDriver()).run(10.0)
    robot.close()
    silent.close()
    assert stats.link["never_answered"] is True and stats.replies == 0
    assert "never answered within 1 s" in stats.stopped
    assert time.monotonic() - t0 < 3.0
    assert stats.shutdown["safe"] is False  # and it says so


def test_stale_sensors_alone_stop_driving():
    """Echoes and STATUS fresh but the sensor frames 0.3 s old: the reflex would be blind."""
    sup = LinkSupervisor(timeout_s=0.2)
    st = RobotState()
    now = 100.0
    st.echo_stamp = st.status_stamp = now
    st.sensor_stamp[:] = now
    assert sup.check(st, now)
    st.sensor_stamp[:] = now - 0.3
    st.sensor_stamp[3] = now
    assert sup.problems(st, now + 0.0) == ["sensors [0, 1, 2, 4, 5, 6, 7, 8, 9, 10, 11]"]
    assert not sup.check(st, now + 0.0)
    assert sup.stats.loss_periods == 1
    st.sensor_stamp[:] = now + 0.1
    st.echo_stamp = st.status_stamp = now + 0.1
    assert sup.check(st, now + 0.1)
    assert sup.stats.stale_sensor_s == pytest.approx(0.0)  # counted per elapsed period
    # the head's STATUS: SAFE flag time and watchdog trips from its counter
    st.body_status[1] = p.Status(1, p.STATUS_SAFE, 0, 0, 7, 0)
    st.head_flags = p.STATUS_SAFE
    sup.check(st, now + 0.15)
    st.body_status[1] = p.Status(1, p.STATUS_SAFE, 0, 0, 9, 1)
    sup.check(st, now + 0.2)
    assert sup.stats.watchdog_trips == 2
    assert sup.stats.vented_s == pytest.approx(0.1)


def test_a_rate_below_the_heads_watchdog_is_refused(caplog):
    assert cli.main(["run", "--robot", "sim", "--rate", "8", "--duration", "1"]) == 1
    assert "too slow" in caplog.text and "100 ms" in caplog.text
