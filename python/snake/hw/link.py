"""Host link to the robot: a 30 Hz command/sensor loop over python-can or UDP.

:class:`RobotLink` sends :class:`~snake.hw.protocol.ValveCommand` frames with an
advancing 8-bit sequence counter and folds every frame the robot sends back into
a :class:`RobotState`. The head answers each accepted command with a
``VALVE_STATE`` echo carrying the command's sequence number; the time from send to
echo is the control-loop latency recorded in :class:`LinkStats`. Bad frames (CRC,
length, unknown id, out-of-range fields, malformed datagrams, CAN error frames)
never raise: they are counted by reason and logged at debug level.

Transports: :class:`CanTransport` wraps any ``can.BusABC`` (tests use the
``virtual`` interface); :class:`UdpTransport` talks to the head over UDP (the
paper's WiFi link).
"""

from __future__ import annotations

import logging
import select
import socket
import time
from collections import Counter, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from snake.hw import protocol as p
from snake.hw import secoc

log = logging.getLogger(__name__)


class CanTransport:
    """Frames over a python-can bus (11-bit ids, classic CAN).

    Parameters
    ----------
    bus : can.BusABC
        An open bus, e.g. ``can.Bus(interface="virtual", channel="snake")``.
    own_bus : bool
        Shut the bus down in :meth:`close`.
    """

    def __init__(self, bus, own_bus: bool = True) -> None:
        import can

        self._can = can
        self.bus = bus
        self.own_bus = own_bus
        self.bad: Counter[str] = Counter()

    def send(self, frames: Sequence[p.Frame]) -> None:
        """Send frames one CAN message each."""
        for f in frames:
            msg = self._can.Message(arbitration_id=f.can_id, data=f.data, is_extended_id=False)
            try:
                self.bus.send(msg, timeout=0.01)
            except self._can.CanError as err:
                self.bad["send_error"] += 1
                log.debug("CAN send failed: %s", err)

    def recv(self, timeout: float) -> list[p.Frame]:
        """Frames received within ``timeout`` seconds (returns early once any arrive)."""
        out: list[p.Frame] = []
        wait = max(timeout, 0.0)
        # bounded: a flooded bus cannot keep the loop here for more than 256 frames
        for _ in range(256):
            msg = self.bus.recv(timeout=wait)
            if msg is None:
                break
            wait = 0.0
            if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
                self.bad["can_error_or_foreign_frame"] += 1
                continue
            out.append(p.Frame(msg.arbitration_id, bytes(msg.data)))
        return out

    def close(self) -> None:
        """Shut the bus down if we own it."""
        if self.own_bus:
            self.bus.shutdown()


class LinkError(ConnectionError):
    """The link to the robot failed (cannot resolve, cannot send, lost, never answered)."""


class SensorConfigError(LinkError):
    """A node did not confirm the sensor configuration (rejected, other one, silent)."""


def split_host_port(text: str, default_port: int | None = None) -> tuple[str, int]:
    """``HOST[:PORT]`` -> ``(host, port)``; IPv6 literals as ``[::1]:PORT`` or bare ``::1``.

    Raises ValueError with one line when the port is missing (and no default) or
    outside 1..65535 (0 is allowed only when ``default_port`` is 0: a local bind).
    """
    host, port = text, None
    if text.startswith("["):
        close = text.find("]")
        if close < 0 or (text[close + 1 :] and not text[close + 1 :].startswith(":")):
            raise ValueError(f"expected [IPV6]:PORT, got {text!r}")
        host, rest = text[1:close], text[close + 1 :]
        port = rest[1:] if rest else None
    elif text.count(":") == 1:
        host, port = text.split(":")
    if port is None:
        if default_port is None:
            raise ValueError(f"expected HOST:PORT, got {text!r}")
        port = str(default_port)
    lo = 0 if default_port == 0 else 1
    if not host or not port.isdigit() or not lo <= int(port) <= 65535:
        raise ValueError(f"expected HOST:PORT with a port in {lo}..65535, got {text!r}")
    return host, int(port)


class UdpTransport:
    """Frames over UDP datagrams (protocol.h "UDP transport"), authenticated by default.

    Parameters
    ----------
    host, port : str, int
        The head node (or the firmware simulator): an IPv4 or IPv6 address or a host
        name (e.g. ``snake-head.local``), resolved once here.
    bind : str or tuple of (str, int), optional
        Local address (``"ADDR"``, ``"ADDR:PORT"`` or a tuple); default: any address
        of the robot's address family, a free port.
    key : bytes, optional
        The 32-byte link key (:mod:`snake.hw.secoc`). Without it datagrams are plain
        (``--insecure``: local simulators only).
    send_retries : int
        A send that fails (``OSError``: no route, buffer full, ...) is retried this
        many times, 5 ms apart, then :class:`LinkError` is raised.
    takeover : bool
        With a key: take the robot over from another host session that uses the same
        key (logged); without it such a session is refused with :class:`LinkError`.
    handshake_s : float
        How long the session handshake may take [s] before :class:`LinkError`.

    Only datagrams from the robot's address are read; with a key, only authentic
    fresh ones of the bound robot session (forged, replayed and other sessions' ones
    are counted in ``bad``). The first :meth:`send` opens the session (:meth:`connect`:
    HELLOs with backoff until the robot answers with its epoch). Each command echoes
    the newest robot freshness, and the robot refuses one whose echo is older than its
    vent timeout: when the robot has been silent for ``REFRESH_S``, a send first asks
    again with a HELLO (waiting at most ``REFRESH_WAIT_S`` for the answer, backing off
    while unanswered), which also finds a robot that rebooted in its new session.
    """

    RETRY_WAIT_S = 0.005
    #: First wait for a HELLO answer in :meth:`connect` [s]; doubled up to ``HELLO_WAIT_MAX_S``.
    HELLO_WAIT_S = 0.05
    HELLO_WAIT_MAX_S = 0.8
    #: Robot silence [s] after which a send refreshes its echo with a HELLO first (below
    #: the head's 100 ms vent timeout, SNK_WATCHDOG_MS).
    REFRESH_S = 0.06
    REFRESH_WAIT_S = 0.03

    def __init__(self, host: str, port: int, bind: str | tuple[str, int] | None = None,
                 key: bytes | None = None, send_retries: int = 3, takeover: bool = False,
                 handshake_s: float = 2.0) -> None:
        try:
            infos = socket.getaddrinfo(host, int(port), type=socket.SOCK_DGRAM)
        except socket.gaierror as err:
            raise LinkError(f"cannot resolve robot address {host!r}: {err.strerror}") from None
        family, _, _, _, addr = infos[0]
        self.addr = addr
        self.family = family
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        if isinstance(bind, str):
            bind = split_host_port(bind, 0)
        if bind is None:
            bind = ("::" if family == socket.AF_INET6 else "0.0.0.0", 0)
        try:
            local = socket.getaddrinfo(bind[0], bind[1], family, socket.SOCK_DGRAM)[0][4]
            self.sock.bind(local)
        except OSError as err:
            self.sock.close()
            raise LinkError(f"cannot bind {bind[0]}:{bind[1]} for {host}: "
                            f"{err.strerror or err}") from None
        self.sock.setblocking(False)
        self.session = secoc.HostSession(key, takeover) if key is not None else None
        self.send_retries = int(send_retries)
        self.handshake_s = float(handshake_s)
        self.bad: Counter[str] = Counter()
        self.datagrams_sent = 0
        #: authentic robot datagrams accepted, and ``time.monotonic()`` of the last one
        self.robot_datagrams = 0
        self.last_robot_s = float("nan")
        self._epoch_seen = 0
        self._connected = False
        self._inbox: list[p.Frame] = []  # frames read while a send waited for a HELLO answer
        self._next_refresh_s = 0.0
        self._refresh_backoff_s = self.REFRESH_S

    @property
    def refused_stale(self) -> int:
        """Robot datagrams saying it refused our datagrams as expired (0 without a key)."""
        return self.session.robot_stale if self.session else 0

    def connect(self) -> None:
        """Open the authenticated session: HELLO with backoff until the robot answers.

        While the robot serves another host session with the same key, the HELLOs go
        on (that session may just have ended: the robot frees it after 1 s of silence)
        until ``handshake_s``. Raises :class:`LinkError` saying which it was: no reply
        at all, replies that are not authentic with this key, or a robot serving
        another host session (unless ``takeover``: then it is taken over, and logged).
        """
        if self.session is None or self._connected:
            return
        s = self.session
        if s.bound and not s.other_session:  # bound by the caller (a HELLO answered)
            self._connected, self._epoch_seen = True, s.epoch
            return
        t0 = time.monotonic()
        wait, hellos, other = self.HELLO_WAIT_S, 0, 0
        bad0 = dict(self.bad)
        while True:
            now = time.monotonic()
            if now - t0 >= self.handshake_s:
                break
            s.other_session = 0
            self._sendto(s.hello())
            hellos += 1
            end = min(now + wait, t0 + self.handshake_s)
            answers = s.hello_answers
            while s.hello_answers == answers and (left := end - time.monotonic()) > 0:
                self.recv(left)
            if s.hello_answers > answers:  # an answer to this or an earlier (slow) HELLO
                other = s.other_session
                if not other or s.takeover:
                    break
            wait = min(2 * wait, self.HELLO_WAIT_MAX_S)
        self._inbox.clear()  # nothing of the session can have arrived yet
        if s.hello_answers and (not other or s.takeover):
            self._connected = True
            self._epoch_seen = s.epoch
            s.other_session = 0
            if other:
                log.warning("taking the robot over from host session %016x", other)
            return
        where = f"the robot at {self.addr[0]} port {self.addr[1]}"
        if other:
            raise LinkError(f"{where} is driven by another host session ({other:016x}) "
                            "with this link key: stop that one, or take over explicitly "
                            "(open_link(..., takeover=True))")
        refused = {k: v - bad0.get(k, 0) for k, v in self.bad.items() if v - bad0.get(k, 0) > 0}
        if refused.get("unauthenticated"):
            raise LinkError(f"{where} replies, but not with this link key "
                            f"({refused['unauthenticated']} datagrams failed the MAC): "
                            "check --key")
        if refused:
            raise LinkError(f"{where} replies but never answered the session request "
                            f"(refused: {refused})")
        raise LinkError(f"no reply from {where}: {hellos} session requests in "
                        f"{time.monotonic() - t0:.1f} s went unanswered (is it on and "
                        "reachable?)")

    def _check_session(self) -> None:
        s = self.session
        if s.epoch != self._epoch_seen:
            log.warning("the robot restarted: new robot session %016x (was %016x); its "
                        "state was reset, an ESTOP latch is kept", s.epoch, self._epoch_seen)
            self._epoch_seen = s.epoch
        if s.other_session and not s.takeover:
            other, s.other_session = s.other_session, 0
            raise LinkError(f"the robot now serves another host session ({other:016x}) with "
                            "this link key: taken over")

    def _refresh(self) -> None:
        """A HELLO round trip when the robot has been silent (so the echo is current)."""
        now = time.monotonic()
        if now - self.last_robot_s <= self.REFRESH_S or now < self._next_refresh_s:
            return
        s = self.session
        self._sendto(s.hello())
        end = now + self.REFRESH_WAIT_S
        answers = s.hello_answers
        while s.hello_answers == answers and (left := end - time.monotonic()) > 0:
            self._inbox.extend(self.recv(left))
        if s.hello_answers == answers:  # unanswered: ask less often while the robot is away
            self._next_refresh_s = time.monotonic() + self._refresh_backoff_s
            self._refresh_backoff_s = min(2 * self._refresh_backoff_s, 1.0)
        else:
            self._refresh_backoff_s = self.REFRESH_S

    def _sendto(self, buf: bytes) -> None:
        for attempt in range(self.send_retries + 1):
            try:
                self.sock.sendto(buf, self.addr)
                self.datagrams_sent += 1
                return
            except OSError as err:
                self.bad["send_error"] += 1
                if attempt == self.send_retries:
                    raise LinkError(f"cannot send to the robot at {self.addr[0]} port "
                                    f"{self.addr[1]}: {err.strerror or err} "
                                    f"(after {self.send_retries + 1} tries)") from None
                log.debug("UDP send failed (%s), retrying", err)
                time.sleep(self.RETRY_WAIT_S)

    def send(self, frames: Sequence[p.Frame]) -> None:
        """Send all frames in as few datagrams as possible (32 frames each)."""
        if self.session is not None:
            self.connect()
            self._refresh()
        for i in range(0, len(frames), p.UDP_MAX_FRAMES):
            chunk = frames[i : i + p.UDP_MAX_FRAMES]
            buf = self.session.seal(chunk) if self.session else p.udp_pack(chunk)
            self._sendto(buf)

    def recv(self, timeout: float) -> list[p.Frame]:
        """Frames of the datagrams received within ``timeout`` seconds."""
        out, self._inbox = self._inbox, []
        ready, _, _ = select.select([self.sock], [], [], 0.0 if out else max(timeout, 0.0))
        if not ready:
            return out
        for _ in range(64):  # bounded drain
            try:
                buf, addr = self.sock.recvfrom(4096)
            except BlockingIOError:
                break
            except OSError as err:
                self.bad["recv_error"] += 1
                log.debug("UDP recv failed: %s", err)
                break
            if addr[:2] != self.addr[:2]:
                self.bad["foreign_sender"] += 1
                continue
            try:
                out.extend(self.session.open(buf) if self.session else p.udp_unpack(buf))
            except p.FrameError as err:
                self.bad[p.ERROR_NAMES[err.code]] += 1
                log.debug("bad datagram (%d bytes): %s", len(buf), err)
                continue
            if self.session:
                self.robot_datagrams += 1
                self.last_robot_s = time.monotonic()
        if self._connected and (self.session.epoch != self._epoch_seen
                                or self.session.other_session):
            self._check_session()
        return out

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


@dataclass
class RobotState:
    """Latest view of the robot, updated by every received frame.

    Attributes
    ----------
    counts : ndarray, shape (12, 3), int
        Raw MLX90393 counts (x, y, z; zero field = 0) per sensor, in the core's
        order: per side [B1 s1, B1 s2, B2, B3, B4, B5], left side first.
    sensor_seq, sensor_flags : ndarray, shape (12,), int
        6-bit sequence counter and SENSOR_FLAG_* bits of each sensor's last frame.
    sensor_stamp : ndarray, shape (12,), float
        ``time.monotonic()`` [s] of each sensor's last frame (nan = never).
    applied_duty : ndarray, shape (4,), int
        Duty the head applied per link [per-mille], + = left chamber.
    head_flags : int
        STATUS_* flags of the head's last STATUS frame.
    body_status : dict
        Last :class:`~snake.hw.protocol.Status` per body number.
    echo_stamp, status_stamp : float
        ``time.monotonic()`` [s] of the last VALVE_STATE echo of a command sent, and of
        the head's last STATUS (nan = never).
    silence : str
        Why commands wait for their echo (:meth:`RobotLink.silence`; "" = none waits).
    """

    counts: np.ndarray = field(default_factory=lambda: np.zeros((p.NUM_SENSORS, 3), np.int32))
    sensor_seq: np.ndarray = field(default_factory=lambda: np.full(p.NUM_SENSORS, -1, np.int32))
    sensor_flags: np.ndarray = field(default_factory=lambda: np.zeros(p.NUM_SENSORS, np.int32))
    sensor_stamp: np.ndarray = field(default_factory=lambda: np.full(p.NUM_SENSORS, np.nan))
    applied_duty: np.ndarray = field(default_factory=lambda: np.zeros(p.NUM_LINKS, np.int32))
    head_flags: int = 0
    last_echo_seq: int = -1
    body_status: dict[int, p.Status] = field(default_factory=dict)
    echo_stamp: float = float("nan")
    status_stamp: float = float("nan")
    silence: str = ""

    @property
    def safe(self) -> bool:
        """True when the head reports its outputs vented."""
        return bool(self.head_flags & p.STATUS_SAFE)


@dataclass
class LinkStats:
    """Counters and latency samples of a :class:`RobotLink`.

    Attributes
    ----------
    commands_sent, replies : int
        Valve commands sent and VALVE_STATE echoes matched to one of them (echoes are
        matched up to ``RobotLink.ECHO_LATE_S`` = 0.5 s after the send).
    reply_timeouts : int
        Commands whose echo did not arrive within 0.5 s (drops), split by what the
        robot did meanwhile into ``no_reply`` (nothing valid arrived), ``stale`` (the
        robot reported refusing our datagrams as expired) and ``no_echo`` (it sent
        frames, but not this echo).
    frames_received : int
        Valid frames decoded.
    bad : Counter
        Rejected frames/datagrams by reason (``bad_crc``, ``bad_length``, ...).
    status_seq_gaps, sensor_seq_gaps : int
        Frames missing according to the head STATUS / per-sensor sequence
        counters (sensor gaps are only meaningful on CAN, where every sample is
        seen; over UDP the head forwards the latest sample per reply).
    latency_s : deque of float
        Send-to-echo times [s] of the most recent commands.
    """

    commands_sent: int = 0
    replies: int = 0
    reply_timeouts: int = 0
    no_reply: int = 0
    no_echo: int = 0
    stale: int = 0
    frames_received: int = 0
    bad: Counter = field(default_factory=Counter)
    status_seq_gaps: int = 0
    sensor_seq_gaps: int = 0
    deadline_misses: int = 0
    latency_s: deque = field(default_factory=lambda: deque(maxlen=100_000))

    def latency_percentiles(self, q: Sequence[float] = (50, 99)) -> dict[float, float]:
        """Latency percentiles in milliseconds (nan when no sample)."""
        if not self.latency_s:
            return {k: float("nan") for k in q}
        arr = np.asarray(self.latency_s) * 1e3
        return {k: float(np.percentile(arr, k)) for k in q}

    @property
    def bad_total(self) -> int:
        """Total number of rejected frames and datagrams."""
        return int(sum(self.bad.values()))


class RobotLink:
    """Command/sensor loop with the robot over a transport.

    Parameters
    ----------
    transport : CanTransport or UdpTransport
        Where frames go.
    rate_hz : float
        Control rate of :meth:`run` [Hz]; the paper uses 30 Hz.
    first_seq : int
        Initial command sequence number (0..255).
    """

    def __init__(self, transport, rate_hz: float = 30.0, first_seq: int = 0) -> None:
        if rate_hz <= 0:
            raise ValueError("rate_hz must be positive")
        self.transport = transport
        self.rate_hz = float(rate_hz)
        self.state = RobotState()
        self.stats = LinkStats()
        self._seq = first_seq & 0xFF
        # seq -> (send time, valid frames and robot "stale" reports counted at the send)
        self._pending: dict[int, tuple[float, int, int]] = {}
        self._frames_seen = 0
        self._last_status_seq: int | None = None
        self._aux_seq = 0
        self._closed = False
        #: optional :class:`snake.hw.recording.RunRecorder`: every frame sent and accepted
        self.recorder = None

    def _send(self, frames: list[p.Frame]) -> None:
        if self.recorder is not None:
            for f in frames:
                self.recorder.frame("tx", f)
        self.transport.send(frames)

    # ---- sending ----
    def awaiting(self, seq: int) -> bool:
        """Whether command ``seq`` was sent and its echo has not arrived (yet)."""
        return seq in self._pending

    @property
    def unanswered(self) -> int:
        """Commands sent whose ``VALVE_STATE`` echo has not arrived (yet)."""
        return len(self._pending)

    #: Echoes are matched to their command up to this long after the send [s].
    ECHO_LATE_S = 0.5

    def _refused_stale(self) -> int:
        return int(getattr(self.transport, "refused_stale", 0))

    def _heard(self) -> int:
        """Valid frames plus authentic robot datagrams (a HELLO answer has no frames)."""
        return self._frames_seen + int(getattr(self.transport, "robot_datagrams", 0))

    def _why(self, frames0: int, stale0: int) -> str:
        if self._heard() == frames0:
            return "no_reply"
        return "stale" if self._refused_stale() > stale0 else "no_echo"

    def _expire(self, now: float, seq: int | None = None) -> None:
        """Count commands whose echo is later than ECHO_LATE_S (and a reused ``seq``)."""
        for s, (sent, frames0, stale0) in list(self._pending.items()):
            if now - sent > self.ECHO_LATE_S or s == seq:
                del self._pending[s]
                self.stats.reply_timeouts += 1
                why = self._why(frames0, stale0)
                setattr(self.stats, why, getattr(self.stats, why) + 1)

    def silence(self) -> str:
        """Why commands wait for their echo: ``no reply`` (nothing valid arrived since the
        oldest one still waiting was sent), ``stale`` (the robot reports refusing our
        commands as expired: the round trip exceeds its vent timeout) or ``replies but no
        echo``; "" when every command sent was answered."""
        if not self._pending:
            return ""
        _, frames0, stale0 = min(self._pending.values())
        return {"no_reply": "no reply", "stale": "stale",
                "no_echo": "replies but no echo"}[self._why(frames0, stale0)]

    def send_command(self, duty: Sequence[int] | np.ndarray) -> int:
        """Send one valve command.

        Parameters
        ----------
        duty : sequence of 4 int
            Per-link duty in per-mille (+ left chamber, - right, 0 vent); values
            are clipped to ±1000.

        Returns
        -------
        int
            The command's sequence number.
        """
        d = np.clip(np.rint(np.asarray(duty, dtype=float)), -p.DUTY_MAX, p.DUTY_MAX).astype(int)
        if d.shape != (p.NUM_LINKS,):
            raise ValueError(f"duty must have {p.NUM_LINKS} entries")
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFF
        frame = p.encode(p.ValveCommand(tuple(int(x) for x in d), seq))
        now = time.monotonic()
        self._expire(now, seq)
        self._pending[seq] = (now, self._heard(), self._refused_stale())
        self._send([frame])
        self.stats.commands_sent += 1
        return seq

    def estop(self, engage: bool = True) -> None:
        """Send an emergency stop (``engage``) or its release."""
        self._send([p.encode(p.Estop(int(engage), self._aux_seq))])
        self._aux_seq = (self._aux_seq + 1) & 0xFF

    def configure_sensors(self, config: p.SensorConfig) -> None:
        """Send a SENSOR_CONFIG frame (its ``seq`` is replaced by the link's)."""
        cfg = p.SensorConfig(**{**config.__dict__, "seq": self._aux_seq})
        self._aux_seq = (self._aux_seq + 1) & 0xFF
        self._send([p.encode(cfg)])

    #: First resend of an unconfirmed sensor configuration [s] (doubled each time).
    CONFIG_RETRY_S = 0.1

    def apply_sensor_config(self, chip, timeout: float = 2.0) -> None:
        """Send the sensor configuration to every node and check each node took it.

        Sends SENSOR_CONFIG (target all) from ``chip`` (a ``snake.Mlx90393Config``,
        normally the robot's one configuration ``Mlx90393Config()``), then waits
        until every body 1..5 has sent a STATUS after it. The sensor nodes (bodies
        2..5) report the fingerprint of the configuration they run in STATUS byte 1,
        which must be this one's; the head (body 1) reports only whether its own
        sensors rejected it (``STATUS_CONFIG_REJECTED``). A mismatch, a rejection or
        a silent body raises :class:`SensorConfigError` (:class:`LinkError` when no body
        answered at all), so nothing is driven with unknown
        sensor settings.
        """
        msg = p.SensorConfig(
            p.CONFIG_TARGET_ALL, chip.gain_sel, chip.hallconf, chip.res_x, chip.res_y,
            chip.res_z, chip.osr, chip.osr2, chip.dig_filt, chip.burst_data_rate, 0)
        expected = p.sensor_config_fingerprint(msg)
        # A STATUS already in flight when the configuration went out may still show
        # the old state: a body is confirmed by any STATUS after the first send that
        # matches, and judged by its latest one at the timeout. The configuration is
        # sent again with backoff (a lost or corrupted datagram is not the end).
        before = {b: st.seq for b, st in self.state.body_status.items()}
        frames0 = self._frames_seen
        self.configure_sensors(msg)
        start = time.monotonic()
        deadline = start + timeout
        resend_wait = self.CONFIG_RETRY_S
        next_send = start + resend_wait
        sends = 1
        confirmed: set[int] = set()
        latest: dict[int, p.Status] = {}
        bodies = set(range(1, p.NUM_BODIES + 1))
        while confirmed != bodies:
            now = time.monotonic()
            left = deadline - now
            if left > 0 and now >= next_send:
                self.configure_sensors(msg)
                sends += 1
                resend_wait *= 2
                next_send = now + resend_wait
            if left <= 0:
                problems = []
                for b in sorted(bodies - confirmed):
                    st = latest.get(b)
                    if st is None:
                        problems.append(f"body {b}: no STATUS")
                    elif st.flags & p.STATUS_CONFIG_REJECTED:
                        problems.append(f"body {b}: rejected it")
                    else:
                        problems.append(f"body {b}: runs configuration 0x{st.last_cmd_seq:02x}")
                if self._frames_seen == frames0:
                    raise LinkError(f"the robot never answered (no reply: {sends} sensor "
                                    f"configurations sent in {timeout} s, no valid frame "
                                    "came back)")
                if not latest:
                    raise LinkError(f"the robot replies but sent no STATUS after the sensor "
                                    f"configuration ({sends} sent in {timeout} s)")
                raise SensorConfigError(f"sensor configuration {chip!r} (0x{expected:02x}) not "
                                        f"confirmed within {timeout} s: " + "; ".join(problems))
            self.poll(min(left, next_send - time.monotonic(), 0.02))
            for b, st in self.state.body_status.items():
                if b in confirmed or before.get(b) == st.seq:
                    continue
                before[b] = st.seq
                latest[b] = st
                if st.flags & p.STATUS_CONFIG_REJECTED:
                    continue
                if b == 1 or st.last_cmd_seq == expected:
                    confirmed.add(b)

    # ---- receiving ----
    def poll(self, timeout: float = 0.0) -> int:
        """Receive for up to ``timeout`` s and apply the frames; returns how many were valid."""
        frames = self.transport.recv(timeout)
        now = time.monotonic()
        valid = 0
        for f in frames:
            try:
                msg = p.decode_frame(f)
            except p.FrameError as err:
                self.stats.bad[p.ERROR_NAMES[err.code]] += 1
                log.debug("rejected frame id=0x%03x data=%s: %s", f.can_id, f.data.hex(), err)
                continue
            valid += 1
            self._frames_seen += 1
            if self.recorder is not None:
                self.recorder.frame("rx", f, now)
            self._apply(msg, now)
        for reason, n in self.transport.bad.items():
            if n:
                self.stats.bad[reason] += n
        self.transport.bad.clear()
        self.stats.frames_received += valid
        self.state.silence = self.silence()
        return valid

    def _apply(self, msg: p.Message, now: float) -> None:
        st = self.state
        if isinstance(msg, p.SensorData):
            i = msg.sensor
            last = int(st.sensor_seq[i])
            if last >= 0:
                gap = (msg.seq - last) % p.SENSOR_SEQ_MOD
                if gap > 1:
                    self.stats.sensor_seq_gaps += gap - 1
            st.counts[i] = (msg.x, msg.y, msg.z)
            st.sensor_seq[i] = msg.seq
            st.sensor_flags[i] = msg.flags
            st.sensor_stamp[i] = now
        elif isinstance(msg, p.ValveState):
            st.applied_duty[:] = msg.duty
            st.last_echo_seq = msg.seq
            sent = self._pending.pop(msg.seq, None)
            if sent is not None:
                self.stats.replies += 1
                self.stats.latency_s.append(now - sent[0])
                st.echo_stamp = now
        elif isinstance(msg, p.Status):
            if msg.body == 1:
                st.head_flags = msg.flags
                st.status_stamp = now
                if self._last_status_seq is not None:
                    gap = (msg.seq - self._last_status_seq) & 0xFF
                    if gap > 1:
                        self.stats.status_seq_gaps += gap - 1
                self._last_status_seq = msg.seq
            st.body_status[msg.body] = msg
        # ESTOP / VALVE_CMD / SENSOR_CONFIG echoes on a shared CAN bus: nothing to do

    # ---- loops ----
    def step(self, duty: Sequence[int] | np.ndarray, timeout: float | None = None) -> RobotState:
        """Send ``duty`` and wait (at most ``timeout`` s, default one period) for its echo."""
        seq = self.send_command(duty)
        deadline = time.monotonic() + (1.0 / self.rate_hz if timeout is None else timeout)
        while seq in self._pending:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.poll(min(left, 0.005))
        return self.state

    def run(
        self,
        controller: Callable[[RobotState, float], Sequence[int] | np.ndarray],
        n_steps: int,
    ) -> LinkStats:
        """Run ``controller(state, t)`` -> duty at ``rate_hz`` for ``n_steps`` periods.

        The loop keeps absolute deadlines (no drift); a period that overruns is
        counted in ``stats.deadline_misses`` and the schedule restarts from now.
        """
        period = 1.0 / self.rate_hz
        t0 = time.monotonic()
        next_t = t0
        for _ in range(int(n_steps)):
            duty = controller(self.state, time.monotonic() - t0)
            self.step(duty, timeout=period * 0.9)
            next_t += period
            now = time.monotonic()
            if now > next_t:
                self.stats.deadline_misses += 1
                next_t = now
            # keep receiving until the next deadline (sensor frames, status)
            while (left := next_t - time.monotonic()) > 0:
                self.poll(min(left, 0.005))
        return self.stats

    def close(self, safe_repeats: int = 3) -> None:
        """Send the safe state (all chambers vented) ``safe_repeats`` times, then close."""
        if self._closed:
            return
        self._closed = True
        try:
            for _ in range(safe_repeats):
                self.send_command(np.zeros(p.NUM_LINKS, int))
                self.poll(0.005)
        except LinkError as err:  # the head vents by itself 100 ms after the last command
            log.error("could not send the safe state: %s", err)
        finally:
            self._pending.clear()
            self.transport.close()

    def __enter__(self) -> RobotLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_link(url: str, rate_hz: float = 30.0, key: bytes | None = None,
              bind: str | None = None, insecure: bool = False,
              takeover: bool = False) -> RobotLink:
    """Open a :class:`RobotLink` from a URL.

    ``udp://HOST[:PORT]`` (head node over Wi-Fi / firmware simulator; IPv4, IPv6 as
    ``udp://[::1]:9750``, or a name such as ``udp://snake-head.local``; the port
    defaults to 9750) or ``can://INTERFACE/CHANNEL`` (any python-can interface, e.g.
    ``can://socketcan/can0`` or ``can://virtual/snake``; the CAN bus is trusted).
    UDP needs the link ``key`` unless ``insecure`` (plain datagrams: local simulators);
    ``takeover`` replaces another host session driving the robot with the same key.
    """
    if url.startswith("udp://"):
        host, port = split_host_port(url[len("udp://") :], p.UDP_PORT)
        if key is None and not insecure:
            raise ValueError("a UDP robot link needs --key FILE (snake keygen), or --insecure "
                             "for a local simulator")
        return RobotLink(UdpTransport(host, port, bind=bind, key=key, takeover=takeover),
                         rate_hz)
    if url.startswith("can://"):
        import can

        interface, _, channel = url[len("can://") :].partition("/")
        if not interface or not channel:
            raise ValueError(f"expected can://INTERFACE/CHANNEL, got {url!r}")
        return RobotLink(CanTransport(can.Bus(interface=interface, channel=channel)), rate_hz)
    raise ValueError(f"unknown robot URL {url!r} (udp://HOST:PORT or can://IFACE/CHANNEL)")
