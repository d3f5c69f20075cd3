"""Host side of the snake wire protocol (mirror of ``firmware/common/protocol.h``).

The C header is the single definition; every constant here is checked against it
by ``tests/python/test_hw_protocol.py`` and both implementations decode the same
golden vectors (``firmware/common/golden_frames.txt``). Frames are classic-CAN
sized: an 11-bit id and 1..8 payload bytes whose last byte is a CRC-8/AUTOSAR over
``id_lo, id_hi, len, data[:-1]``. Integers only on the wire (little-endian).

Decoding never raises on bad input from the wire: :func:`decode` raises
:class:`FrameError` (a ``ValueError``) with a reason code, which callers count.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

# ---- geometry ----
NUM_LINKS = 4
NUM_BODIES = 5
NUM_SENSORS = 12
SENSORS_PER_SIDE = 6

# ---- identifiers ----
ID_ESTOP = 0x000
ID_VALVE_CMD = 0x010
ID_SENSOR_CONFIG = 0x020
ID_VALVE_STATE = 0x090
ID_SENSOR_BASE = 0x100
ID_STATUS_BASE = 0x180

# ---- lengths ----
LEN_ESTOP = 3
LEN_VALVE = 8
LEN_SENSOR_CONFIG = 7
LEN_SENSOR_DATA = 8
LEN_STATUS = 8
MAX_LEN = 8

DUTY_MAX = 1000
SENSOR_SEQ_MOD = 32
CONFIG_TARGET_ALL = 0xFF

SENSOR_FLAG_SATURATED = 0x20
SENSOR_FLAG_STALE = 0x40
SENSOR_FLAG_FAULT = 0x80
_SENSOR_FLAGS = SENSOR_FLAG_SATURATED | SENSOR_FLAG_STALE | SENSOR_FLAG_FAULT

STATUS_SAFE = 0x01
STATUS_WDT_TRIPPED = 0x02
STATUS_ESTOP = 0x04
STATUS_BUS_OFF = 0x08
STATUS_SENSOR_FAULT = 0x10
STATUS_CONFIG_REJECTED = 0x20
STATUS_BUS_PASSIVE = 0x40
#: STATUS flag bits that must be zero.
STATUS_RESERVED = 0x80

UDP_PORT = 9750
UDP_MAGIC0 = 0x53
UDP_MAGIC1 = 0x4B
UDP_VERSION = 2
UDP_HEADER_LEN = 4
UDP_MAX_FRAMES = 32
UDP_MAX_LEN = UDP_HEADER_LEN + UDP_MAX_FRAMES * (3 + MAX_LEN)

CRC8_POLY = 0x2F
CRC8_INIT = 0xFF
CRC8_XOROUT = 0xFF

OK = 0
ERR_ID = -1
ERR_LEN = -2
ERR_CRC = -3
ERR_RANGE = -4
ERR_ARG = -5
ERR_FORMAT = -6

ERROR_NAMES = {
    ERR_ID: "unknown_id",
    ERR_LEN: "bad_length",
    ERR_CRC: "bad_crc",
    ERR_RANGE: "out_of_range",
    ERR_ARG: "bad_argument",
    ERR_FORMAT: "bad_datagram",
}


class FrameError(ValueError):
    """A frame or datagram was rejected; ``code`` is one of the ``ERR_*`` values."""

    def __init__(self, code: int, detail: str = "") -> None:
        super().__init__(f"{ERROR_NAMES.get(code, code)}{': ' + detail if detail else ''}")
        self.code = code


def _make_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = ((c << 1) ^ CRC8_POLY) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return tuple(table)


_CRC_TABLE = _make_table()


def crc8(data: bytes | bytearray | memoryview, init: int = CRC8_INIT) -> int:
    """CRC-8/AUTOSAR (poly 0x2F, init 0xFF, xorout 0xFF) of ``data``."""
    crc = init
    table = _CRC_TABLE
    for b in data:
        crc = table[crc ^ b]
    return crc ^ CRC8_XOROUT


def frame_crc(can_id: int, payload_wo_crc: bytes | bytearray) -> int:
    """End-to-end CRC of a frame whose payload (CRC excluded) is ``payload_wo_crc``."""
    n = len(payload_wo_crc) + 1
    return crc8(bytes((can_id & 0xFF, can_id >> 8, n)) + bytes(payload_wo_crc))


@dataclass(frozen=True)
class Frame:
    """A raw frame: 11-bit identifier and 1..8 payload bytes (CRC included)."""

    can_id: int
    data: bytes


@dataclass(frozen=True)
class Estop:
    """Emergency stop: ``engage`` 1 latches the safe state, 0 releases it."""

    engage: int
    seq: int


@dataclass(frozen=True)
class ValveCommand:
    """Valve command (host -> head). ``duty`` per link in per-mille, + = left chamber."""

    duty: tuple[int, int, int, int]
    seq: int


@dataclass(frozen=True)
class ValveState:
    """Duty actually applied by the head after clamping / safe state (per-mille)."""

    duty: tuple[int, int, int, int]
    seq: int


@dataclass(frozen=True)
class SensorConfig:
    """MLX90393 configuration for one body (1..5) or all (``CONFIG_TARGET_ALL``)."""

    target: int
    gain_sel: int
    hallconf: int
    res_x: int
    res_y: int
    res_z: int
    osr: int
    osr2: int
    dig_filt: int
    burst_data_rate: int
    seq: int


@dataclass(frozen=True)
class SensorData:
    """One sensor sample: signed raw counts (zero field = 0) and 5-bit sequence.

    ``SENSOR_FLAG_SATURATED``: an axis was beyond the chip's usable range and
    reads the range limit; the sample is not a valid field measurement.
    """

    sensor: int
    x: int
    y: int
    z: int
    seq: int
    flags: int = 0

    @property
    def fault(self) -> bool:
        """True when the node reported the sensor as failed."""
        return bool(self.flags & SENSOR_FLAG_FAULT)

    @property
    def saturated(self) -> bool:
        """True when an axis was beyond the chip's usable range."""
        return bool(self.flags & SENSOR_FLAG_SATURATED)


@dataclass(frozen=True)
class Status:
    """Heartbeat of body ``body`` (1 = head).

    ``last_cmd_seq`` (byte 1) is the last accepted VALVE_CMD seq on the head and
    the active sensor configuration's fingerprint (:func:`sensor_config_fingerprint`)
    on the sensor nodes (bodies 2..5).
    """

    body: int
    flags: int
    last_cmd_seq: int
    bad_frames: int
    err_count: int
    seq: int


Message = Estop | ValveCommand | ValveState | SensorConfig | SensorData | Status

_U16X3 = struct.Struct("<hhhB")
_STATUS = struct.Struct("<BBHHB")


def _finish(can_id: int, body: bytes) -> Frame:
    return Frame(can_id, body + bytes((frame_crc(can_id, body),)))


def _pack_duty(duty: tuple[int, ...]) -> bytes:
    if len(duty) != NUM_LINKS:
        raise FrameError(ERR_ARG, "need 4 duties")
    packed = 0
    for i, d in enumerate(duty):
        d = int(d)
        if not -DUTY_MAX <= d <= DUTY_MAX:
            raise FrameError(ERR_ARG, f"duty {d} outside ±{DUTY_MAX}")
        packed |= (d & 0xFFF) << (12 * i)
    return packed.to_bytes(6, "little")


def _check_u8(name: str, v: int, hi: int = 255) -> int:
    if not 0 <= v <= hi:
        raise FrameError(ERR_ARG, f"{name}={v} outside 0..{hi}")
    return v


def encode(msg: Message) -> Frame:
    """Encode a message into a frame (CRC appended). Raises FrameError(ERR_ARG)."""
    if isinstance(msg, ValveCommand | ValveState):
        cid = ID_VALVE_CMD if isinstance(msg, ValveCommand) else ID_VALVE_STATE
        return _finish(cid, _pack_duty(msg.duty) + bytes((_check_u8("seq", msg.seq),)))
    if isinstance(msg, SensorData):
        _check_u8("sensor", msg.sensor, NUM_SENSORS - 1)
        _check_u8("seq", msg.seq, SENSOR_SEQ_MOD - 1)
        if msg.flags & ~_SENSOR_FLAGS:
            raise FrameError(ERR_ARG, "bad flags")
        for v in (msg.x, msg.y, msg.z):
            if not -32768 <= v <= 32767:
                raise FrameError(ERR_ARG, f"count {v} not int16")
        body = _U16X3.pack(msg.x, msg.y, msg.z, msg.seq | msg.flags)
        return _finish(ID_SENSOR_BASE + msg.sensor, body)
    if isinstance(msg, Status):
        if not 1 <= msg.body <= NUM_BODIES or msg.flags & STATUS_RESERVED or not 0 <= msg.flags:
            raise FrameError(ERR_ARG, "bad body/flags")
        for name in ("bad_frames", "err_count"):
            if not 0 <= getattr(msg, name) <= 0xFFFF:
                raise FrameError(ERR_ARG, f"{name} not u16")
        _check_u8("seq", msg.seq)
        _check_u8("last_cmd_seq", msg.last_cmd_seq)
        body = _STATUS.pack(msg.flags, msg.last_cmd_seq, msg.bad_frames, msg.err_count, msg.seq)
        return _finish(ID_STATUS_BASE + msg.body, body)
    if isinstance(msg, Estop):
        _check_u8("engage", msg.engage, 1)
        return _finish(ID_ESTOP, bytes((msg.engage, _check_u8("seq", msg.seq))))
    if isinstance(msg, SensorConfig):
        if not (msg.target == CONFIG_TARGET_ALL or 1 <= msg.target <= NUM_BODIES):
            raise FrameError(ERR_ARG, "bad target")
        for name, hi in _CONFIG_LIMITS:
            _check_u8(name, getattr(msg, name), hi)
        body = bytes((msg.target, *_config_fields(msg), _check_u8("seq", msg.seq)))
        return _finish(ID_SENSOR_CONFIG, body)
    raise FrameError(ERR_ARG, f"not a message: {type(msg).__name__}")


def _config_fields(msg: SensorConfig) -> bytes:
    """SENSOR_CONFIG bytes b1..b4: the register fields."""
    return bytes((
        msg.gain_sel | msg.hallconf << 4,
        msg.res_x | msg.res_y << 2 | msg.res_z << 4,
        msg.osr | msg.osr2 << 2 | msg.dig_filt << 4,
        msg.burst_data_rate,
    ))


def sensor_config_fingerprint(msg: SensorConfig) -> int:
    """CRC-8 of SENSOR_CONFIG bytes b1..b4, as a sensor node reports it in STATUS b1.

    Mirrors ``snk_sensor_config_fingerprint`` (target and seq are not part of it).
    """
    for name, hi in _CONFIG_LIMITS:
        _check_u8(name, getattr(msg, name), hi)
    return crc8(_config_fields(msg))


_CONFIG_LIMITS = (
    ("gain_sel", 7),
    ("hallconf", 15),
    ("res_x", 3),
    ("res_y", 3),
    ("res_z", 3),
    ("osr", 3),
    ("osr2", 3),
    ("dig_filt", 7),
    ("burst_data_rate", 63),
)


def _expected(can_id: int) -> tuple[str, int]:
    if can_id == ID_VALVE_CMD:
        return "valve_cmd", LEN_VALVE
    if ID_SENSOR_BASE <= can_id < ID_SENSOR_BASE + NUM_SENSORS:
        return "sensor_data", LEN_SENSOR_DATA
    if ID_STATUS_BASE + 1 <= can_id <= ID_STATUS_BASE + NUM_BODIES:
        return "status", LEN_STATUS
    if can_id == ID_VALVE_STATE:
        return "valve_state", LEN_VALVE
    if can_id == ID_ESTOP:
        return "estop", LEN_ESTOP
    if can_id == ID_SENSOR_CONFIG:
        return "sensor_config", LEN_SENSOR_CONFIG
    raise FrameError(ERR_ID, f"id 0x{can_id:03x}")


def _unpack_duty(d: bytes) -> tuple[int, int, int, int]:
    packed = int.from_bytes(d[:6], "little")
    out = []
    for i in range(NUM_LINKS):
        v = (packed >> (12 * i)) & 0xFFF
        if v & 0x800:
            v -= 4096
        if not -DUTY_MAX <= v <= DUTY_MAX:
            raise FrameError(ERR_RANGE, f"duty {v}")
        out.append(v)
    return (out[0], out[1], out[2], out[3])


def decode(can_id: int, data: bytes | bytearray | memoryview) -> Message:
    """Decode one frame. Raises :class:`FrameError` for anything not a valid frame."""
    kind, n = _expected(can_id)
    data = bytes(data)
    if len(data) != n:
        raise FrameError(ERR_LEN, f"{kind} len {len(data)} != {n}")
    if frame_crc(can_id, data[:-1]) != data[-1]:
        raise FrameError(ERR_CRC, kind)
    if kind == "sensor_data":
        x, y, z, b6 = _U16X3.unpack_from(data)
        return SensorData(can_id - ID_SENSOR_BASE, x, y, z, b6 & (SENSOR_SEQ_MOD - 1),
                          b6 & _SENSOR_FLAGS)
    if kind == "valve_cmd":
        return ValveCommand(_unpack_duty(data), data[6])
    if kind == "valve_state":
        return ValveState(_unpack_duty(data), data[6])
    if kind == "status":
        flags, last, bad, err, seq = _STATUS.unpack_from(data)
        if flags & STATUS_RESERVED:
            raise FrameError(ERR_RANGE, "status flags")
        return Status(can_id - ID_STATUS_BASE, flags, last, bad, err, seq)
    if kind == "estop":
        if data[0] > 1:
            raise FrameError(ERR_RANGE, "estop engage")
        return Estop(data[0], data[1])
    # sensor_config
    b1, b2, b3 = data[1], data[2], data[3]
    if b1 & 0x08 or b2 & 0xC0 or b3 & 0x80:
        raise FrameError(ERR_RANGE, "reserved bits")
    target = data[0]
    if not (target == CONFIG_TARGET_ALL or 1 <= target <= NUM_BODIES) or data[4] > 63:
        raise FrameError(ERR_RANGE, "config target/rate")
    return SensorConfig(
        target=target,
        gain_sel=b1 & 7,
        hallconf=b1 >> 4,
        res_x=b2 & 3,
        res_y=(b2 >> 2) & 3,
        res_z=(b2 >> 4) & 3,
        osr=b3 & 3,
        osr2=(b3 >> 2) & 3,
        dig_filt=(b3 >> 4) & 7,
        burst_data_rate=data[4],
        seq=data[5],
    )


def decode_frame(frame: Frame) -> Message:
    """Decode a :class:`Frame`."""
    return decode(frame.can_id, frame.data)


def udp_pack(frames: list[Frame] | tuple[Frame, ...]) -> bytes:
    """Pack frames into one UDP datagram (header ``'SK' version count`` + records)."""
    if len(frames) > UDP_MAX_FRAMES:
        raise FrameError(ERR_ARG, "too many frames")
    out = bytearray((UDP_MAGIC0, UDP_MAGIC1, UDP_VERSION, len(frames)))
    for f in frames:
        if not 1 <= len(f.data) <= MAX_LEN or not 0 <= f.can_id <= 0x7FF:
            raise FrameError(ERR_ARG, "bad frame")
        out += bytes((f.can_id & 0xFF, f.can_id >> 8, len(f.data)))
        out += f.data
    return bytes(out)


def udp_unpack(buf: bytes | bytearray | memoryview) -> list[Frame]:
    """Split a datagram into raw frames (not yet CRC-checked). Raises FrameError."""
    buf = bytes(buf)
    n = len(buf)
    if n < UDP_HEADER_LEN or buf[0] != UDP_MAGIC0 or buf[1] != UDP_MAGIC1 or buf[2] != UDP_VERSION:
        raise FrameError(ERR_FORMAT, "header")
    count = buf[3]
    if count > UDP_MAX_FRAMES:
        raise FrameError(ERR_FORMAT, "count")
    pos = UDP_HEADER_LEN
    frames = []
    for _ in range(count):
        if pos + 3 > n:
            raise FrameError(ERR_FORMAT, "truncated")
        can_id = buf[pos] | buf[pos + 1] << 8
        ln = buf[pos + 2]
        pos += 3
        if can_id > 0x7FF or not 1 <= ln <= MAX_LEN or pos + ln > n:
            raise FrameError(ERR_FORMAT, "record")
        frames.append(Frame(can_id, buf[pos : pos + ln]))
        pos += ln
    if pos != n:
        raise FrameError(ERR_FORMAT, "trailing bytes")
    return frames


def seq_advances(last: int, seq: int) -> bool:
    """8-bit sequence counter advancing: ``(seq - last) mod 256`` in 1..127."""
    return 1 <= ((seq - last) & 0xFF) <= 127


def sensor_index(side: int, pos: int) -> int:
    """Sensor index for ``side`` (0 left, 1 right) and ``pos`` 0..5 (B1s1, B1s2, B2..B5)."""
    if side not in (0, 1) or not 0 <= pos < SENSORS_PER_SIDE:
        raise ValueError("side in {0,1}, pos in 0..5")
    return side * SENSORS_PER_SIDE + pos
