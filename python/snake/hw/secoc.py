"""Authenticated UDP datagrams (AUTOSAR SecOC pattern), host side.

Mirror of ``firmware/common/secoc.h`` (the one definition; every ``SNK_`` constant
there is checked against this module by ``tests/python/test_hw_secoc.py`` and both
implementations check ``firmware/common/golden_secoc.txt``). A datagram is::

    'S' 'K' UDP_VERSION_AUTH count | sender | flags | epoch u64 | session u64
    | freshness u64 | echo u64 | records | MAC[16]

with MAC = HMAC-SHA256(psk, everything before it) truncated to 16 bytes and a 256-bit
pre-shared key. The robot draws a random ``epoch`` at every boot. The host opens a
session with a HELLO, which the robot answers with its epoch; every host datagram then
carries that epoch, the host's random ``session`` id, a freshness counting up from 1
(no wall clock involved) and, as ``echo``, the newest robot freshness it accepted: the
robot refuses a command whose echo is older than its vent timeout, so held-back
traffic expires. The host accepts robot datagrams only with a valid MAC,
``SENDER_ROBOT``, its bound epoch and session and a strictly increasing freshness.

Key files (``snake keygen``) hold ``#`` comment lines and one line of 64 hex digits
(:func:`parse_key_text`, the same rules as ``snk_auth_key_file_parse``); they must be
the user's own and not accessible to group or others.
"""

from __future__ import annotations

import hmac
import os
import secrets
import stat
import struct
from dataclasses import dataclass
from hashlib import sha256
from pathlib import Path

from snake.hw import protocol as p

UDP_VERSION_AUTH = 4
SENDER_HOST = 0x01
SENDER_ROBOT = 0x02
AUTH_HEADER_LEN = 38
AUTH_MAC_LEN = 16
AUTH_KEY_LEN = 32
AUTH_WINDOW = 64
AUTH_MAX_LEN = AUTH_HEADER_LEN + p.UDP_MAX_FRAMES * (3 + p.MAX_LEN) + AUTH_MAC_LEN
AUTH_TIME_SHIFT = 16
AUTH_SESSION_IDLE_MS = 1000
AUTH_HELLO_MIN_MS = 10
KEY_FILE_MAX = 4096
AUTH_FLAG_HELLO = 0x01
AUTH_FLAG_TAKEOVER = 0x02
AUTH_FLAG_STALE = 0x04
AUTH_FLAG_BUSY = 0x08
AUTH_FLAGS_HOST = AUTH_FLAG_HELLO | AUTH_FLAG_TAKEOVER
AUTH_FLAGS_ROBOT = AUTH_FLAG_HELLO | AUTH_FLAG_STALE | AUTH_FLAG_BUSY
ERR_MAC = -7
ERR_REPLAY = -8
ERR_STALE = -9
ERR_BUSY = -10

p.ERROR_NAMES.setdefault(ERR_MAC, "unauthenticated")
p.ERROR_NAMES.setdefault(ERR_REPLAY, "replayed")
p.ERROR_NAMES.setdefault(ERR_STALE, "other_session")
p.ERROR_NAMES.setdefault(ERR_BUSY, "other_host_session")

_HEADER = struct.Struct("<BBBBBBQQQQ")
_ALLOWED_FLAGS = {SENDER_HOST: AUTH_FLAGS_HOST, SENDER_ROBOT: AUTH_FLAGS_ROBOT}


@dataclass(frozen=True)
class Header:
    """The authenticated header of a datagram (``snk_auth_hdr_t``)."""

    sender: int
    flags: int
    epoch: int
    session: int
    freshness: int
    echo: int


def mac(key: bytes, data: bytes) -> bytes:
    """HMAC-SHA256 of ``data`` truncated to 16 bytes."""
    return hmac.new(key, data, sha256).digest()[:AUTH_MAC_LEN]


def pack(key: bytes, hdr: Header, frames: list[p.Frame] | tuple[p.Frame, ...]) -> bytes:
    """An authenticated datagram of ``frames`` (at most 32). Raises FrameError."""
    u64 = (hdr.epoch, hdr.session, hdr.freshness, hdr.echo)
    if (len(frames) > p.UDP_MAX_FRAMES or hdr.freshness == 0
            or not all(0 <= v < 1 << 64 for v in u64)
            or hdr.flags & ~_ALLOWED_FLAGS.get(hdr.sender, 0)):
        raise p.FrameError(p.ERR_ARG, "count, flags or header field")
    body = bytearray(_HEADER.pack(p.UDP_MAGIC0, p.UDP_MAGIC1, UDP_VERSION_AUTH, len(frames),
                                  hdr.sender, hdr.flags, *u64))
    for f in frames:
        if not 1 <= len(f.data) <= p.MAX_LEN or not 0 <= f.can_id <= 0x7FF:
            raise p.FrameError(p.ERR_ARG, "bad frame")
        body += bytes((f.can_id & 0xFF, f.can_id >> 8, len(f.data))) + f.data
    return bytes(body) + mac(key, bytes(body))


def unpack(key: bytes, sender: int, buf: bytes | bytearray | memoryview
           ) -> tuple[list[p.Frame], Header]:
    """Check an authenticated datagram; returns ``(frames, header)``.

    The MAC is checked before anything else is parsed. Raises FrameError with
    ``ERR_FORMAT`` (also flags the sender may not set) or ``ERR_MAC`` (bad MAC, other
    sender, or a plain datagram). Frames are not yet CRC-checked; epoch, session,
    freshness and echo are not checked here.
    """
    buf = bytes(buf)
    n = len(buf)
    if n >= 3 and buf[:2] == bytes((p.UDP_MAGIC0, p.UDP_MAGIC1)) and buf[2] == p.UDP_VERSION:
        raise p.FrameError(ERR_MAC, "plain datagram")
    if (n < AUTH_HEADER_LEN + AUTH_MAC_LEN or n > AUTH_MAX_LEN or buf[0] != p.UDP_MAGIC0
            or buf[1] != p.UDP_MAGIC1 or buf[2] != UDP_VERSION_AUTH):
        raise p.FrameError(p.ERR_FORMAT, "header")
    body, tag = buf[:-AUTH_MAC_LEN], buf[-AUTH_MAC_LEN:]
    if not hmac.compare_digest(mac(key, body), tag) or buf[4] != sender:
        raise p.FrameError(ERR_MAC, "MAC or sender")
    _, _, _, count, snd, flags, epoch, session, fresh, echo = _HEADER.unpack_from(buf)
    if flags & ~_ALLOWED_FLAGS[sender]:
        raise p.FrameError(p.ERR_FORMAT, "flags")
    if count > p.UDP_MAX_FRAMES:
        raise p.FrameError(p.ERR_FORMAT, "count")
    plain = bytes((p.UDP_MAGIC0, p.UDP_MAGIC1, p.UDP_VERSION, count)) + body[AUTH_HEADER_LEN:]
    return p.udp_unpack(plain), Header(snd, flags, epoch, session, fresh, echo)


class HostSession:
    """Session state of the host's end of an authenticated link.

    The session id is drawn at random (so two host runs with one key are told apart)
    and the freshness counts up from 1 within it: a monotonic source that the wall
    clock cannot move. :meth:`hello` asks the robot for its epoch; :meth:`open` binds
    the session to the epoch of an answer that echoes one of our HELLOs.

    Parameters
    ----------
    key : bytes
        The 32-byte pre-shared key.
    takeover : bool
        Replace a host session the robot is serving (flag TAKEOVER) until the robot
        serves this one.

    Attributes
    ----------
    epoch : int
        The robot session this host session is bound to (0 = none yet).
    other_session : int
        Another host session the robot said it serves (from a HELLO answer), or 0.
    rebinds : int
        Times a HELLO answer carried a new epoch after the first (robot rebooted).
    hello_answers : int
        HELLO answers accepted.
    robot_stale, robot_busy : int
        Robot datagrams reporting that it refused our datagrams as expired, or as
        another session's.
    """

    def __init__(self, key: bytes, takeover: bool = False) -> None:
        if len(key) != AUTH_KEY_LEN:
            raise ValueError(f"key must be {AUTH_KEY_LEN} bytes, got {len(key)}")
        self.key = bytes(key)
        self.id = 0
        while self.id == 0:
            self.id = secrets.randbits(64)
        self.takeover = bool(takeover)
        self.tx = 0
        self.epoch = 0
        self.other_session = 0
        self.rebinds = 0
        self.robot_stale = 0
        self.robot_busy = 0
        self.hello_answers = 0
        self._robot_fresh = 0  # newest accepted robot freshness of the bound epoch
        self._hellos: list[int] = []  # freshness of HELLOs not answered yet (newest last)

    @property
    def bound(self) -> bool:
        """Whether a robot epoch is known (datagrams can be sealed)."""
        return self.epoch != 0

    def _next(self) -> int:
        self.tx += 1
        return self.tx

    def hello(self) -> bytes:
        """A HELLO asking the robot for its epoch (answered straight to the sender)."""
        fresh = self._next()
        self._hellos = [*self._hellos[-7:], fresh]
        flags = AUTH_FLAG_HELLO | (AUTH_FLAG_TAKEOVER if self.takeover else 0)
        return pack(self.key, Header(SENDER_HOST, flags, 0, self.id, fresh, 0), [])

    def seal(self, frames: list[p.Frame] | tuple[p.Frame, ...]) -> bytes:
        """Next host datagram carrying ``frames`` (needs a bound epoch)."""
        if not self.bound:
            raise RuntimeError("no robot session yet: send hello() and open() its answer")
        flags = AUTH_FLAG_TAKEOVER if self.takeover else 0
        return pack(self.key, Header(SENDER_HOST, flags, self.epoch, self.id, self._next(),
                                     self._robot_fresh), frames)

    def open(self, buf: bytes) -> list[p.Frame]:
        """Frames of an authentic, fresh robot datagram; raises FrameError otherwise."""
        frames, h = unpack(self.key, SENDER_ROBOT, buf)
        if h.flags & AUTH_FLAG_HELLO:
            if h.echo not in self._hellos or frames:
                raise p.FrameError(ERR_REPLAY, f"HELLO answer echoing {h.echo}")
            self._hellos.remove(h.echo)
            if h.epoch != self.epoch:
                if self.epoch:
                    self.rebinds += 1
                self.epoch = h.epoch
                self._robot_fresh = 0
            if h.freshness <= self._robot_fresh:
                raise p.FrameError(ERR_REPLAY, f"freshness {h.freshness}")
            self._robot_fresh = h.freshness
            self.other_session = h.session if h.session not in (0, self.id) else 0
            self.hello_answers += 1
            self.robot_stale += bool(h.flags & AUTH_FLAG_STALE)
            self.robot_busy += bool(h.flags & AUTH_FLAG_BUSY)
            return frames
        if not self.bound or h.epoch != self.epoch:
            raise p.FrameError(ERR_STALE, f"epoch {h.epoch:016x}")
        if h.session != self.id:
            raise p.FrameError(ERR_BUSY, f"serves host session {h.session:016x}")
        if h.freshness <= self._robot_fresh or h.echo > self.tx:
            raise p.FrameError(ERR_REPLAY, f"freshness {h.freshness} echo {h.echo}")
        self._robot_fresh = h.freshness
        self.takeover = False  # the robot serves us now
        self.robot_stale += bool(h.flags & AUTH_FLAG_STALE)
        self.robot_busy += bool(h.flags & AUTH_FLAG_BUSY)
        return frames


def new_key() -> bytes:
    """A new 256-bit key from the OS's CSPRNG."""
    return secrets.token_bytes(AUTH_KEY_LEN)


def key_text(key: bytes) -> str:
    """The key file's content."""
    return ("# snake robot link key: HMAC-SHA256, 256 bit (snake keygen). Keep it secret.\n"
            f"{key.hex()}\n")


def write_key(path: str | os.PathLike, key: bytes) -> None:
    """Write a key file with mode 0600 (created so, never world-readable on the way)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="ascii") as fh:
        fh.write(key_text(key))


_NOT_A_KEY = "not a key file (expected one line of 64 hex digits, not all zero)"
_HEX = frozenset("0123456789abcdefABCDEF")


def parse_key_text(data: bytes) -> bytes:
    """The key in a key file's bytes (``snk_auth_key_file_parse``'s rules); ValueError."""
    if len(data) > KEY_FILE_MAX or any(not (c in b"\t\r\n" or 0x20 <= c < 0x7F) for c in data):
        raise ValueError(_NOT_A_KEY)
    keys = []
    for line in data.decode("ascii").split("\n"):
        line = line.strip(" \t\r")
        if line and not line.startswith("#"):
            keys.append(line)
    if len(keys) != 1 or len(keys[0]) != 2 * AUTH_KEY_LEN or not set(keys[0]) <= _HEX:
        raise ValueError(_NOT_A_KEY)
    key = bytes.fromhex(keys[0])
    if not any(key):
        raise ValueError(_NOT_A_KEY)
    return key


def load_key(path: str | os.PathLike) -> bytes:
    """Read a key file; ValueError with one line on anything unexpected.

    The file is opened first and checked on the open descriptor (no race with a
    swapped path): a regular file of this user, no access for group or others.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as err:
        raise ValueError(f"{path}: {err.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{path}: not a regular file")
        if st.st_uid != os.geteuid():
            raise ValueError(f"{path}: key file owned by another user")
        if stat.S_IMODE(st.st_mode) & 0o077:
            raise ValueError(f"{path}: key file readable by others (chmod 600 {path})")
        if st.st_size > KEY_FILE_MAX:
            raise ValueError(f"{path}: too large for a key file")
        data = os.read(fd, KEY_FILE_MAX + 1)
    finally:
        os.close(fd)
    try:
        return parse_key_text(data)
    except ValueError:
        raise ValueError(f"{path}: {_NOT_A_KEY}") from None


def provisioning_snippet(key: bytes) -> str:
    """How to put ``key`` on the head ESP32 (menuconfig / sdkconfig or NVS)."""
    return (
        "# sdkconfig (idf.py menuconfig -> snake -> Link key), head node only:\n"
        f'CONFIG_SNAKE_LINK_KEY="{key.hex()}"\n'
        "# or NVS (takes precedence): nvs_partition_gen.py CSV, namespace 'snake', key 'psk'\n"
        "key,type,encoding,value\n"
        "snake,namespace,,\n"
        f"psk,data,hex2bin,{key.hex()}\n"
    )
