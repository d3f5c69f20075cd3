"""UDP robot link on loopback: addresses (IPv4, IPv6, names, bind), send failures,
and the authenticated datagrams against forged, replayed and reflected traffic.

Every socket here is on 127.0.0.1 or ::1; the firmware simulator is the C firmware
(host build) behind the same runtime/udp_link.c as the ESP32.
"""

from __future__ import annotations

import re
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from snake.hw import fwsim, secoc
from snake.hw import protocol as p
from snake.hw.link import LinkError, RobotLink, UdpTransport, open_link, split_host_port


def _has_ipv6_loopback() -> bool:
    try:
        with socket.socket(socket.AF_INET6, socket.SOCK_DGRAM) as s:
            s.bind(("::1", 0))
        return True
    except OSError:
        return False


@pytest.fixture
def key_file(tmp_path: Path) -> tuple[Path, bytes]:
    key = secoc.new_key()
    path = tmp_path / "link.key"
    secoc.write_key(path, key)
    return path, key


def _counter(log: str, name: str) -> int:
    """A counter from snk_fw_sim's final stderr line."""
    return int(re.search(rf"\b{name} (\d+)", log).group(1))


def _drive(link: RobotLink, n: int, duty0: int = 300) -> None:
    for _ in range(n):
        link.step([duty0, 0, 0, 0], timeout=0.1)


def test_host_port_parsing_and_the_default_port():
    assert split_host_port("192.168.4.1:9750") == ("192.168.4.1", 9750)
    assert split_host_port("[::1]:7") == ("::1", 7)
    assert split_host_port("snake-head.local", p.UDP_PORT) == ("snake-head.local", 9750)
    assert split_host_port("[fe80::1]", p.UDP_PORT) == ("fe80::1", 9750)
    assert split_host_port("::1", 0) == ("::1", 0)
    for bad in ("host:0", "host:70000", "host:x", ":9750", "[::1", "[::1]x"):
        with pytest.raises(ValueError, match="expected"):
            split_host_port(bad, p.UDP_PORT)
    with pytest.raises(ValueError, match="--key FILE"):
        open_link("udp://127.0.0.1:9750")  # neither a key nor --insecure


def test_binds_any_address_by_default_or_the_one_asked_for():
    t = UdpTransport("127.0.0.1", 9)  # no key: plain datagrams
    assert t.sock.getsockname()[0] == "0.0.0.0"
    t.close()
    t = UdpTransport("127.0.0.1", 9, bind="127.0.0.1")
    assert t.sock.getsockname()[0] == "127.0.0.1"
    t.close()
    with pytest.raises(LinkError, match="cannot resolve"):
        UdpTransport("no-such-host.invalid", 9)
    if _has_ipv6_loopback():
        t = UdpTransport("::1", 9)
        assert t.sock.family == socket.AF_INET6 and t.sock.getsockname()[0] == "::"
        t.close()


def test_a_failed_send_is_an_error_after_a_bounded_retry():
    t = UdpTransport("127.0.0.1", 9, bind="127.0.0.1", send_retries=2)
    try:
        t.sock.shutdown(socket.SHUT_WR)  # every sendto now fails with EPIPE
    except OSError:
        pass  # unconnected UDP: ENOTCONN, but the shutdown still applies (Linux)
    link = RobotLink(t)
    with pytest.raises(LinkError, match="after 3 tries"):
        link.send_command([0, 0, 0, 0])
    assert t.bad["send_error"] == 3
    t.close()


@pytest.mark.parametrize("family", ["ipv4-name", "ipv6"])
def test_the_firmware_answers_over_ipv4_names_and_ipv6(fw_build: Path, key_file, family):
    if family == "ipv6" and not _has_ipv6_loopback():
        pytest.skip("no IPv6 loopback in this kernel")
    path, key = key_file
    listen = "[::1]:0" if family == "ipv6" else "127.0.0.1:0"
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path, listen=listen) as sim:
        host = "[::1]" if family == "ipv6" else "localhost"
        if family != "ipv6" and socket.getaddrinfo("localhost", 1)[0][0] != socket.AF_INET:
            pytest.skip("localhost does not resolve to IPv4 first here")
        link = open_link(f"udp://{host}:{sim.port}", key=key)
        _drive(link, 10)
        # loopback echoes within ms; 2 of 10 may miss 100 ms on 2 busy shared cores
        assert link.stats.replies >= 8
        assert link.state.applied_duty[0] == 300
        assert link.stats.bad_total == 0
        link.close()


def test_forged_and_unauthenticated_commands_are_never_applied(fw_build: Path, key_file):
    path, key = key_file
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        link = open_link(sim.url, key=key)
        _drive(link, 5, 200)
        attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        attacker.bind(("127.0.0.1", 0))
        attacker.settimeout(0.05)
        wrong = secoc.new_key()
        session = link.transport.session
        start = session.tx + 10**9  # far ahead of the host's freshness
        for k in range(45):
            cmd = p.encode(p.ValveCommand((900, 900, 900, 900), (link._seq + k) & 0xFF))
            attacker.sendto(p.udp_pack([cmd]), ("127.0.0.1", sim.port))
            hdr = secoc.Header(secoc.SENDER_HOST, 0, session.epoch, session.id, start + k,
                               session._robot_fresh)
            attacker.sendto(secoc.pack(wrong, hdr, [cmd]), ("127.0.0.1", sim.port))
        time.sleep(0.05)
        _drive(link, 5, 250)
        assert link.state.applied_duty[0] == 250
        assert link.stats.replies >= 8  # replies still come to the host: address not taken
        # the attacker got nothing back (the reply address is learned only from the host)
        with pytest.raises(TimeoutError):
            attacker.recvfrom(4096)
        attacker.close()
        link.close()
        log = sim.stop()
    assert "unauthenticated 90" in log


def test_replayed_command_datagrams_are_refused(fw_build: Path, key_file):
    path, key = key_file
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        t = UdpTransport("127.0.0.1", sim.port, key=key)
        link = RobotLink(t)
        sent: list[bytes] = []
        orig = t._sendto
        t._sendto = lambda buf: (sent.append(buf), orig(buf))[1]
        _drive(link, 3, 100)
        _drive(link, 3, 400)
        replay = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        commands = [b for b in sent if not secoc.unpack(key, secoc.SENDER_HOST, b)[1].flags]
        for buf in commands[:3]:  # the 100 per-mille ones, again
            replay.sendto(buf, ("127.0.0.1", sim.port))
        replay.close()
        time.sleep(0.03)
        link.poll(0.02)
        assert link.state.applied_duty[0] == 400
        link.close()
        log = sim.stop()
    # refused by the window, or (on a slow machine, > 100 ms later) as expired
    assert _counter(log, "replayed") + _counter(log, "stale") == 3


def test_the_host_takes_robot_data_only_from_the_authenticated_robot(key_file):
    _, key = key_file
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    t = UdpTransport("127.0.0.1", robot.getsockname()[1], key=key, bind="127.0.0.1")
    link = RobotLink(t)
    # the robot's answer to the session HELLO (this fake robot is not a thread)
    epoch = 0x1234_5678_9ABC_DEF0
    _, hello = secoc.unpack(key, secoc.SENDER_HOST, t.session.hello())
    t.session.open(secoc.pack(key, secoc.Header(secoc.SENDER_ROBOT, secoc.AUTH_FLAG_HELLO, epoch,
                                                0, 5, hello.freshness), []))
    link.send_command([0, 0, 0, 0])
    hh = secoc.Header(0, secoc.AUTH_FLAG_HELLO, 0, 0, 0, 0)
    while hh.flags & secoc.AUTH_FLAG_HELLO:  # nothing heard from this robot yet: a HELLO too
        host_dgram, host_addr = robot.recvfrom(4096)
        _, hh = secoc.unpack(key, secoc.SENDER_HOST, host_dgram)
    assert (hh.epoch, hh.session, hh.echo) == (epoch, t.session.id, 5)  # bound to the robot's
    touch = [p.encode(p.SensorData(i, 0, 0, 30000, 1, 0)) for i in range(12)]

    def robot_dgram(fresh, echo=hh.freshness, k=key, epoch=epoch, session=hh.session):
        hdr = secoc.Header(secoc.SENDER_ROBOT, 0, epoch, session, fresh, echo)
        return secoc.pack(k, hdr, touch)

    # forged: plain, wrong key, reflected (host's own datagram), from another socket
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))
    good = robot_dgram(10)
    other.sendto(good, host_addr)  # right key, wrong sender address
    robot.sendto(p.udp_pack(touch), host_addr)
    robot.sendto(robot_dgram(11, k=secoc.new_key()), host_addr)
    robot.sendto(host_dgram, host_addr)
    robot.sendto(robot_dgram(4), host_addr)  # older than the HELLO answer
    robot.sendto(robot_dgram(12, epoch=epoch + 1), host_addr)  # another robot session
    robot.sendto(robot_dgram(13, session=hh.session + 1), host_addr)  # serves another host
    time.sleep(0.02)
    link.poll(0.02)
    assert np.all(link.state.counts == 0)
    assert link.stats.bad["foreign_sender"] == 1
    assert link.stats.bad["unauthenticated"] == 3
    assert link.stats.bad["replayed"] == 1
    assert link.stats.bad["other_session"] == 1
    assert link.stats.bad["other_host_session"] == 1
    # the real robot's fresh answer is taken, once
    robot.sendto(good, host_addr)
    robot.sendto(good, host_addr)
    time.sleep(0.02)
    link.poll(0.02)
    assert np.all(link.state.counts[:, 2] == 30000)
    assert link.stats.bad["replayed"] == 2
    other.close()
    robot.close()
    t.close()


def test_estop_release_needs_a_fresh_authentic_newer_frame(fw_build: Path, key_file):
    """Replayed, duplicated and reordered (older) releases leave the e-stop latched."""
    path, key = key_file
    with fwsim.UdpFirmwareSim(fw_build, max_seconds=20, key_file=path) as sim:
        t = UdpTransport("127.0.0.1", sim.port, key=key)
        link = RobotLink(t)
        sent: list[bytes] = []
        orig = t._sendto
        t._sendto = lambda buf: (sent.append(buf), orig(buf))[1]
        link.estop(True)
        link.estop(False)  # an earlier e-stop cycle: its release is what gets replayed
        old_release = sent[-1]
        _drive(link, 4, 300)
        assert link.state.applied_duty[0] == 300
        link.estop(True)
        link.poll(0.05)
        assert link.state.head_flags & p.STATUS_ESTOP
        engage_seq = (link._aux_seq - 1) & 0xFF
        spy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        spy.sendto(old_release, ("127.0.0.1", sim.port))  # replayed datagram
        spy.close()
        # reordered / duplicated: authentic fresh datagrams whose release is not newer
        for seq in (engage_seq, (engage_seq - 1) & 0xFF):
            t.send([p.encode(p.Estop(0, seq))])
        _drive(link, 4, 400)
        assert link.state.head_flags & p.STATUS_ESTOP
        assert link.state.applied_duty[0] == 0
        link.estop(False)  # fresh, newer: released; first command re-syncs
        _drive(link, 4, 500)
        assert not link.state.head_flags & p.STATUS_ESTOP
        assert link.state.applied_duty[0] == 500
        link.close()
        log = sim.stop()
    assert _counter(log, "replayed") + _counter(log, "stale") == 1
