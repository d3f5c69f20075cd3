"""The progress bar of every long ``snake`` command (rich, on stderr).

Any layer may use it (it imports only rich). ``with progress_bar(total, "eval af-local") as
bar: ... bar.advance()``; with ``enabled=False`` the same code runs without a bar. The bar
goes to stderr, so a command's table or JSON on stdout stays clean; on a terminal it
redraws in place, in a log file it is written once when done.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

__all__ = ["Bar", "progress_bar"]


class Bar:
    """One task of a progress display: ``advance``, ``describe``; a no-op when disabled."""

    def __init__(self, progress: Progress | None, task) -> None:
        self._progress = progress
        self._task = task

    def advance(self, n: float = 1) -> None:
        """``n`` more units done."""
        if self._progress is not None:
            self._progress.advance(self._task, n)

    def describe(self, text: str) -> None:
        """Replace the text before the bar (the item being worked on)."""
        if self._progress is not None:
            self._progress.update(self._task, description=text)


@contextlib.contextmanager
def progress_bar(total: float | None, description: str, enabled: bool = True,
                 unit: str = "") -> Iterator[Bar]:
    """A rich progress bar of ``total`` units on stderr while the block runs.

    Parameters
    ----------
    total : float or None
        Units of work (None: unknown, a pulsing bar).
    description : str
        Text before the bar.
    enabled : bool
        False: no output at all (``--no-progress``, tests).
    unit : str
        Shown after the count ("episodes", "trials").
    """
    if not enabled:
        yield Bar(None, None)
        return
    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn()]
    if unit:
        columns.append(TextColumn(unit))
    columns += [TaskProgressColumn(), TimeElapsedColumn(), TextColumn("eta"),
                TimeRemainingColumn()]
    # stderr: stdout carries the command's results; no stdout/stderr redirection, so that
    # log records and prints of the work keep their streams
    with Progress(*columns, console=Console(stderr=True), redirect_stdout=False,
                  redirect_stderr=False, transient=False) as progress:
        yield Bar(progress, progress.add_task(description, total=total))
