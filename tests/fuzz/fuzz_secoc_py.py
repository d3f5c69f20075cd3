"""atheris target for the Python authenticated-datagram decoder (run by tools/fuzz.sh).

Same properties as tests/fuzz/fuzz_secoc.c: no exception other than FrameError;
the input is tried as received and sealed with a valid MAC (so the record parser
behind the MAC is reached); every accepted datagram re-packs to the same bytes.
"""

from __future__ import annotations

import sys

import atheris

with atheris.instrument_imports():
    from snake.hw import protocol as p
    from snake.hw import secoc as s

KEY = bytes([7, *range(1, 32)])


def _check(buf: bytes) -> None:
    try:
        frames, hdr = s.unpack(KEY, s.SENDER_HOST, buf)
    except p.FrameError:
        return
    if hdr.freshness == 0:
        return  # the packer refuses it; the robot's window never accepts it
    if s.pack(KEY, hdr, frames) != buf:
        raise AssertionError("authenticated datagram round trip")


def test_one_input(data: bytes) -> None:
    """Check ``data`` as received and sealed."""
    _check(data)
    if len(data) <= s.AUTH_MAX_LEN - s.AUTH_MAC_LEN:
        _check(data + s.mac(KEY, data))


def main() -> None:
    """atheris entry point."""
    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
