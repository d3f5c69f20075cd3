"""``snake``: command line entry point of the snake stack.

Each sub-command lives next to the code it drives and registers itself here
through an ``add_parser(subparsers)`` function that sets ``func`` on its parser.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

import snake

log = logging.getLogger("snake")


def _demo_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake import demo

    demo.add_parser(subparsers)


def _calibrate_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake import calibration

    calibration.add_parser(subparsers)


def _train_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import train

    train.add_parser(subparsers)


def _eval_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import evaluate

    evaluate.add_parser(subparsers)


def _run_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.hw import run_command

    run_command.add_parser(subparsers)


def _experiment_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake import experiments

    experiments.add_parser(subparsers)


def _envelope_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.experiments import envelope

    envelope.add_parser(subparsers)


def _markers_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import markers

    markers.add_parser(subparsers)


def _camera_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import camera

    camera.add_parser(subparsers)


def _track_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import track

    track.add_parser(subparsers)


def _keygen_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import keygen

    keygen.add_parser(subparsers)


def _fwsim_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import fwsim

    fwsim.add_parser(subparsers)


def _sensors_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import sensors

    sensors.add_parser(subparsers)


def _replay_parser(subparsers: argparse._SubParsersAction) -> None:
    from snake.commands import replay

    replay.add_parser(subparsers)


# Sub-command registrations, in the order they appear in --help.
_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _demo_parser, _calibrate_parser, _train_parser, _eval_parser, _run_parser,
    _experiment_parser, _envelope_parser,
    _markers_parser, _camera_parser, _track_parser, _keygen_parser, _fwsim_parser,
    _sensors_parser, _replay_parser]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="snake",
        description="Contact-aware soft snake robot stack (CPG, reflexes, tactile sensing).",
    )
    parser.add_argument("--version", action="version", version=f"snake {snake.__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for register in _COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``snake`` command; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        # the command's own finally blocks have run (robot vented, envs closed)
        log.error("interrupted")
        return EXIT_INTERRUPTED
    except (ValueError, OSError, RecursionError, MemoryError) as err:
        log.error("%s", _one_line(err))
        return 1


#: Exit code after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


def _one_line(err: BaseException) -> str:
    """A user-facing, single-line message for an expected error."""
    if isinstance(err, OSError) and err.strerror:
        where = f"{err.filename}: " if err.filename else ""
        return f"{where}{err.strerror}"
    if isinstance(err, RecursionError):
        return "input nested too deeply"
    if isinstance(err, MemoryError):
        return "out of memory (an argument or input file is far too large)"
    text = " ".join(str(err).split())
    return text or type(err).__name__


if __name__ == "__main__":
    sys.exit(main())
