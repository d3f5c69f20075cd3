"""``snake sensors``: live calibrated readings of the 12 tactile sensors, for bring-up.

Keeps the robot vented (all-vent commands at the link rate feed the head's watchdog
and bring the sensor frames back), re-zeros the baselines from the first 0.5 s
unless ``--no-tare``, and shows per sensor: raw counts, field [uT], force [N],
age of the last frame [ms] and its flags, refreshed in a table until
``--duration`` or Ctrl-C. See docs/robot.md "First run checklist".
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

import numpy as np
from rich.console import Console
from rich.live import Live
from rich.table import Table

from snake._core import Mlx90393Config
from snake.argtypes import input_file, number
from snake.commands.run import EXIT_LINK_LOST
from snake.hw import protocol as p
from snake.hw import secoc
from snake.hw.link import LinkError
from snake.hw.loop import CpgDriver, HostLoop
from snake.hw.policies import make_policy
from snake.hw.robot import LinkRobot, open_robot, robot_url
from snake.hw.tactile_frontend import TactileFrontEnd
from snake.tactile import TactileModel

log = logging.getLogger(__name__)

#: Row labels in protocol order: per side [B1 s1, B1 s2, B2..B5], left first.
_NAMES = [f"{side} {pos}" for side in ("L", "R")
          for pos in ("B1s1", "B1s2", "B2", "B3", "B4", "B5")]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake sensors``."""
    ap = subparsers.add_parser("sensors", help="live tactile readings of the robot (bring-up)",
                               description=__doc__.splitlines()[0])
    ap.add_argument("--robot", type=robot_url, default="fwsim",
                    help="fwsim | sim | udp://HOST[:PORT] | can://INTERFACE/CHANNEL")
    ap.add_argument("--key", type=input_file, default=None, metavar="FILE",
                    help="link key file of a UDP robot (snake keygen)")
    ap.add_argument("--insecure", action="store_true",
                    help="plain, unauthenticated UDP: only for a local simulator")
    ap.add_argument("--bind", default=None, metavar="ADDR[:PORT]",
                    help="local address of the UDP link (default: any)")
    ap.add_argument("--tactile-model", type=input_file, default=None, metavar="JSON",
                    help="TactileModel file for all sensors (default: the built-in model)")
    ap.add_argument("--duration", type=number(0.0, 1.0e6, lo_open=True), default=10.0,
                    help="how long to show the readings [s]")
    ap.add_argument("--no-tare", action="store_true", help="keep the models' baselines")
    ap.set_defaults(func=run)


def table(state, forces: np.ndarray, now: float, field_ut: np.ndarray) -> Table:
    """The readings as a rich table (one row per sensor, protocol order).

    ``forces`` (12,) [N], ``now`` a ``time.monotonic()`` [s], ``field_ut`` (12, 3) the
    raw field [uT].
    """
    t = Table(title="snake tactile sensors", show_lines=False)
    for col in ("sensor", "x", "y", "z", "|B| uT", "force N", "age ms", "flags"):
        t.add_column(col, justify="right")
    for i in range(p.NUM_SENSORS):
        age = now - state.sensor_stamp[i]
        fl = int(state.sensor_flags[i])
        names = [n for bit, n in ((p.SENSOR_FLAG_FAULT, "FAULT"), (p.SENSOR_FLAG_SATURATED, "SAT"),
                                  (p.SENSOR_FLAG_STALE, "stale")) if fl & bit]
        x, y, z = (int(v) for v in state.counts[i])
        t.add_row(_NAMES[i], str(x), str(y), str(z), f"{np.linalg.norm(field_ut[i]):.0f}",
                  f"{forces[i]:.3f}", "-" if not np.isfinite(age) else f"{age * 1e3:.0f}",
                  " ".join(names))
    return t


def run(args: argparse.Namespace) -> int:
    """Execute ``snake sensors``; returns the exit code."""
    kwargs = {}
    if args.robot.startswith("udp://"):
        if args.key and args.insecure:
            raise ValueError("--key and --insecure exclude each other")
        kwargs = {"key": secoc.load_key(args.key) if args.key else None, "bind": args.bind,
                  "insecure": args.insecure}
    elif args.key or args.insecure or args.bind:
        raise ValueError("--key, --insecure and --bind are for udp:// robots")
    models = TactileModel.load(args.tactile_model) if args.tactile_model else None
    front = TactileFrontEnd(models)
    robot = open_robot(args.robot, 30.0, **kwargs)
    try:
        if isinstance(robot, LinkRobot):
            try:
                robot.link.apply_sensor_config(Mlx90393Config())
            except LinkError as err:
                log.error("%s", err)
                return EXIT_LINK_LOST
        loop = HostLoop(robot, make_policy("open_loop"), CpgDriver(), front)
        if not args.no_tare:
            loop.tare(15)
        console = Console(file=sys.stdout)
        end = time.monotonic() + args.duration
        period = 1.0 / robot.link.rate_hz

        def frame() -> Table:
            now = time.monotonic()
            forces = front.forces(robot.state, now)
            return table(robot.state, forces, now, robot.state.counts * front.sensitivity)

        with Live(frame(), console=console, refresh_per_second=4,
                  auto_refresh=console.is_terminal) as live:
            while time.monotonic() < end:
                robot.wait_reply(robot.send(np.zeros(p.NUM_LINKS, int)), period)
                robot.poll(period * 0.1)
                live.update(frame())
    finally:
        robot.close()
    return 0
