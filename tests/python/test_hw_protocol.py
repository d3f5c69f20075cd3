"""Python protocol codec against the C header, the golden vectors and the DBC file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from snake.hw import protocol as p

ROOT = Path(__file__).resolve().parents[2]
HEADER = ROOT / "firmware" / "common" / "protocol.h"
GOLDEN = ROOT / "firmware" / "common" / "golden_frames.txt"
DBC = ROOT / "firmware" / "common" / "snake.dbc"


def _header_constants() -> dict[str, int]:
    text = HEADER.read_text()
    consts: dict[str, int] = {}
    for name, value in re.findall(r"^#define (SNK_\w+) (\(?-?\w+\)?)", text, re.M):
        value = value.strip("()")
        try:
            consts[name] = int(value, 0)
        except ValueError:
            continue  # derived expressions (SNK_UDP_MAX_LEN) are checked below
    return consts


def _golden() -> tuple[list, list, list]:
    crc, ok, reject = [], [], []
    for line in GOLDEN.read_text().splitlines():
        parts = line.split("#")[0].split()
        if not parts:
            continue
        if parts[0] == "crc8":
            crc.append((bytes.fromhex(parts[1]), int(parts[2], 16)))
        elif parts[0] == "ok":
            fields = dict(kv.split("=") for kv in parts[4:])
            ok.append((parts[1], int(parts[2], 16), bytes.fromhex(parts[3]),
                       {k: int(v) for k, v in fields.items()}))
        elif parts[0] == "reject":
            reject.append((int(parts[1], 16), bytes.fromhex(parts[2]), int(parts[3])))
        else:
            raise AssertionError(f"unknown golden line {line!r}")
    return crc, ok, reject


def _fields(msg: p.Message) -> dict[str, int]:
    out = {}
    for k, v in msg.__dict__.items():
        if k == "duty":
            out.update({f"duty{i}": d for i, d in enumerate(v)})
        else:
            out[k] = v
    return out


KINDS = {
    "estop": p.Estop,
    "valve_cmd": p.ValveCommand,
    "valve_state": p.ValveState,
    "sensor_config": p.SensorConfig,
    "sensor_data": p.SensorData,
    "status": p.Status,
}


def test_every_header_constant_matches_the_python_mirror():
    consts = _header_constants()
    assert len(consts) >= 40  # 42 today; guards against the regex silently matching nothing
    for name, value in consts.items():
        py_name = name[len("SNK_") :]
        assert hasattr(p, py_name), f"{name} missing in snake.hw.protocol"
        assert getattr(p, py_name) == value, name
    assert p.UDP_MAX_LEN == p.UDP_HEADER_LEN + p.UDP_MAX_FRAMES * (3 + p.MAX_LEN)


def test_crc_catalogue_value_and_golden_crcs():
    assert p.crc8(b"123456789") == 0xDF  # CRC-8/AUTOSAR check value
    crc, _, _ = _golden()
    assert len(crc) >= 3
    for data, value in crc:
        assert p.crc8(data) == value


def test_golden_frames_decode_and_reencode_bit_exactly():
    _, ok, _ = _golden()
    assert len(ok) >= 15
    for kind, can_id, data, fields in ok:
        msg = p.decode(can_id, data)
        assert isinstance(msg, KINDS[kind])
        assert _fields(msg) == fields
        assert p.encode(msg) == p.Frame(can_id, data)


def test_golden_rejects_give_the_documented_code():
    _, _, reject = _golden()
    assert len(reject) >= 10
    for can_id, data, code in reject:
        with pytest.raises(p.FrameError) as err:
            p.decode(can_id, data)
        assert err.value.code == code


def test_every_single_bit_error_is_rejected():
    _, ok, _ = _golden()
    flips = 0
    for _, can_id, data, _ in ok:
        for bit in range(11):
            with pytest.raises(p.FrameError):
                p.decode(can_id ^ (1 << bit), data)
            flips += 1
        for bit in range(8 * len(data)):
            bad = bytearray(data)
            bad[bit // 8] ^= 1 << (bit % 8)
            with pytest.raises(p.FrameError) as err:
                p.decode(can_id, bytes(bad))
            assert err.value.code == p.ERR_CRC
            flips += 1
        # length errors: dropping or adding a byte
        for bad in (data[:-1], data + b"\0"):
            with pytest.raises(p.FrameError):
                p.decode(can_id, bad)
    assert flips > 1000


def test_every_single_bit_error_in_a_datagram_is_detected():
    _, ok, _ = _golden()
    frames = [p.Frame(cid, data) for _, cid, data, _ in ok]
    dgram = p.udp_pack(frames)
    for bit in range(8 * len(dgram)):
        bad = bytearray(dgram)
        bad[bit // 8] ^= 1 << (bit % 8)
        try:
            got = p.udp_unpack(bytes(bad))
        except p.FrameError:
            continue
        valid = 0
        for f in got:
            try:
                p.decode_frame(f)
                valid += 1
            except p.FrameError:
                pass
        assert valid < len(frames), f"bit {bit} went unnoticed"


def test_encoders_reject_out_of_range_values():
    with pytest.raises(p.FrameError):
        p.encode(p.ValveCommand((1001, 0, 0, 0), 0))
    with pytest.raises(p.FrameError):
        p.encode(p.SensorData(12, 0, 0, 0, 0))
    with pytest.raises(p.FrameError):
        p.encode(p.SensorData(0, 40000, 0, 0, 0))
    with pytest.raises(p.FrameError):
        p.encode(p.SensorData(0, 0, 0, 0, 64))
    with pytest.raises(p.FrameError):
        p.encode(p.Status(0, 0, 0, 0, 0, 0))
    with pytest.raises(p.FrameError):
        p.encode(p.SensorConfig(1, 8, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    with pytest.raises(p.FrameError):
        p.udp_pack([p.Frame(1, b"")])


def test_sequence_window_and_sensor_order():
    assert p.seq_advances(255, 0)
    assert p.seq_advances(10, 137)
    assert not p.seq_advances(10, 138)
    assert not p.seq_advances(5, 5)
    assert p.sensor_index(0, 0) == 0
    assert p.sensor_index(1, 5) == 11
    assert p.SENSORS_PER_SIDE * 2 == p.NUM_SENSORS


def test_dbc_matches_the_header_and_decodes_the_golden_frames():
    cantools = pytest.importorskip("cantools")  # in the test extra; skip only if absent
    db = cantools.database.load_file(str(DBC))
    ids = {m.frame_id: m for m in db.messages}
    expected = {
        p.ID_ESTOP: p.LEN_ESTOP,
        p.ID_VALVE_CMD: p.LEN_VALVE,
        p.ID_SENSOR_CONFIG: p.LEN_SENSOR_CONFIG,
        p.ID_VALVE_STATE: p.LEN_VALVE,
        **{p.ID_SENSOR_BASE + i: p.LEN_SENSOR_DATA for i in range(p.NUM_SENSORS)},
        **{p.ID_STATUS_BASE + b: p.LEN_STATUS for b in range(1, p.NUM_BODIES + 1)},
    }
    assert set(ids) == set(expected)
    for can_id, length in expected.items():
        assert ids[can_id].length == length, hex(can_id)
    _, ok, _ = _golden()
    for _kind, can_id, data, fields in ok:
        decoded = db.decode_message(can_id, data)
        assert decoded["crc"] == data[-1]
        if "stale" in decoded:  # the DBC splits SENSOR_DATA flags into two 1-bit signals
            flags = (decoded["stale"] * p.SENSOR_FLAG_STALE + decoded["fault"] * p.SENSOR_FLAG_FAULT
                     + decoded["saturated"] * p.SENSOR_FLAG_SATURATED)
            assert flags == fields["flags"]
        for name, value in fields.items():
            if name == "flags" and "stale" in decoded:
                continue
            if name in ("sensor", "body"):  # carried by the identifier, not a signal
                continue
            assert decoded[name] == value, (hex(can_id), name)
        # and the DBC encodes the same bytes from the same signal values
        assert db.encode_message(can_id, decoded) == data


def test_status_carries_the_bus_passive_flag_and_rejects_the_reserved_bit():
    """0x40 = CAN error-passive seen since boot; 0x80 stays reserved (golden: rejected)."""
    msg = p.Status(3, p.STATUS_BUS_PASSIVE | p.STATUS_BUS_OFF, 7, 1, 2, 9)
    frame = p.encode(msg)
    assert p.decode(frame.can_id, frame.data) == msg
    with pytest.raises(ValueError):
        p.encode(p.Status(3, p.STATUS_RESERVED, 7, 1, 2, 9))
