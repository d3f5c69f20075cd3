"""File modes of the files the package writes: they follow the user's umask.

``tempfile.mkstemp`` creates its file 0600 and some writers (safetensors) do too; a file
renamed into place from there would be unreadable by the user's group and others although
the umask (e.g. 022) allows it. :func:`follow_umask` gives such a file the mode
``open()`` would have given it: ``0o666 & ~umask``.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

__all__ = ["follow_umask", "new_file_mode", "umask"]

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
