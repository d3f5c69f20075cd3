"""The robot link against held-back, delayed, duplicated, reordered and replayed traffic,
robot restarts and second host sessions (issue 42), on loopback.

A :class:`Proxy` sits between the host and the firmware simulator (the C firmware behind
the same runtime/udp_link.c as the ESP32): it forwards, holds and releases, delays,
duplicates, reorders and drops datagrams, and (with the link key, like a test oracle,
not an attacker) reads what the robot reports. Every socket is on 127.0.0.1; every loop
is bounded in count and time.
"""

from __future__ import annotations

import heapq
import re
import select
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from snake.hw import fwsim, secoc
from snake.hw import protocol as p
from snake.hw.link import LinkError, RobotLink, UdpTransport
from snake.hw.loop import CpgDriver, HostLoop
from snake.hw.policies import make_policy
from snake.hw.robot import LinkRobot

LOCAL = "127.0.0.1"


def _counter(log: str, name: str) -> int:
    """A counter from snk_fw_sim's final stderr line."""
    return int(re.search(rf"\b{name} (-?\d+)", log).group(1))


class Proxy:
    """A loopback man in the middle between a host and the robot at ``robot_port``.

    Host -> robot ("up") datagrams can be held (and released later), delayed,
    duplicated, reordered (each pair swapped) or dropped by a predicate; robot -> host
    ("down") ones delayed or dropped. Every down datagram is kept in ``down``.
    """

    def __init__(self, robot_port: int, max_seconds: float = 20.0) -> None:
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind((LOCAL, 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind((LOCAL, 0))
        self.robot = (LOCAL, robot_port)
        self.port = self.front.getsockname()[1]
        self.host: tuple[str, int] | None = None
        self.hold = False
        self.held: list[bytes] = []
        self.delay_up = self.delay_down = 0.0
        self.duplicate = self.reorder = False
        self.drop_up: Callable[[bytes], bool] | None = None
        self.drop_down: Callable[[bytes], bool] | None = None
        self.up: list[bytes] = []    # every host datagram seen
        self.down: list[bytes] = []  # every robot datagram seen
        self._swap: bytes | None = None
        self._queue: list[tuple[float, int, socket.socket, tuple[str, int], bytes]] = []
        self._n = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._deadline = time.monotonic() + max_seconds
        self._thread = threading.Thread(target=self._run, name="udp-proxy", daemon=True)
        self._thread.start()

    def _later(self, delay: float, sock: socket.socket, to, buf: bytes) -> None:
        self._n += 1
        heapq.heappush(self._queue, (time.monotonic() + delay, self._n, sock, to, buf))

    def _up(self, buf: bytes) -> None:
        self.up.append(buf)
        if self.drop_up is not None and self.drop_up(buf):
            return
        if self.hold:
            self.held.append(buf)
            return
        if self.reorder:
            if self._swap is None:
                self._swap = buf
                return
            buf, first = self._swap, buf
            self._swap = None
            self._later(self.delay_up, self.back, self.robot, first)
        self._later(self.delay_up, self.back, self.robot, buf)
        if self.duplicate:
            self._later(self.delay_up, self.back, self.robot, buf)

    def _run(self) -> None:
        while not self._stop.is_set() and time.monotonic() < self._deadline:
            ready, _, _ = select.select([self.front, self.back], [], [], 0.001)
            with self._lock:
                for s in ready:
                    buf, addr = s.recvfrom(4096)
                    if s is self.front:
                        self.host = addr
                        self._up(buf)
                    else:
                        self.down.append(buf)
                        if self.host and not (self.drop_down and self.drop_down(buf)):
                            self._later(self.delay_down, self.front, self.host, buf)
                now = time.monotonic()
                while self._queue and self._queue[0][0] <= now:
                    _, _, sock, to, buf = heapq.heappop(self._queue)
                    sock.sendto(buf, to)

    def release(self) -> int:
        """Stop holding; send every held datagram, in order. Returns how many."""
        with self._lock:
            self.hold = False
            held, self.held = self.held, []
            for buf in held:
                self._later(0.0, self.back, self.robot, buf)
        return len(held)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.front.close()
        self.back.close()


def robot_reports(key: bytes, dgrams: list[bytes]) -> list[tuple[secoc.Header, list]]:
    """(header, decoded messages) of the authentic robot datagrams."""
    out = []
    for d in dgrams:
        try:
            frames, h = secoc.unpack(key, secoc.SENDER_ROBOT, d)
        except p.FrameError:
            continue
        out.append((h, [p.decode_frame(f) for f in frames]))
    return out


def applied_duties(key: bytes, dgrams: list[bytes]) -> list[tuple[int, ...]]:
    return [m.duty for _, msgs in robot_reports(key, dgrams) for m in msgs
            if isinstance(m, p.ValveState)]


def host_frames(key: bytes, buf: bytes) -> list:
    try:
        frames, _ = secoc.unpack(key, secoc.SENDER_HOST, buf)
    except p.FrameError:
        return []
    return [p.decode_frame(f) for f in frames]


@pytest.fixture
def keyed(tmp_path: Path) -> tuple[Path, bytes]:
    key = secoc.new_key()
    path = tmp_path / "link.key"
    secoc.write_key(path, key)
    return path, key


def _link(port: int, key: bytes, **kw) -> RobotLink:
    return RobotLink(UdpTransport(LOCAL, port, key=key, bind=LOCAL, **kw))


def _drive(link: RobotLink, n: int, duty: int, timeout: float = 0.1) -> None:
    for _ in range(n):
        link.step([duty, duty, duty, duty], timeout=timeout)


def test_held_back_commands_released_after_the_host_stopped_drive_nothing(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        try:
            link = _link(proxy.port, key)
            _drive(link, 5, 300)
            assert link.state.applied_duty[0] == 300
            proxy.hold = True
            for _ in range(5):  # held back by the proxy
                link.send_command([970, 970, 970, 970])
                time.sleep(1 / 30)
            link.close(safe_repeats=0)  # the host stops; the head vents by its watchdog
            time.sleep(0.3)
            n0 = len(proxy.down)
            held = [b for b in proxy.held if host_frames(key, b)]
            assert len(held) == 5 and all(isinstance(host_frames(key, b)[0], p.ValveCommand)
                                          for b in held)
            proxy.release()
            time.sleep(0.3)
            after = applied_duties(key, proxy.down[n0:])
        finally:
            proxy.close()
        log = sim.stop()
    assert after and max(max(abs(x) for x in d) for d in after) == 0  # nothing driven
    assert _counter(log, "stale") >= 5
    assert _counter(log, "estop") == 0


def test_replays_after_a_robot_restart_drive_nothing(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        try:
            link = _link(proxy.port, key)
            _drive(link, 30, 800)
            assert link.state.applied_duty[0] == 800
            link.close(safe_repeats=0)
        finally:
            proxy.close()
        recorded = list(proxy.up)
        epoch0 = sim.epoch
        log0 = sim.restart()
        assert sim.epoch != epoch0  # every boot is a new session
        spy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        spy.bind((LOCAL, 0))
        spy.settimeout(0.05)
        for buf in recorded:
            spy.sendto(buf, (LOCAL, sim.port))
            time.sleep(0.001)
        time.sleep(0.2)
        answers = []
        while True:  # only HELLO answers can come back (to the spy, no state change)
            try:
                answers.append(spy.recvfrom(4096)[0])
            except TimeoutError:
                break
        spy.close()
        log = sim.stop()
    assert _counter(log0, "accepted") >= 25
    assert _counter(log, "accepted") == 0
    assert _counter(log, "addr_moves") == 0
    hellos = sum(bool(h.flags & secoc.AUTH_FLAG_HELLO) for h in
                 (secoc.unpack(key, secoc.SENDER_HOST, b)[1] for b in recorded))
    assert _counter(log, "stale") == len(recorded) - hellos
    assert all(h.flags & secoc.AUTH_FLAG_HELLO and not msgs
               for h, msgs in robot_reports(key, answers))


def test_replays_of_an_earlier_boot_drive_nothing_while_the_host_runs(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        spy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        spy.bind((LOCAL, 0))
        spy.settimeout(0.05)
        try:
            link = _link(proxy.port, key)
            _drive(link, 30, 800)
            recorded = [b for b in proxy.up if host_frames(key, b)]
            log0 = sim.restart()
            sent0 = link.stats.commands_sent
            for buf in recorded:  # the earlier boot's commands, between two host periods
                spy.sendto(buf, (LOCAL, sim.port))
            _drive(link, 10, 300)  # the host goes on, in the robot's new session
            time.sleep(0.15)  # a watchdog trip too: the next command only re-syncs
            _drive(link, 5, 300)
            assert link.state.applied_duty[0] == 300
            host_commands = link.stats.commands_sent - sent0
            with pytest.raises(TimeoutError):
                spy.recvfrom(4096)  # nothing was sent to the replayer
            link.close()
        finally:
            spy.close()
            proxy.close()
        log = sim.stop()
    assert _counter(log0, "accepted") >= 25
    assert _counter(log, "accepted") <= host_commands  # only the host's own
    assert _counter(log, "stale") >= len(recorded)


def test_the_estop_latch_survives_a_restart_until_released(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        link = _link(sim.port, key)
        _drive(link, 3, 400)
        link.estop(True)
        link.poll(0.05)
        assert link.state.head_flags & p.STATUS_ESTOP
        sim.restart()
        # the host notices the new robot session by itself (HELLO again after silence)
        _drive(link, 20, 500)
        assert link.transport.session.rebinds == 1
        assert link.state.head_flags & p.STATUS_ESTOP
        assert link.state.applied_duty[0] == 0
        link.estop(False)
        _drive(link, 5, 500)
        assert not link.state.head_flags & p.STATUS_ESTOP
        assert link.state.applied_duty[0] == 500
        link.close()
        sim.restart()  # released for good: stays released
        link = _link(sim.port, key)
        _drive(link, 5, 200)
        assert link.state.applied_duty[0] == 200
        link.close()


def test_a_run_rebinds_to_the_new_session_when_the_robot_restarts_mid_run(fw_build, keyed,
                                                                          caplog):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        robot = LinkRobot(sim.url, 30.0, key=key)
        restart = threading.Timer(1.5, sim.restart)
        restart.start()
        stats = HostLoop(robot, make_policy("open_loop"), CpgDriver()).run(3.0)
        restart.join()
        robot.close()
        assert sim.boots == 2
    assert stats.stopped == ""  # the run went on in the robot's new session
    assert robot.link.transport.session.rebinds == 1
    assert "the robot restarted: new robot session" in caplog.text
    assert stats.replies >= 0.8 * stats.steps


def test_commands_of_a_host_whose_wall_clock_is_behind_still_drive(fw_build, keyed, monkeypatch):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        link = _link(sim.port, key)
        _drive(link, 5, 100)
        link.close()
        real = time.time_ns
        monkeypatch.setattr(time, "time_ns", lambda: real() - 10 * 10**9)  # 10 s behind
        monkeypatch.setattr(time, "time", lambda: real() / 1e9 - 10)
        link = _link(sim.port, key)
        _drive(link, 10, 600)
        assert link.state.applied_duty[0] == 600
        assert link.stats.replies >= 8
        link.close()


def test_a_second_host_session_is_refused_or_takes_over_explicitly(fw_build, keyed, caplog):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        a = _link(sim.port, key)
        _drive(a, 5, 300)
        # B gives up before A has been silent for the robot's 1 s session idle time
        b = _link(sim.port, key, handshake_s=0.5)
        with pytest.raises(LinkError, match="another host session"):
            _drive(b, 1, 900)
        _drive(a, 5, 350)  # A was not disturbed
        assert a.state.applied_duty[0] == 350
        assert a.stats.replies >= 8
        c = _link(sim.port, key, takeover=True)
        _drive(c, 5, 450)
        assert "taking the robot over from host session" in caplog.text
        assert c.state.applied_duty[0] == 450
        # A's commands are refused now; A is told once it asks again
        with pytest.raises(LinkError, match="another host session"):
            for _ in range(30):
                a.step([999, 999, 999, 999], timeout=0.03)
        _drive(c, 2, 460)
        assert c.state.applied_duty[0] == 460
        for link in (a, b, c):
            link.transport.close()
        log = sim.stop()
    assert _counter(log, "takeovers") == 1


def test_a_delayed_copy_from_another_address_does_not_move_the_reply_address(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        attacker.bind((LOCAL, 0))
        attacker.settimeout(0.05)
        try:
            link = _link(proxy.port, key)
            _drive(link, 3, 200)
            captured: list[bytes] = []
            # the proxy swallows one command datagram and hands it to the attacker
            proxy.drop_up = lambda buf: not captured and bool(host_frames(key, buf)) and (
                captured.append(buf) or True)
            _drive(link, 3, 250)
            proxy.drop_up = None
            assert len(captured) == 1
            attacker.sendto(captured[0], (LOCAL, sim.port))  # new to the window, not newest
            time.sleep(0.02)
            _drive(link, 5, 260)
            assert link.state.applied_duty[0] == 260
            with pytest.raises(TimeoutError):
                attacker.recvfrom(4096)  # the robot never answered the attacker
        finally:
            attacker.close()
            proxy.close()
        link.close()


def test_duplicated_and_reordered_commands_are_applied_at_most_once(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        try:
            link = _link(proxy.port, key)
            _drive(link, 3, 100)
            proxy.duplicate = True
            _drive(link, 10, 200)
            proxy.duplicate, proxy.reorder = False, True
            for _ in range(10):  # paced, not waiting for echoes the proxy holds back
                link.send_command([300, 300, 300, 300])
                link.poll(1 / 30)
            proxy.reorder = False
            _drive(link, 3, 400)
            assert link.state.applied_duty[0] == 400
        finally:
            proxy.close()
        link.close()
        log = sim.stop()
    assert _counter(log, "replayed") >= 10  # every duplicate refused by the window
    assert _counter(log, "seq_rejects") >= 1  # a reordered older command: refused by seq


def test_the_handshake_survives_lost_datagrams(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        lost = {"hello": 0, "config": 0}

        def lose_first(buf: bytes) -> bool:
            _, h = secoc.unpack(key, secoc.SENDER_HOST, buf)
            kind = "hello" if h.flags & secoc.AUTH_FLAG_HELLO else (
                "config" if any(isinstance(m, p.SensorConfig) for m in host_frames(key, buf))
                else "")
            if kind and lost[kind] < 2:
                lost[kind] += 1
                return True
            return False

        proxy.drop_up = lose_first
        try:
            import snake

            link = _link(proxy.port, key)
            link.apply_sensor_config(snake.Mlx90393Config())
            assert lost == {"hello": 2, "config": 2}
        finally:
            proxy.close()
        link.close()


def test_echoes_up_to_half_a_second_late_are_matched(fw_build, keyed):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        proxy.delay_up = proxy.delay_down = 0.02  # round trip 40 ms > the 33 ms period
        try:
            link = _link(proxy.port, key)
            stats = link.run(lambda _s, _t: np.array([300, 300, 300, 300]), 30)
        finally:
            proxy.close()
        link.close()
    # the head's echo age limit (100 ms) is not reached by 20 + 33 + 20 ms; allow a few
    # misses on 2 busy shared cores
    assert stats.replies >= 25
    assert np.percentile(np.asarray(stats.latency_s), 50) >= 0.04


@pytest.mark.parametrize("fault", ["no reply", "replies but no echo", "stale"])
def test_a_missing_echo_says_why(fw_build, keyed, fault):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        try:
            link = _link(proxy.port, key)
            _drive(link, 3, 100)
            if fault == "no reply":
                proxy.drop_down = lambda buf: True
            elif fault == "replies but no echo":  # commands lost, idle STATUS still arrives
                proxy.drop_up = lambda buf: any(isinstance(m, p.ValveCommand)
                                                for m in host_frames(key, buf))
            else:  # held 150 ms: the head refuses them as expired
                proxy.delay_up = 0.15
            for _ in range(20):
                link.step([500, 500, 500, 500], timeout=1 / 30)
            assert link.silence() == fault
            end = time.monotonic() + 0.6
            while time.monotonic() < end:
                link.poll(0.01)
            link.send_command([0, 0, 0, 0])  # expires the pending ones
        finally:
            proxy.close()
        counts = {"no reply": link.stats.no_reply, "replies but no echo": link.stats.no_echo,
                  "stale": link.stats.stale}
        link.transport.close()
    assert counts[fault] >= 15
    assert sum(counts.values()) - counts[fault] <= 2


def test_snake_fwsim_keeps_the_estop_latch_in_its_state_file(fw_build, keyed, tmp_path):
    import os
    import sys

    path, key = keyed
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a free loopback port
        s.bind((LOCAL, 0))
        port = s.getsockname()[1]
    state = tmp_path / "estop.state"
    cmd = [sys.executable, "-m", "snake.cli", "fwsim", "--key", str(path), "--listen",
           f"{LOCAL}:{port}", "--state", str(state), "--max-seconds", "15"]
    env = {**os.environ, "SNAKE_FW_BUILD_DIR": str(fw_build)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        link = _link(port, key, handshake_s=10.0)  # the command starts in a few s
        _drive(link, 3, 100)
        link.estop(True)
        link.poll(0.05)
        assert link.state.head_flags & p.STATUS_ESTOP
        link.transport.close()
    finally:
        proc.send_signal(signal.SIGINT)  # Ctrl-C: the command stops its simulator
        proc.wait(timeout=20)
    assert state.read_text() == "1"
    # the next start (here without the command) reads it back
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path, state_file=state) as sim:
        link = _link(sim.port, key)
        _drive(link, 3, 100)
        assert link.state.head_flags & p.STATUS_ESTOP and link.state.applied_duty[0] == 0
        link.estop(False)
        _drive(link, 3, 100)
        assert link.state.applied_duty[0] == 100
        link.close()
    assert state.read_text() == "0"


@pytest.mark.parametrize("fault", ["no reply", "stale"])
def test_a_run_that_never_got_an_echo_says_why(fw_build, keyed, fault):
    path, key = keyed
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        proxy = Proxy(sim.port)
        try:
            robot = LinkRobot(f"udp://{LOCAL}:{proxy.port}", 30.0, key=key)
            robot.link.transport.connect()  # the session opens; then the fault starts
            if fault == "no reply":
                proxy.drop_down = lambda buf: True
            else:
                proxy.delay_up = 0.15
            stats = HostLoop(robot, make_policy("open_loop"), CpgDriver()).run(5.0)
            robot.close()
        finally:
            proxy.close()
    assert stats.stopped == f"the robot never answered within 1 s ({fault})"
    key_name = {"no reply": "no_reply", "stale": "stale"}[fault]
    assert stats.drop_reasons[key_name] >= 10
    assert f"'{key_name}': {stats.drop_reasons[key_name]}" in "\n".join(stats.lines())


@pytest.mark.parametrize("text,why", [
    ("{k}\n{k}\n", "not a key file"),
    ("{a} {b}\n", "not a key file"),
    ("{a}\t{b}\n", "not a key file"),
    ("00" * 32 + "\n", "not a key file"),
    ("{k}\n", "readable by others"),
    ("{k}\n", "owned by another user"),
])
def test_the_c_simulator_reads_key_files_as_python_does(fw_build, tmp_path, text, why):
    key = secoc.new_key().hex()
    path = tmp_path / "k"
    path.write_text(text.format(k=key, a=key[:20], b=key[20:]))
    path.chmod(0o640 if why == "readable by others" else 0o600)
    if why == "owned by another user":
        import os

        if os.geteuid() != 0:
            pytest.skip("needs root to give a file to another user")
        os.chown(path, 12345, -1)
    exe = fwsim.build_firmware(fw_build) / "snk_fw_sim"
    r = subprocess.run([str(exe), "--key", str(path), "--max-seconds", "1"], capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 2 and why in r.stderr
    with pytest.raises(ValueError, match=why):
        secoc.load_key(path)
