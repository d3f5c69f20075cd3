"""``snake keygen``: a new 256-bit link key for the robot's authenticated UDP link.

Writes the key file (mode 0600, never overwritten) and prints how to provision the
head ESP32 with it (menuconfig / sdkconfig, or an NVS partition). See docs/robot.md.
"""

from __future__ import annotations

import argparse
import logging
import sys

from snake.argtypes import output_file
from snake.hw import secoc

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake keygen``."""
    ap = subparsers.add_parser("keygen", help="new link key for the robot (authenticated UDP)",
                               description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", required=True, type=output_file, metavar="FILE",
                    help="key file to create (must not exist)")
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``snake keygen``; returns the exit code."""
    key = secoc.new_key()
    try:
        secoc.write_key(args.output, key)
    except FileExistsError:
        raise ValueError(f"{args.output} exists: not overwriting a key (delete it first)") from None
    log.info("wrote %s (mode 0600); provision the head node with:", args.output)
    sys.stdout.write(secoc.provisioning_snippet(key))
    return 0
