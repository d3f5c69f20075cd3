"""Batched SENSOR_DATA codec against the per-frame reference codec and the golden vectors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from snake.hw import protocol as p

GOLDEN = Path(__file__).resolve().parents[2] / "firmware" / "common" / "golden_frames.txt"


def _golden_sensor_frames():
    ok, reject = [], []
    for line in GOLDEN.read_text().splitlines():
        parts = line.split("#")[0].split()
        if parts and parts[0] == "ok" and parts[1] == "sensor_data":
            fields = {k: int(v) for k, v in (kv.split("=") for kv in parts[4:])}
            ok.append((int(parts[2], 16), bytes.fromhex(parts[3]), fields))
        elif parts and parts[0] == "reject":
            reject.append((int(parts[1], 16), bytes.fromhex(parts[2])))
    return ok, reject


def _pad(frames):
    ids = np.array([c for c, _ in frames])
    lens = np.array([len(d) for _, d in frames])
    data = np.zeros((len(frames), 8), np.uint8)
    for i, (_, d) in enumerate(frames):
        data[i, : min(8, len(d))] = np.frombuffer(d[:8], np.uint8)
    return ids, data, lens


def test_golden_sensor_frames_encode_and_decode_identically():
    ok, _ = _golden_sensor_frames()
    assert len(ok) >= 2
    f = [o[2] for o in ok]
    ids, data = p.encode_sensor_batch([x["sensor"] for x in f],
                                      [[x["x"], x["y"], x["z"]] for x in f],
                                      [x["seq"] for x in f], [x["flags"] for x in f])
    for i, (cid, raw, _) in enumerate(ok):
        assert ids[i] == cid and data[i].tobytes() == raw
    out = p.decode_sensor_batch(ids, data)
    assert np.all(out["error"] == p.OK)
    for i, x in enumerate(f):
        assert (out["sensor"][i], *out["xyz"][i], out["seq"][i], out["flags"][i]) == (
            x["sensor"], x["x"], x["y"], x["z"], x["seq"], x["flags"])


def test_rejections_match_the_reference_decoder():
    _, reject = _golden_sensor_frames()
    rng = np.random.default_rng(4)
    # golden rejects plus every single-bit flip of random valid sensor frames
    frames = list(reject)
    for _ in range(20):
        good = p.encode(p.SensorData(int(rng.integers(12)), *map(int, rng.integers(-999, 999, 3)),
                                     int(rng.integers(p.SENSOR_SEQ_MOD))))
        for bit in range(64):
            d = bytearray(good.data)
            d[bit // 8] ^= 1 << (bit % 8)
            frames.append((good.can_id, bytes(d)))
    ids, data, lens = _pad(frames)
    out = p.decode_sensor_batch(ids, data, lens)
    n_checked = 0
    for i, (cid, raw) in enumerate(frames):
        try:
            msg = p.decode(cid, raw)
            expected = p.OK
        except p.FrameError as err:
            expected = err.code
        if expected == p.OK and not isinstance(msg, p.SensorData):
            continue  # a valid frame of another kind: the batch decoder rejects its id
        if not (p.ID_SENSOR_BASE <= cid < p.ID_SENSOR_BASE + p.NUM_SENSORS):
            assert out["error"][i] == p.ERR_ID
            continue
        assert out["error"][i] == expected, (hex(cid), raw.hex())
        n_checked += 1
    assert n_checked >= 20 * 64  # every flip was a sensor frame and was detected


def test_random_frames_round_trip_byte_identical():
    rng = np.random.default_rng(5)
    n = 500
    s, xyz = rng.integers(0, 12, n), rng.integers(-32768, 32768, (n, 3))
    seq = rng.integers(0, p.SENSOR_SEQ_MOD, n)
    flags = rng.choice([0, 0x20, 0x40, 0x80, 0xC0, 0xE0], n)
    ids, data = p.encode_sensor_batch(s, xyz, seq, flags)
    for i in range(n):
        ref = p.encode(p.SensorData(int(s[i]), *map(int, xyz[i]), int(seq[i]), int(flags[i])))
        assert ref.can_id == ids[i] and ref.data == data[i].tobytes()
    out = p.decode_sensor_batch(ids, data)
    assert np.all(out["error"] == p.OK)
    np.testing.assert_array_equal(out["xyz"], xyz)
    np.testing.assert_array_equal(out["seq"], seq)
    np.testing.assert_array_equal(out["flags"], flags)


@pytest.mark.parametrize("kwargs", [{"sensor": [12]}, {"seq": p.SENSOR_SEQ_MOD}, {"flags": 0x10},
                                    {"xyz": [[0, 0, 32768]]}])
def test_encoder_rejects_out_of_range_fields(kwargs):
    args = {"sensor": [0], "xyz": [[0, 0, 0]], "seq": 0, "flags": 0, **kwargs}
    with pytest.raises(p.FrameError) as err:
        p.encode_sensor_batch(**args)
    assert err.value.code == p.ERR_ARG
