"""Authenticated UDP datagrams (AUTOSAR SecOC pattern), host side.

Mirror of ``firmware/common/secoc.h`` (the one definition; every ``SNK_`` constant
there is checked against this module by ``tests/python/test_hw_secoc.py`` and both
implementations check ``firmware/common/golden_secoc.txt``). A datagram is::

    'S' 'K' UDP_VERSION_AUTH count | sender | freshness u64 | echo u64 | records | MAC[16]

with MAC = HMAC-SHA256(psk, everything before it) truncated to 16 bytes and a 256-bit
pre-shared key. The host sends with ``SENDER_HOST`` and a freshness that starts at
the wall clock in microseconds (so it keeps increasing across runs with the same key)
and grows by one per datagram; it accepts robot datagrams only with a valid MAC,
``SENDER_ROBOT``, an ``echo`` (the highest host freshness the robot accepted) from
this session, and ``(echo, freshness)`` strictly increasing.

Key files (``snake keygen``) hold ``#`` comment lines and one line of 64 hex digits;
they must not be readable by group or others.
"""

from __future__ import annotations

import hmac
import os
import secrets
import stat
import struct
import time
from hashlib import sha256
from pathlib import Path

from snake.hw import protocol as p

UDP_VERSION_AUTH = 3
SENDER_HOST = 0x01
SENDER_ROBOT = 0x02
AUTH_HEADER_LEN = 21
AUTH_MAC_LEN = 16
AUTH_KEY_LEN = 32
AUTH_WINDOW = 64
AUTH_MAX_LEN = AUTH_HEADER_LEN + p.UDP_MAX_FRAMES * (3 + p.MAX_LEN) + AUTH_MAC_LEN
ERR_MAC = -7
ERR_REPLAY = -8

p.ERROR_NAMES.setdefault(ERR_MAC, "unauthenticated")
p.ERROR_NAMES.setdefault(ERR_REPLAY, "replayed")

_HEADER = struct.Struct("<BBBBBQQ")


def mac(key: bytes, data: bytes) -> bytes:
    """HMAC-SHA256 of ``data`` truncated to 16 bytes."""
    return hmac.new(key, data, sha256).digest()[:AUTH_MAC_LEN]


def pack(key: bytes, sender: int, freshness: int, echo: int,
         frames: list[p.Frame] | tuple[p.Frame, ...]) -> bytes:
    """An authenticated datagram of ``frames`` (at most 32). Raises FrameError."""
    if len(frames) > p.UDP_MAX_FRAMES or not 0 < freshness < 1 << 64 or not 0 <= echo < 1 << 64:
        raise p.FrameError(p.ERR_ARG, "count or freshness")
    body = bytearray(_HEADER.pack(p.UDP_MAGIC0, p.UDP_MAGIC1, UDP_VERSION_AUTH, len(frames),
                                  sender, freshness, echo))
    for f in frames:
        if not 1 <= len(f.data) <= p.MAX_LEN or not 0 <= f.can_id <= 0x7FF:
            raise p.FrameError(p.ERR_ARG, "bad frame")
        body += bytes((f.can_id & 0xFF, f.can_id >> 8, len(f.data))) + f.data
    return bytes(body) + mac(key, bytes(body))


def unpack(key: bytes, sender: int, buf: bytes | bytearray | memoryview
           ) -> tuple[list[p.Frame], int, int]:
    """Check an authenticated datagram; returns ``(frames, freshness, echo)``.

    The MAC is checked before anything else is parsed. Raises FrameError with
    ``ERR_FORMAT`` or ``ERR_MAC`` (bad MAC, other sender, or a plain datagram).
    Frames are not yet CRC-checked; the freshness is not checked here.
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
    _, _, _, count, _, freshness, echo = _HEADER.unpack_from(buf)
    if count > p.UDP_MAX_FRAMES:
        raise p.FrameError(p.ERR_FORMAT, "count")
    plain = bytes((p.UDP_MAGIC0, p.UDP_MAGIC1, p.UDP_VERSION, count)) + body[AUTH_HEADER_LEN:]
    return p.udp_unpack(plain), freshness, echo


class HostSession:
    """Freshness state of the host's end of an authenticated link.

    Parameters
    ----------
    key : bytes
        The 32-byte pre-shared key.
    start : int, optional
        First freshness value (default: wall clock in microseconds, so a new run
        never reuses an old run's values; the robot's window refuses those).
    """

    def __init__(self, key: bytes, start: int | None = None) -> None:
        if len(key) != AUTH_KEY_LEN:
            raise ValueError(f"key must be {AUTH_KEY_LEN} bytes, got {len(key)}")
        self.key = bytes(key)
        self.first = int(time.time_ns() // 1000 if start is None else start)
        self.tx = self.first - 1
        self._rx = (0, 0)  # (echo, freshness) of the last accepted robot datagram

    def seal(self, frames: list[p.Frame] | tuple[p.Frame, ...]) -> bytes:
        """Next host datagram carrying ``frames``."""
        self.tx += 1
        return pack(self.key, SENDER_HOST, self.tx, 0, frames)

    def open(self, buf: bytes) -> list[p.Frame]:
        """Frames of an authentic, fresh robot datagram; raises FrameError otherwise."""
        frames, fresh, echo = unpack(self.key, SENDER_ROBOT, buf)
        # the robot's data must answer this session and be newer than the last
        if not self.first <= echo <= self.tx or (echo, fresh) <= self._rx:
            raise p.FrameError(ERR_REPLAY, f"echo {echo} freshness {fresh}")
        self._rx = (echo, fresh)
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


def load_key(path: str | os.PathLike) -> bytes:
    """Read a key file; ValueError with one line on anything unexpected."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        if stat.S_IMODE(mode) & 0o077:
            raise ValueError(f"{path}: key file readable by others (chmod 600 {path})")
        if path.stat().st_size > 4096:
            raise ValueError(f"{path}: too large for a key file")
        text = path.read_text(encoding="ascii")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a key file (expected one line of 64 hex digits)") from None
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if len(lines) != 1 or len(lines[0]) != 2 * AUTH_KEY_LEN:
        raise ValueError(f"{path}: not a key file (expected one line of 64 hex digits)")
    try:
        return bytes.fromhex(lines[0])
    except ValueError:
        raise ValueError(f"{path}: not a key file (expected one line of 64 hex digits)") from None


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
