"""snake.fileio: the one atomic write and the one strict-JSON reader of the package."""

from __future__ import annotations

import json
import math
import os

import pytest

from snake.fileio import atomic_open, atomic_write_text, read_json


def test_atomic_open_replaces_the_file_or_leaves_it_as_it_was(tmp_path):
    path = tmp_path / "state.json"
    path.write_text("old")
    with pytest.raises(RuntimeError), atomic_open(path) as out:
        out.write("half")
        raise RuntimeError("crash mid-write")
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["state.json"]  # no temporary file left behind
    with atomic_open(path, "wb") as out:
        out.write(b"\x00new")
        assert path.read_text() == "old"  # still the old content until the block ends
    assert path.read_bytes() == b"\x00new" and os.listdir(tmp_path) == ["state.json"]
    atomic_write_text(path, "caf\u00e9")
    assert path.read_bytes() == "caf\u00e9".encode()  # UTF-8 whatever the locale
    with pytest.raises(ValueError, match="mode"), atomic_open(path, "a"):
        pass


@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_atomic_files_follow_the_umask(tmp_path, mask):
    old = os.umask(mask)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~mask


def test_read_json_is_strict_and_names_the_file(tmp_path):
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"a": [1, 2.5]}))
    assert read_json(good) == {"a": [1, 2.5]}
    nan = tmp_path / "nan.json"
    nan.write_text('{"rms": NaN}')
    with pytest.raises(ValueError, match=r"nan\.json: NaN is not valid JSON"):
        read_json(nan)
    assert math.isnan(read_json(nan, allow_nan=True)["rms"])  # tracking's unknown RMS
    big = tmp_path / "big.json"
    big.write_text("[" + "0," * 600 + "0]")  # 1203 bytes
    with pytest.raises(ValueError, match=r"big\.json: larger than 1000 bytes"):
        read_json(big, max_bytes=1000)
    assert len(read_json(big, max_bytes=2000)) == 601
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe{}")
    (tmp_path / "bad.json").write_text("{'a': 1}")
    for name, problem in (("deep.json", "nested too deeply"), ("bin.json", "not UTF-8"),
                          ("bad.json", "invalid JSON"), ("missing.json", "cannot read"),
                          ("", "is a directory")):
        with pytest.raises(ValueError, match=problem) as err:
            read_json(tmp_path / name, max_bytes=1 << 20)
        assert str(tmp_path / name) in str(err.value) and "\n" not in str(err.value)
