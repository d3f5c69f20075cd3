"""The ``snake`` sub-commands, one module each, and their lazy registration.

As in rl-baselines3-zoo's ``cli.py``, a table maps each command name to its module and
the module is imported only for the command that runs (or whose ``--help`` is asked for):
``snake --help`` and ``snake keygen`` load neither torch nor OpenCV. The other commands
are registered by name and help line only.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence

__all__ = ["add_commands"]


def add_commands(subparsers: argparse._SubParsersAction, helps: Mapping[str, str],
                 add: Callable[[argparse._SubParsersAction, str, Sequence[str] | None], None],
                 words: Sequence[str] | None) -> None:
    """Register the commands ``helps`` names (name -> help line), in its order.

    Parameters
    ----------
    subparsers
        Where the commands go.
    helps
        Command name -> the one-line help of the command list.
    add
        ``add(subparsers, name, rest)`` adds command ``name``'s full parser (importing its
        module); ``rest`` are the command words after ``name`` (None: all of them).
    words
        The command words of the command line (``["experiment", "maze"]``): only the
        command ``words[0]`` gets its full parser. None: every command does (the whole
        tree, for the docs and their tests).
    """
    for name, help_line in helps.items():
        if words is None:
            add(subparsers, name, None)
        elif words and words[0] == name:
            add(subparsers, name, words[1:])
        else:  # listed in the parent's --help; never parsed (main loads the one it runs)
            subparsers.add_parser(name, help=help_line, add_help=False)
