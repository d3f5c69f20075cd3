"""Authenticated datagrams: Python (hmac) against the C header and the shared golden vectors."""

from __future__ import annotations

import hmac
import os
import re
from hashlib import sha256
from pathlib import Path

import pytest

from snake.hw import protocol as p
from snake.hw import secoc as s

ROOT = Path(__file__).resolve().parents[2]
HEADER = ROOT / "firmware" / "common" / "secoc.h"
GOLDEN = ROOT / "firmware" / "common" / "golden_secoc.txt"


def test_every_header_constant_matches_the_python_mirror():
    text = HEADER.read_text()
    found = 0
    for name, value in re.findall(r"^#define (SNK_\w+) (\(?-?\w+\)?)", text, re.M):
        if name == "SNK_AUTH_MAX_LEN" or name.startswith("SNK_FIRMWARE"):
            continue
        assert getattr(s, name[len("SNK_") :]) == int(value.strip("()"), 0), name
        found += 1
    assert found == 9
    assert s.AUTH_MAX_LEN == s.AUTH_HEADER_LEN + 32 * 11 + s.AUTH_MAC_LEN


def test_mac_is_truncated_hmac_sha256_rfc4231():
    # RFC 4231 test case 2 (key "Jefe"): the full tag starts with these 16 bytes
    tag = s.mac(b"Jefe", b"what do ya want for nothing?")
    assert tag.hex() == "5bdcc146bf60754e6a042426089575c7"
    assert tag == hmac.new(b"Jefe", b"what do ya want for nothing?", sha256).digest()[:16]


def _golden():
    ok, reject = [], []
    for line in GOLDEN.read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        f = line.split()
        if f[0] == "ok":
            ok.append((bytes.fromhex(f[1]), int(f[2]), int(f[3]), int(f[4]), bytes.fromhex(f[5])))
        else:
            reject.append((bytes.fromhex(f[1]), int(f[2]), bytes.fromhex(f[3]), int(f[4])))
    return ok, reject


def test_golden_datagrams_verify_and_repack_bit_exactly():
    ok, _ = _golden()
    assert len(ok) == 5
    for key, sender, fresh, echo, d in ok:
        frames, f2, e2 = s.unpack(key, sender, d)
        assert (f2, e2) == (fresh, echo)
        for fr in frames:
            p.decode_frame(fr)  # the records are valid frames too
        assert s.pack(key, sender, fresh, echo, frames) == d


def test_golden_rejects_give_the_documented_code():
    _, reject = _golden()
    assert len(reject) == 9
    for key, sender, d, code in reject:
        with pytest.raises(p.FrameError) as err:
            s.unpack(key, sender, d)
        assert err.value.code == code


def test_every_single_bit_flip_is_rejected():
    key = s.new_key()
    d = s.pack(key, s.SENDER_ROBOT, 9, 3, [p.encode(p.ValveState((1, 2, 3, 4), 5))])
    for bit in range(len(d) * 8):
        bad = bytearray(d)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(p.FrameError):
            s.unpack(key, s.SENDER_ROBOT, bytes(bad))


def test_host_session_accepts_only_this_sessions_fresh_robot_data():
    key = s.new_key()
    host = s.HostSession(key, start=1000)
    host.seal([])  # tx 1000
    host.seal([])  # tx 1001
    frame = p.encode(p.ValveState((0, 0, 0, 0), 1))

    def robot(fresh, echo):
        return s.pack(key, s.SENDER_ROBOT, fresh, echo, [frame])

    assert host.open(robot(1, 1000)) == [frame]
    with pytest.raises(p.FrameError, match="replayed"):
        host.open(robot(1, 1000))  # duplicate
    with pytest.raises(p.FrameError, match="replayed"):
        host.open(robot(50, 999))  # from an earlier session (echo before our first)
    with pytest.raises(p.FrameError, match="replayed"):
        host.open(robot(60, 1002))  # echoes a freshness we never sent
    assert host.open(robot(2, 1000)) == [frame]
    assert host.open(robot(1, 1001)) == [frame]  # robot rebooted, answered our newer one
    with pytest.raises(p.FrameError, match="replayed"):
        host.open(robot(3, 1000))  # older than the last accepted (reordered)
    # a datagram the host itself sent, reflected back: wrong sender
    with pytest.raises(p.FrameError, match="unauthenticated"):
        host.open(s.pack(key, s.SENDER_HOST, 5000, 1001, [frame]))
    # a later session starts above every value this one used
    assert s.HostSession(key).first > host.tx


def test_key_files_are_private_and_strict(tmp_path: Path):
    key = s.new_key()
    path = tmp_path / "k"
    s.write_key(path, key)
    assert os.stat(path).st_mode & 0o777 == 0o600
    assert s.load_key(path) == key
    with pytest.raises(FileExistsError):
        s.write_key(path, key)  # never overwritten
    os.chmod(path, 0o644)
    with pytest.raises(ValueError, match="readable by others"):
        s.load_key(path)
    bad = tmp_path / "bad"
    for text in ("", "abc\n", key.hex()[:-1] + "g\n", key.hex() + "\n" + key.hex() + "\n"):
        bad.write_text(text)
        os.chmod(bad, 0o600)
        with pytest.raises(ValueError, match="not a key file"):
            s.load_key(bad)
    snippet = s.provisioning_snippet(key)
    assert f'CONFIG_SNAKE_LINK_KEY="{key.hex()}"' in snippet
    assert f"psk,data,hex2bin,{key.hex()}" in snippet
