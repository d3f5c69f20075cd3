"""The progress bar of every long ``snake`` command (rich, on stderr).

Any layer may use it (it imports only rich). A command opens the bar, ``with
progress_bar(total, "eval af-local") as bar: ... bar.advance()``; code deep inside the work
(an experiment's episode, an envelope trial, a calibrated sensor) calls :func:`tick`, which
advances the bar that is open, if any, and does nothing otherwise. The bar goes to stderr,
so a command's table or JSON on stdout stays clean; by default it is shown only when stderr
is a terminal (not in logs, pipes or tests).
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import sys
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

__all__ = ["Bar", "expect", "progress_bar", "tick"]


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

    def expect(self, total: float) -> None:
        """Set the number of units (once the work knows it)."""
        if self._progress is not None:
            self._progress.update(self._task, total=total)


#: The bar of the innermost open :func:`progress_bar` (None: none open).
_ACTIVE: contextvars.ContextVar[Bar | None] = contextvars.ContextVar("snake_progress_bar",
                                                                    default=None)


def tick(n: float = 1, text: str | None = None) -> None:
    """Advance the open progress bar by ``n`` (and show ``text``); a no-op without one."""
    bar = _ACTIVE.get()
    if bar is not None:
        if text is not None:
            bar.describe(text)
        bar.advance(n)


def expect(total: float) -> None:
    """Tell the open progress bar how many units there are; a no-op without one."""
    bar = _ACTIVE.get()
    if bar is not None:
        bar.expect(total)


@contextlib.contextmanager
def progress_bar(total: float | None, description: str, enabled: bool | None = None,
                 unit: str = "") -> Iterator[Bar]:
    """A rich progress bar of ``total`` units on stderr while the block runs.

    Parameters
    ----------
    total : float or None
        Units of work (None: unknown, a pulsing bar).
    description : str
        Text before the bar.
    enabled : bool, optional
        False: no output at all (``--no-progress``); None: only if stderr is a terminal.
    unit : str
        Shown after the count ("episodes", "trials").
    """
    if enabled is None:
        enabled = _is_terminal(sys.stderr)
    if not enabled:
        token = _ACTIVE.set(Bar(None, None))
        try:
            yield _ACTIVE.get()
        finally:
            _ACTIVE.reset(token)
        return
    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn()]
    if unit:
        columns.append(TextColumn(unit))
    columns += [TaskProgressColumn(), TimeElapsedColumn(), TextColumn("eta"),
                TimeRemainingColumn()]
    # stderr: stdout carries the command's results. Writes to stderr while the bar is up
    # (log records included) are printed above it instead of through it.
    terminal = sys.stderr
    with Progress(*columns, console=Console(stderr=True), redirect_stdout=False,
                  redirect_stderr=True, transient=False) as progress:
        task = progress.add_task(description, total=total)
        bar = Bar(progress, task)
        token = _ACTIVE.set(bar)
        handlers = [h for h in logging.getLogger().handlers
                    if isinstance(h, logging.StreamHandler) and h.stream is terminal]
        for h in handlers:
            h.setStream(sys.stderr)  # rich's proxy of stderr
        try:
            yield bar
        finally:
            for h in handlers:
                h.setStream(terminal)
            _ACTIVE.reset(token)
            if progress.tasks[0].total is None:  # unknown total: done is all there was
                progress.update(task, total=progress.tasks[0].completed)


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # replaced or closed stream
        return False
