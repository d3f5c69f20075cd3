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
        if name in ("SNK_AUTH_MAX_LEN", "SNK_AUTH_FLAGS_HOST", "SNK_AUTH_FLAGS_ROBOT") or \
                name.startswith("SNK_FIRMWARE"):
            continue
        assert getattr(s, name[len("SNK_") :]) == int(value.strip("()"), 0), name
        found += 1
    assert found == 19
    assert s.AUTH_MAX_LEN == s.AUTH_HEADER_LEN + 32 * 11 + s.AUTH_MAC_LEN
    assert s.AUTH_FLAGS_HOST == s.AUTH_FLAG_HELLO | s.AUTH_FLAG_TAKEOVER
    assert s.AUTH_FLAGS_ROBOT == s.AUTH_FLAG_HELLO | s.AUTH_FLAG_STALE | s.AUTH_FLAG_BUSY


def test_mac_is_truncated_hmac_sha256_rfc4231():
    # RFC 4231 test case 2 (key "Jefe"): the full tag starts with these 16 bytes
    tag = s.mac(b"Jefe", b"what do ya want for nothing?")
    assert tag.hex() == "5bdcc146bf60754e6a042426089575c7"
    assert tag == hmac.new(b"Jefe", b"what do ya want for nothing?", sha256).digest()[:16]


def _golden():
    ok, reject, keyfiles = [], [], []
    for line in GOLDEN.read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        f = line.split()
        if f[0] == "ok":
            sender, flags, epoch, session, fresh, echo = (int(x) for x in f[2:8])
            ok.append((bytes.fromhex(f[1]), s.Header(sender, flags, epoch, session, fresh, echo),
                       bytes.fromhex(f[8])))
        elif f[0] == "reject":
            reject.append((bytes.fromhex(f[1]), int(f[2]), bytes.fromhex(f[3]), int(f[4])))
        else:
            keyfiles.append((b"" if f[1] == "-" else bytes.fromhex(f[1]),
                             None if f[2] == "refused" else bytes.fromhex(f[2])))
    return ok, reject, keyfiles


def test_golden_datagrams_verify_and_repack_bit_exactly():
    ok, _, _ = _golden()
    assert len(ok) == 6
    for key, hdr, d in ok:
        frames, h2 = s.unpack(key, hdr.sender, d)
        assert h2 == hdr
        for fr in frames:
            p.decode_frame(fr)  # the records are valid frames too
        assert s.pack(key, hdr, frames) == d


def test_golden_rejects_give_the_documented_code():
    _, reject, _ = _golden()
    assert len(reject) == 14
    for key, sender, d, code in reject:
        with pytest.raises(p.FrameError) as err:
            s.unpack(key, sender, d)
        assert err.value.code == code


def test_golden_key_files_parse_as_in_c():
    _, _, keyfiles = _golden()
    assert len(keyfiles) == 18 and sum(k is not None for _, k in keyfiles) == 5
    for data, key in keyfiles:
        if key is None:
            with pytest.raises(ValueError, match="not a key file"):
                s.parse_key_text(data)
        else:
            assert s.parse_key_text(data) == key


def test_every_single_bit_flip_is_rejected():
    key = s.new_key()
    hdr = s.Header(s.SENDER_ROBOT, 0, 77, 78, 9, 3)
    d = s.pack(key, hdr, [p.encode(p.ValveState((1, 2, 3, 4), 5))])
    for bit in range(len(d) * 8):
        bad = bytearray(d)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(p.FrameError):
            s.unpack(key, s.SENDER_ROBOT, bytes(bad))


def _robot(key, flags, epoch, session, fresh, echo, frames=()):
    return s.pack(key, s.Header(s.SENDER_ROBOT, flags, epoch, session, fresh, echo), list(frames))


def test_host_session_binds_to_the_epoch_of_an_answer_to_its_own_hello():
    key = s.new_key()
    host = s.HostSession(key)
    with pytest.raises(RuntimeError, match="no robot session"):
        host.seal([])
    frame = p.encode(p.ValveState((0, 0, 0, 0), 1))
    _, hello = s.unpack(key, s.SENDER_HOST, host.hello())
    assert hello.flags == s.AUTH_FLAG_HELLO and hello.epoch == 0 and hello.session == host.id
    # an answer to a HELLO we never sent, or a second copy of the right one: refused
    with pytest.raises(p.FrameError, match="replayed"):
        host.open(_robot(key, s.AUTH_FLAG_HELLO, 5, 0, 100, hello.freshness + 1))
    assert host.open(_robot(key, s.AUTH_FLAG_HELLO, 5, 0, 100, hello.freshness)) == []
    assert host.epoch == 5
    with pytest.raises(p.FrameError, match="replayed"):
        host.open(_robot(key, s.AUTH_FLAG_HELLO, 5, 0, 101, hello.freshness))
    # our datagrams now carry the epoch, our session and the robot freshness as echo
    _, h = s.unpack(key, s.SENDER_HOST, host.seal([frame]))
    assert (h.epoch, h.session, h.echo, h.freshness) == (5, host.id, 100, hello.freshness + 1)
    assert host.open(_robot(key, 0, 5, host.id, 110, h.freshness, [frame])) == [frame]
    for bad, reason in ((_robot(key, 0, 5, host.id, 110, h.freshness, [frame]), "replayed"),
                        (_robot(key, 0, 6, host.id, 120, h.freshness, [frame]), "other_session"),
                        (_robot(key, 0, 5, host.id + 1, 130, h.freshness, [frame]),
                         "other_host_session"),
                        (_robot(key, 0, 5, host.id, 140, host.tx + 1, [frame]), "replayed")):
        with pytest.raises(p.FrameError, match=reason):
            host.open(bad)
    # a datagram the host itself sent, reflected back: wrong sender
    with pytest.raises(p.FrameError, match="unauthenticated"):
        host.open(host.seal([frame]))
    # the robot reports refusals
    host.open(_robot(key, s.AUTH_FLAG_STALE, 5, host.id, 150, h.freshness, [frame]))
    assert host.robot_stale == 1
    # it rebooted: a new epoch from a new HELLO's answer
    _, hello2 = s.unpack(key, s.SENDER_HOST, host.hello())
    host.open(_robot(key, s.AUTH_FLAG_HELLO, 9, 0, 3, hello2.freshness))
    assert (host.epoch, host.rebinds) == (9, 1)
    # a HELLO answer naming another host session is reported
    _, hello3 = s.unpack(key, s.SENDER_HOST, host.hello())
    host.open(_robot(key, s.AUTH_FLAG_HELLO, 9, 1234, 4, hello3.freshness))
    assert host.other_session == 1234


def test_host_freshness_ignores_the_wall_clock(monkeypatch):
    key = s.new_key()
    a = s.HostSession(key)
    monkeypatch.setattr("time.time_ns", lambda: 0)  # the wall clock jumps back to 1970
    monkeypatch.setattr("time.time", lambda: 0.0)
    b = s.HostSession(key)
    assert a.id != b.id  # told apart by the session, not by the clock
    assert [s.unpack(key, s.SENDER_HOST, b.hello())[1].freshness for _ in range(3)] == [1, 2, 3]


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
    os.chmod(path, 0o640)
    with pytest.raises(ValueError, match="readable by others"):
        s.load_key(path)
    bad = tmp_path / "bad"
    for text in ("", "abc\n", key.hex()[:-1] + "g\n", key.hex() + "\n" + key.hex() + "\n",
                 key.hex()[:8] + " " + key.hex()[8:] + "\n", "00" * 32 + "\n"):
        bad.write_text(text)
        os.chmod(bad, 0o600)
        with pytest.raises(ValueError, match="not a key file"):
            s.load_key(bad)
    with pytest.raises(ValueError, match="not a regular file"):
        s.load_key(tmp_path)
    with pytest.raises(ValueError, match="No such file"):
        s.load_key(tmp_path / "missing")
    snippet = s.provisioning_snippet(key)
    assert f'CONFIG_SNAKE_LINK_KEY="{key.hex()}"' in snippet
    assert f"psk,data,hex2bin,{key.hex()}" in snippet


def test_a_key_file_of_another_user_is_refused(tmp_path: Path):
    if os.geteuid() != 0:
        pytest.skip("needs root to give a file to another user")
    path = tmp_path / "k"
    s.write_key(path, s.new_key())
    os.chown(path, 12345, -1)
    with pytest.raises(ValueError, match="owned by another user"):
        s.load_key(path)


def test_c_and_python_key_file_parsers_agree_on_mutated_files(fw_build: Path):
    """Differential check of snk_auth_key_file_parse (C, via the simulator library) and
    secoc.parse_key_text on 20 000 byte-level mutations of the golden key files."""
    import ctypes
    import random

    lib = ctypes.CDLL(str(fw_build / "libsnake_fwsim.so"))
    parse = lib.snk_auth_key_file_parse
    parse.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p]
    parse.restype = ctypes.c_int
    _, _, keyfiles = _golden()
    seeds = [data for data, _ in keyfiles if len(data) < 200]
    alphabet = b"0123456789abcdefABCDEFgG# \t\r\n\x00\x7f\xff"
    rng = random.Random(42)
    accepted = 0
    for _ in range(20_000):
        data = bytearray(rng.choice(seeds))
        for _ in range(rng.randint(1, 3)):
            op, pos = rng.randrange(3), rng.randrange(len(data) + 1)
            if op == 0:
                data.insert(pos, rng.choice(alphabet))
            elif op == 1 and data:
                del data[min(pos, len(data) - 1)]
            elif data:
                data[min(pos, len(data) - 1)] = rng.choice(alphabet)
        out = ctypes.create_string_buffer(32)
        rc = parse(bytes(data), len(data), out)
        try:
            py = s.parse_key_text(bytes(data))
        except ValueError:
            py = None
        assert (rc == 0) == (py is not None), bytes(data)
        if py is not None:
            assert out.raw == py
            accepted += 1
    assert 1000 < accepted < 19_000  # both outcomes were exercised
