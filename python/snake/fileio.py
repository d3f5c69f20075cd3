"""Writing and reading the package's files: atomic replacement, strict JSON, file modes.

:func:`atomic_open` is the one way a file is replaced (checkpoints, models, run state):
written to a temporary sibling, flushed to disk, renamed over the target. :func:`loads_json`
and :func:`read_json` read strict JSON (no NaN / Infinity unless asked, a one-line
ValueError for every problem), as the files may come from outside.

``tempfile.mkstemp`` creates its file 0600 and some writers (safetensors) do too; a file
renamed into place from there would be unreadable by the user's group and others although
the umask (e.g. 022) allows it. :func:`follow_umask` gives such a file the mode
``open()`` would have given it: ``0o666 & ~umask``.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_open", "atomic_write_text", "dumps_json", "follow_umask", "loads_json",
           "new_file_mode", "read_json", "read_text", "umask"]

_lock = threading.Lock()


def umask() -> int:
    """The process's umask, without changing it (Linux: ``/proc/self/status``)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _lock:  # elsewhere the only way to read it is to set it and set it back
        mask = os.umask(0o077)
        os.umask(mask)
    return mask


def new_file_mode() -> int:
    """Mode of a new regular file under the current umask (``0o666 & ~umask``)."""
    return 0o666 & ~umask()


def follow_umask(target: int | str | os.PathLike) -> None:
    """Set a file's mode to :func:`new_file_mode`.

    Parameters
    ----------
    target : int, str or os.PathLike
        An open file descriptor (e.g. from ``tempfile.mkstemp``) or a path.
    """
    mode = new_file_mode()
    if isinstance(target, int):
        os.fchmod(target, mode)
    else:
        os.chmod(target, mode)


@contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """A new file that replaces ``path`` in one step when the ``with`` block ends.

    The file is a temporary sibling of ``path`` (its directory must exist), flushed and
    fsync'ed, then renamed over ``path`` (``os.replace``): a reader sees the old content or
    the new, never half a file. If the block raises, the temporary file is removed and
    ``path`` is left as it was. The file's mode follows the umask (:func:`follow_umask`).

    Parameters
    ----------
    path : str or os.PathLike
        The file to create or replace.
    mode : {"w", "wb"}
        Text (UTF-8) or binary.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        follow_umask(fd)  # mkstemp's 0600 would outlive the rename
        with os.fdopen(fd, mode, **({"encoding": "utf-8"} if mode == "w" else {})) as out:
            yield out
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Replace ``path``'s content by ``text`` in one step (:func:`atomic_open`)."""
    with atomic_open(path, "w") as out:
        out.write(text)


def dumps_json(data: Any) -> str:
    """Strict JSON text (indented, trailing newline): NaN / Infinity raise ValueError."""
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not valid JSON (non-finite numbers are not allowed)")


def loads_json(text: str, allow_nan: bool = False) -> Any:
    """Parse strict JSON: ValueError on syntax errors, deep nesting and (unless
    ``allow_nan``) NaN / Infinity."""
    try:
        return json.loads(text, **({} if allow_nan else {"parse_constant": _reject_constant}))
    except json.JSONDecodeError as err:
        raise ValueError(f"invalid JSON: {err}") from None
    except RecursionError:
        raise ValueError("invalid JSON: nested too deeply") from None


def read_text(path: str | os.PathLike) -> str:
    """UTF-8 text of a file; ValueError (one line, no traceback) if it cannot be read."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except IsADirectoryError:
        raise ValueError("is a directory, expected a file") from None
    except OSError as err:
        raise ValueError(f"cannot read: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise ValueError(f"not UTF-8 text (byte {err.start})") from None


def read_json(path: str | os.PathLike, max_bytes: int | None = None,
              allow_nan: bool = False) -> Any:
    """The strict JSON document in ``path`` (:func:`loads_json`).

    Raises
    ------
    ValueError
        ``"<path>: <problem>"``: unreadable, larger than ``max_bytes``, not UTF-8 or not
        strict JSON.
    """
    try:
        if max_bytes is not None and Path(path).is_file() \
                and Path(path).stat().st_size > max_bytes:
            raise ValueError(f"larger than {max_bytes} bytes")
        return loads_json(read_text(path), allow_nan=allow_nan)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
