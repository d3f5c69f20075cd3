"""``snake run``: drive the robot (real, firmware simulator or PyBullet sim) from the PC.

Examples::

    snake run --robot sim --duration 10
    snake run --robot udp://snake-head.local:9750 --key link.key --duration 60 --camera 0 \\
        --calib camera.json --floor-pose floor_pose.json --layout layout.json
    snake run --robot fwsim --duration 5   # the C firmware logic on loopback
    snake run --robot can://socketcan/can0 --method open_loop --feedback none

See ``docs/robot.md``.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from snake._core import Mlx90393Config
from snake.actuation import ActuationConfig
from snake.argtypes import (
    input_file,
    input_file_from,
    json_text,
    nonnegative_int,
    number,
    output_file,
)
from snake.control.settings import ControllerSettings
from snake.hw import secoc
from snake.hw.link import LinkError
from snake.hw.loop import CpgDriver, HostLoop
from snake.hw.observers import load_camera
from snake.hw.policies import LEARNED_METHODS, METHODS, make_policy
from snake.hw.recording import RunRecorder
from snake.hw.robot import LinkRobot, open_robot, robot_url
from snake.hw.tactile_frontend import TactileFrontEnd
from snake.tactile import TactileModel

log = logging.getLogger(__name__)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake run``."""
    ap = subparsers.add_parser(
        "run", help="run a controller on the robot or the sim (host loop)",
        description=__doc__.splitlines()[0])
    ap.add_argument("--robot", type=robot_url, default="sim",
                    help="sim | sim:realtime | fwsim | udp://HOST[:PORT] (port 9750 by "
                         "default; IPv6 as udp://[ADDR]:PORT) | can://INTERFACE/CHANNEL")
    ap.add_argument("--key", type=input_file, default=None, metavar="FILE",
                    help="link key file of a UDP robot (snake keygen)")
    ap.add_argument("--insecure", action="store_true",
                    help="plain, unauthenticated UDP: only for a local simulator")
    ap.add_argument("--bind", default=None, metavar="ADDR[:PORT]",
                    help="local address of the UDP link (default: any)")
    ap.add_argument("--duration", type=number(0.0, 1.0e6, lo_open=True), default=10.0,
                    help="run time [s]")
    ap.add_argument("--rate", type=number(0.0, 1000.0, lo_open=True), default=None,
                    help="control rate [Hz] (default: a learned policy's training rate, "
                         "else 30 Hz, the robot's link)")
    ap.add_argument("--allow-rate-mismatch", action="store_true",
                    help="run a learned policy at a --rate other than its training one")
    ap.add_argument("--method", default="heading",
                    choices=(*METHODS, *LEARNED_METHODS),
                    help="tonic policy: built-in heading / open_loop, or a trained "
                         "snake.control method")
    ap.add_argument("--kf", type=number(0.0, 100.0, lo_open=True), default=1.0,
                    help="CPG frequency ratio K_f (built-in policies)")
    ap.add_argument("--feedback", choices=("af", "mpf", "none"), default=None,
                    help="feedback form of the Matsuoka CPG (default: the method's, else af)")
    ap.add_argument("--reflex", choices=("local", "none"), default=None,
                    help="sensory feedback p: local reflex of the contact vector, or zero "
                         "(default: the method's, else local)")
    ap.add_argument("--tactile-model", action="append", type=input_file, default=None,
                    metavar="JSON",
                    help="TactileModel file; once for all sensors or 12 times (protocol order)")
    ap.add_argument("--camera", default=None, metavar="DEV|VIDEO_FILE",
                    help="camera index / device or a video file played back in real time")
    ap.add_argument("--calib", type=input_file_from("snake camera calibrate"), default=None,
                    metavar="camera.json",
                    help="--camera: camera intrinsics (snake camera calibrate)")
    ap.add_argument("--floor-pose", type=input_file_from("snake camera floor"), default=None,
                    metavar="floor_pose.json",
                    help="--camera: camera pose over the floor (snake camera floor)")
    ap.add_argument("--layout", type=input_file_from("snake markers --write-layout"),
                    default=None, metavar="layout.json",
                    help="--camera: marker layout (snake markers --write-layout; default: the "
                         "built-in layout)")
    ap.add_argument("--goal", type=number(-1.0e3, 1.0e3), nargs=2, default=(1.5, 0.5),
                    metavar=("X", "Y"),
                    help="goal [m] of the sim's ground-truth observation (no camera)")
    ap.add_argument("--seed", type=nonnegative_int, default=0, help="sim chip-noise seed")
    ap.add_argument("--no-tare", action="store_true",
                    help="keep the force models' baselines (without it, a real or firmware-"
                         "simulated robot re-zeroes every sensor from 0.5 s at rest, vented, "
                         "before the run; refused under contact)")
    ap.add_argument("--json", type=output_file, default=None, metavar="PATH",
                    help="write the statistics as JSON")
    ap.add_argument("--gui", action="store_true",
                    help="--robot sim in the PyBullet GUI, at real time (sim:realtime)")
    ap.add_argument("--record", type=output_file, default=None, metavar="FILE",
                    help="log every frame and control period (JSON Lines; snake replay FILE)")
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``snake run``; returns the exit code."""
    if args.duration <= 0 or (args.rate is not None and args.rate <= 0):
        raise ValueError("--duration and --rate must be positive")
    models = None
    if args.tactile_model:
        models = [TactileModel.load(path) for path in args.tactile_model]
    policy = make_policy(args.method, kf=args.kf)
    settings = policy.settings  # None for the built-in policies
    form, reflex = LEARNED_METHODS.get(args.method, ("af", "local"))
    reflex = args.reflex or reflex
    if reflex == "regulator" and not hasattr(policy, "feedback"):
        raise ValueError(f"--method {args.method} does not set the feedback p (no regulator)")
    feedback = args.feedback or form
    # a learned policy's tonic map, feedback gain and coupling (its training settings)
    actuation = (settings.actuation(feedback) if settings is not None
                 else ActuationConfig(feedback=feedback))
    cpg = CpgDriver(actuation, reflex)
    rate = args.rate or (settings.rate_hz if settings is not None else 30.0)
    camera = None
    if args.camera is not None:
        if not (args.calib and args.floor_pose):
            raise ValueError("--camera needs --calib and --floor-pose")
        camera = load_camera(args.camera, args.calib, args.floor_pose, args.layout,
                             max_seconds=args.duration + 30.0)
    sim_kwargs = {"seed": args.seed} if args.robot.startswith("sim") else {}
    url = args.robot
    if args.robot.startswith("udp://"):
        sim_kwargs = {"key": secoc.load_key(args.key) if args.key else None,
                      "bind": args.bind, "insecure": args.insecure}
        if args.key and args.insecure:
            raise ValueError("--key and --insecure exclude each other")
    elif args.key or args.insecure or args.bind:
        raise ValueError("--key, --insecure and --bind are for udp:// robots")
    if args.gui:
        if not url.startswith("sim"):
            raise ValueError("--gui shows the simulation: use it with --robot sim")
        # the GUI at real time: the sim's physics follows the wall clock
        url, sim_kwargs["gui"] = "sim:realtime", True
    try:
        robot = open_robot(url, rate, **sim_kwargs)
    except BaseException:
        if camera is not None:
            camera.close()
        raise
    try:
        if isinstance(robot, LinkRobot):  # real nodes: one sensor configuration, confirmed
            try:
                robot.link.apply_sensor_config(Mlx90393Config())
            except LinkError as err:
                log.error("%s", err)
                return EXIT_LINK_LOST
        settings = getattr(policy, "settings", None) or ControllerSettings()
        tactile = TactileFrontEnd(models, force_gain=settings.force_gain,
                                  on_force=settings.contact_on_force,
                                  off_force=settings.contact_off_force)
        loop = HostLoop(robot, policy, cpg, tactile, camera, sim_goal=args.goal,
                        allow_period_mismatch=args.allow_rate_mismatch)
        # the PyBullet sim's chips are the default model's own: nothing to re-zero there
        if isinstance(robot, LinkRobot) and not args.no_tare:
            loop.tare(max(3, round(0.5 * rate)))
        recorder = RunRecorder(args.record, robot.describe(), rate) if args.record else None
        try:
            stats = loop.run(args.duration, recorder=recorder)
        except KeyboardInterrupt:
            if recorder is not None:
                recorder.close()
            # HostLoop.run has already vented every chamber (its finally)
            confirmed = bool(getattr(robot.link.state, "safe", False))
            log.warning("interrupted: all chambers vented; the head %s the safe state",
                        "reports" if confirmed else "did not confirm")
            raise
    finally:
        if camera is not None:
            camera.close()
        robot.close()
    if recorder is not None:
        recorder.close(stats.as_dict())
    for line in stats.lines():
        sys.stdout.write(line + "\n")
    if args.json:
        Path(args.json).write_text(json_text(stats.as_dict()))
    if stats.stopped:
        log.error("run stopped early: %s", stats.stopped)
        return EXIT_LINK_LOST
    return 0


#: Exit code of a run the link supervision stopped (never answered, lost too long).
EXIT_LINK_LOST = 3
