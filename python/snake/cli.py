"""``snake``: command line entry point of the snake stack.

Each sub-command is a module that registers itself through an ``add_parser(subparsers)``
function setting ``func`` on its parser; :data:`COMMANDS` maps the names to the modules,
and only the module of the command that runs is imported (:mod:`snake.commands`).
"""

from __future__ import annotations

import argparse
import copy
import importlib
import logging
import os
import re
import signal
import sys
import textwrap
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import NamedTuple

import snake
from snake.commands import add_commands
from snake.reproducibility import portable_math_active, portable_math_env

log = logging.getLogger("snake")


class Command(NamedTuple):
    """A ``snake`` sub-command: its module and its line in ``snake --help``."""

    #: Dotted module path; its ``add_parser(subparsers)`` registers the full parser (a
    #: command group's ``add_parser(subparsers, words)`` loads only the sub-command named).
    module: str
    help: str
    group: bool = False


#: ``snake`` sub-commands in ``--help`` order (rl-baselines3-zoo style: name -> module, the
#: module imported only when its command runs).
COMMANDS: dict[str, Command] = {
    "demo": Command("snake.commands.demo", "AF-local controller in a maze (GIF + trajectory PNG); "
                                  "--cpg: AF vs MPF CPG demo"),
    "calibrate": Command("snake.commands.calibrate",
                         "fit tactile force models from load-cell calibration CSV files"),
    "train": Command("snake.commands.train", "train or resume a controller (c1, r2, c1+)"),
    "eval": Command("snake.commands.evaluate", "evaluate controllers (success, time, jams)"),
    "sweep": Command("snake.commands.sweep",
                     "seeds x methods x DR settings on Ray (train, eval)"),
    "run": Command("snake.commands.run",
                   "run a controller on the robot or the sim (host loop)"),
    "experiment": Command("snake.commands.experiment",
                          "reproduce the paper's experiments (figures, tables)", group=True),
    "envelope": Command("snake.commands.envelope",
                        "measure the simulator's (or a recorded robot's) locomotion envelope"),
    "markers": Command("snake.commands.markers",
                       "write printable marker sheets (body, goal, floor, ChArUco board)"),
    "camera": Command("snake.commands.camera", "camera intrinsics and floor pose"),
    "track": Command("snake.commands.track",
                     "run the camera tracker with a live/recorded overlay"),
    "keygen": Command("snake.commands.keygen", "new link key for the robot (authenticated UDP)"),
    "fwsim": Command("snake.commands.fwsim", "run the firmware simulator as a UDP robot"),
    "sensors": Command("snake.commands.sensors",
                       "live tactile readings of the robot (bring-up)"),
    "replay": Command("snake.commands.replay", "plot a run recorded by snake run --record"),
}


def _add_command(subparsers: argparse._SubParsersAction, name: str,
                 rest: Sequence[str] | None) -> None:
    command = COMMANDS[name]
    module = importlib.import_module(command.module)
    if command.group:
        module.add_parser(subparsers, rest)
    else:
        module.add_parser(subparsers)


def command_words(argv: Sequence[str]) -> list[str]:
    """The words of a command line that are not options: the command path comes first.

    The top-level options are flags (no values), so ``snake -v experiment maze --quick``
    gives ``["experiment", "maze"]``.
    """
    return [word for word in argv if not word.startswith("-")]


#: reStructuredText roles of the docstrings: ``:func:`~a.b``` -> ``b``, ``:mod:`a.b``` -> ``a.b``.
_RST_ROLE = re.compile(r":[a-z]+:`~?([^`<]*?)(?:\s*<[^>]*>)?`")


def plain_text(text: str) -> str:
    """Docstring reStructuredText as terminal text: roles and double backquotes removed.

    ``:class:`~snake.sim.SnakeSimulator``` becomes ``SnakeSimulator``, a literal
    ````--seed```` becomes ``--seed``; the line layout is kept.
    """
    def role(m: re.Match) -> str:
        name = m.group(1).strip()
        return name.rsplit(".", 1)[-1] if m.group(0).split("`", 1)[1].startswith("~") else name

    return _RST_ROLE.sub(role, text).replace("``", "")


#: A rule of a reStructuredText simple table (``====  ====``).
_TABLE_RULE = re.compile(r"^\s*=+(\s+=+)+\s*$")
#: Lines that start an item of their own: bullets, numbered items, commands, headings.
_ITEM_START = re.compile(r"^\s*([*-] |\d+[.)] |[-=~]{3,}\s*$)")
#: A command line of an example list (an item when the line before is one, or a rule).
_COMMAND = re.compile(r"^\s*(snake|python) ")


def _items(lines: list[str]) -> list[tuple[str, str]]:
    """``(text, hanging indent)`` of each item of a paragraph's lines.

    Continuation lines join the item before them, so that the text can be wrapped to the
    terminal; a heading (a line over a rule of dashes) and its rule stay lines of their own.
    In a list of commands (one that starts at the paragraph's top or under a rule) every
    command line starts an item, also after an example's continuation lines.
    """
    items: list[list] = []  # [text, hang, closed, is a command]
    for i, line in enumerate(lines):
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        heading = re.fullmatch(r"\s*[-=~]{3,}\s*", nxt) is not None
        prev = lines[i - 1] if i else ""
        command = _COMMAND.match(line) is not None and (
            not i or (bool(items) and items[-1][3])
            or re.fullmatch(r"\s*[-=~]{3,}\s*", prev) is not None)
        starts = _ITEM_START.match(line) or command or heading or not items or items[-1][2]
        if starts:
            lead = line[: len(line) - len(line.lstrip())]
            bullet = re.match(r"\s*([*-] |\d+[.)] )", line)
            hang = lead + " " * (len(bullet.group(1)) if bullet else 4 if command else 0)
            closed = heading or re.fullmatch(r"\s*[-=~]{3,}\s*", line) is not None
            items.append([line.rstrip(), hang, closed, command])
        else:
            items[-1][0] += " " + line.strip()
    return [(text, hang) for text, hang, _, _ in items]


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """``--help`` of every ``snake`` command: plain text, defaults shown.

    Descriptions (the commands' module docstrings) keep their line layout, with
    reStructuredText markup removed and over-long lines wrapped; an option's help ends
    with ``(default: X)`` unless its default is None or False or the help already says it.
    """

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        out: list[str] = []
        for block in re.split(r"\n\s*\n", plain_text(text).strip("\n")):
            lines = block.splitlines()
            if any(_TABLE_RULE.match(line) for line in lines):
                out += [indent + line for line in lines]  # a table: as written
            else:
                for item, hang in _items(lines):
                    out.append(textwrap.fill(item, width, initial_indent=indent,
                                             subsequent_indent=indent + hang,
                                             break_on_hyphens=False))
            out.append("")
        return "\n".join(out).rstrip("\n")

    def _format_action(self, action: argparse.Action) -> str:
        if action.help is None and self._get_help_string(action):
            action = copy.copy(action)  # no help text of its own: show the default alone
            action.help = "default: %(default)s"
        return super()._format_action(action)

    def _expand_help(self, action: argparse.Action) -> str:
        return plain_text(super()._expand_help(action))

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (default is None or default is False or default is argparse.SUPPRESS
                or "default" in text or not action.option_strings
                or action.nargs == 0):
            return text
        return f"{text} (default: %(default)s)" if text else "default: %(default)s"


def _walk_parsers(parser: argparse.ArgumentParser):
    """``parser`` and every sub-command parser below it."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):
                yield from _walk_parsers(sub)


#: Long commands whose work ticks :func:`snake.progress.tick`: the bar's text and unit.
_PROGRESS = {"snake calibrate": ("calibrate", "sensors"), "snake envelope": ("envelope", "trials"),
             "snake experiment escape": ("escape", "episodes"),
             "snake experiment waypoints": ("waypoints", "episodes"),
             "snake experiment contact-traces": ("contact-traces", "episodes"),
             "snake experiment training": ("training", "episodes")}


def _with_progress(func: Callable[[argparse.Namespace], int], text: str, unit: str):
    """``func`` run inside a progress bar that the work advances (:func:`snake.progress.tick`)."""
    def run(args: argparse.Namespace) -> int:
        from snake.progress import progress_bar

        with progress_bar(None, text, unit=unit):
            return func(args)

    return run


def build_parser(words: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``snake`` parser.

    ``words`` are the command words of the command line (:func:`command_words`): only the
    named command's module is imported and gets its full parser, the other commands are
    listed by name and help line. None: every command's full parser (the whole tree).
    """
    parser = argparse.ArgumentParser(
        prog="snake",
        description="Contact-aware soft snake robot stack (CPG, reflexes, tactile sensing).",
    )
    parser.add_argument("--version", action="version", version=f"snake {snake.__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--portable-math", action="store_true",
                        help="restart under the x86-64-v2 baseline maths kernels, so that a "
                             "run gives the same trajectories on any x86-64 host "
                             "(docs/sim.md, Reproducibility)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    add_commands(subparsers, {name: c.help for name, c in COMMANDS.items()}, _add_command,
                 words)
    for p in _walk_parsers(parser):
        p.formatter_class = HelpFormatter
        func = p.get_default("func")
        if p.prog in _PROGRESS and func is not None:
            p.set_defaults(func=_with_progress(func, *_PROGRESS[p.prog]))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``snake`` command; returns the process exit code."""
    words = command_words(sys.argv[1:] if argv is None else argv)
    parser = build_parser(words)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if args.portable_math and not portable_math_active():
        if argv is not None:
            log.error("--portable-math restarts the process: give it on the command line")
            return 2
        # glibc and numpy choose their kernels at start-up: only a new process can change it
        rest = [a for a in sys.argv[1:] if a != "--portable-math"]
        os.execve(sys.executable, [sys.executable, "-m", "snake.cli", "--portable-math",
                                   *rest], portable_math_env())
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        with _terminate_as_interrupt():
            return int(args.func(args) or 0)
    except Terminated:
        log.error("terminated")
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        # the command's own finally blocks have run (robot vented, envs closed)
        log.error("interrupted")
        return EXIT_INTERRUPTED
    except (ValueError, OSError, RecursionError, MemoryError) as err:
        log.error("%s", _one_line(err))
        return 1


#: Exit code after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130
#: Exit code after SIGTERM (128 + SIGTERM), e.g. ``kill`` or a service manager's stop.
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C raises KeyboardInterrupt.

    A subclass, so every command's Ctrl-C path runs for it too: ``snake run`` vents the
    robot, ``snake train`` stops its workers and keeps its checkpoints.
    """


def _raise_terminated(signum: int, frame) -> None:
    # a second SIGTERM must not cut short the safe-state path the first one started
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated()


@contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` in the main thread while the command runs."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set handlers (main() called from a thread)
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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
