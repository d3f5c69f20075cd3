"""``snake fwsim``: the robot's firmware logic (host build) as a UDP robot.

Runs ``snk_fw_sim`` -- the head node and four body nodes of ``firmware/`` with
MLX90393 chip models -- behind the same authenticated UDP link as the head ESP32,
until Ctrl-C or ``--max-seconds``. Drive it from another shell with
``snake run --robot udp://HOST:PORT --key FILE``. Every start is a new robot session
(a new random epoch); ``--state FILE`` keeps the ESTOP latch across starts, as the
head keeps it in NVS. See docs/robot.md.
"""

from __future__ import annotations

import argparse
import logging
import subprocess

from snake.argtypes import input_file, number, output_file
from snake.hw import secoc
from snake.hw.fwsim import UdpFirmwareSim
from snake.hw.link import split_host_port

log = logging.getLogger(__name__)


def _listen(text: str) -> str:
    try:
        host, port = split_host_port(text, 0)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake fwsim``."""
    ap = subparsers.add_parser("fwsim", help="run the firmware simulator as a UDP robot",
                               description=__doc__.splitlines()[0])
    ap.add_argument("--listen", type=_listen, default="127.0.0.1:9750", metavar="HOST:PORT",
                    help="address to bind (IPv6 as [::1]:PORT; port 0 = any free one)")
    ap.add_argument("--key", type=input_file, default=None, metavar="FILE",
                    help="link key file (snake keygen): only authenticated datagrams")
    ap.add_argument("--insecure", action="store_true",
                    help="accept plain datagrams (local tests only)")
    ap.add_argument("--state", type=output_file, default=None, metavar="FILE",
                    help="keep the head's ESTOP latch in FILE across restarts "
                         "(default: a temporary file, lost at exit)")
    ap.add_argument("--max-seconds", type=number(0.0, 1.0e6, lo_open=True), default=3600.0,
                    help="exit by itself after this long [s]")
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``snake fwsim``; returns the exit code."""
    if bool(args.key) == bool(args.insecure):
        raise ValueError("give exactly one of --key FILE and --insecure")
    if args.key:
        secoc.load_key(args.key)  # the same checks as the simulator's, with a clear message
    sim = UdpFirmwareSim(max_seconds=args.max_seconds, key_file=args.key, listen=args.listen,
                         state_file=args.state)
    log.info("firmware simulator at %s (%s, robot session %016x); Ctrl-C stops it", sim.url,
             "authenticated" if args.key else "INSECURE", sim.epoch)
    try:
        sim.proc.wait(timeout=args.max_seconds + 5.0)
    except subprocess.TimeoutExpired:
        pass
    finally:
        counters = sim.stop().strip()
    if counters:
        log.info("%s", counters)
    return 0
