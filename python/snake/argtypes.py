"""Range-checked ``argparse`` argument types shared by every ``snake`` sub-command.

Standard library only, so any layer's ``add_parser`` may use it. Each factory
returns a ``type=`` callable that raises ``argparse.ArgumentTypeError`` with a
one-line message ("must be a finite number > 0, got 'inf'"); argparse turns that
into ``snake COMMAND: error: argument --x: ...`` and exit code 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path


def number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    integer: bool = False,
    lo_open: bool = False,
) -> Callable[[str], float | int]:
    """A finite float (or int) in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``).

    ``None`` bounds are open-ended; NaN and +-inf are always refused.
    """
    kind = "an integer" if integer else "a finite number"
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"<= {hi:g}")
    wanted = kind + (" " + " and ".join(parts) if parts else "")

    def parse(text: str) -> float | int:
        try:
            value = int(text, 10) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}") from None
        ok = math.isfinite(value)
        ok = ok and (lo is None or (value > lo if lo_open else value >= lo))
        ok = ok and (hi is None or value <= hi)
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}")
        return value

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in errors
    return parse


#: Common cases.
positive_float = number(0.0, lo_open=True)
finite_float = number()
positive_int = number(1, integer=True)
nonnegative_int = number(0, integer=True)
nonnegative_float = number(0.0)


def output_file(text: str) -> str:
    """A path a file can be written to, checked before any work starts.

    Not a directory, in an existing directory, and writable: probed by opening it for
    appending (an existing file is not changed; a new empty one is removed again).
    """
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a directory, expected a file name")
    parent = path.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r}: the directory {str(parent)!r} does not exist")
    existed = path.exists()
    try:
        with open(path, "a", encoding="utf-8"):
            pass
    except OSError as err:
        raise argparse.ArgumentTypeError(f"{text!r}: cannot write: {err.strerror}") from None
    if not existed:
        path.unlink(missing_ok=True)
    return text


def input_file(text: str) -> str:
    """An existing regular file (checked before any work starts)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a directory, expected a file")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text!r} does not exist")
    return text


def input_file_from(command: str):
    """:func:`input_file` whose error for a missing file names the ``command`` that makes it
    (``input_file_from("snake camera calibrate")``)."""

    def check(text: str) -> str:
        if not Path(text).exists():
            raise argparse.ArgumentTypeError(f"{text!r} does not exist: make it with {command}")
        return input_file(text)

    return check


def output_dir(text: str) -> Path:
    """A directory to create or reuse: refused if it exists as a file."""
    if Path(text).exists() and not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a directory")
    return Path(text)


def json_text(data: object) -> str:
    """Strict JSON text (indented, trailing newline) of a command's ``--json`` output.

    Non-finite floats (an undefined statistic) become ``null``, numpy scalars and
    arrays plain numbers and lists; the text never holds NaN or Infinity.
    """
    import json

    def clean(value: object) -> object:
        if isinstance(value, dict):
            return {str(k): clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        if hasattr(value, "tolist"):  # numpy scalar or array
            return clean(value.tolist())
        if isinstance(value, float) and not math.isfinite(value):
            return None
        return value

    return json.dumps(clean(data), indent=2, allow_nan=False) + "\n"
