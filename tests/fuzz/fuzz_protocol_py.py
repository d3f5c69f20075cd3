"""atheris target for the Python protocol decoder (run by tools/fuzz.sh).

Same properties as the libFuzzer target: no exception other than FrameError,
and every accepted frame / datagram re-encodes to the identical bytes.
"""

from __future__ import annotations

import sys

import atheris

with atheris.instrument_imports():
    from snake.hw import protocol as p


def test_one_input(data: bytes) -> None:
    """Decode ``data`` as a raw frame and as a datagram; check round trips."""
    if len(data) >= 3:
        can_id = data[0] | data[1] << 8
        payload = data[3 : 3 + min(data[2], p.MAX_LEN)]
        try:
            msg = p.decode(can_id, payload)
        except p.FrameError:
            pass
        else:
            frame = p.encode(msg)
            if frame.can_id != can_id or frame.data != payload:
                raise AssertionError("frame round trip")
    try:
        frames = p.udp_unpack(data)
    except p.FrameError:
        return
    if p.udp_pack(frames) != data:
        raise AssertionError("datagram round trip")
    for f in frames:
        try:
            msg = p.decode_frame(f)
        except p.FrameError:
            continue
        if p.encode(msg) != f:
            raise AssertionError("frame round trip in datagram")


def main() -> None:
    """atheris entry point."""
    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
