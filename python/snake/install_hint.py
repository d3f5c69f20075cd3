"""The ``pip install`` line that brings an optional extra into *this* installation.

The distribution ``soft-snake-cpg`` is not on the package index yet: an extra is installed
from the source it came from. :func:`extra_install_command` reads where that was from the
installation's own record (``direct_url.json``, PEP 610): a local checkout (editable or not)
gives ``pip install "/path/to/checkout[extra]"``, an index install
``pip install "soft-snake-cpg[extra]"``. Standard library only.
"""

from __future__ import annotations

import importlib.metadata
import json
from urllib.parse import unquote, urlparse

__all__ = ["DISTRIBUTION", "extra_install_command", "missing_extra_message"]

#: The distribution that installs the ``snake`` package.
DISTRIBUTION = "soft-snake-cpg"


def _source_dir() -> str | None:
    """The local directory this installation was built from, or None (index, unknown)."""
    try:
        text = importlib.metadata.distribution(DISTRIBUTION).read_text("direct_url.json")
    except importlib.metadata.PackageNotFoundError:
        return None
    if not text:
        return None
    try:
        record = json.loads(text)
    except ValueError:
        return None
    url = record.get("url") if isinstance(record, dict) else None
    if not isinstance(url, str) or "dir_info" not in record:
        return None  # an archive or a VCS URL: no directory to point at
    parsed = urlparse(url)
    return unquote(parsed.path) if parsed.scheme == "file" and parsed.path else None


def extra_install_command(extra: str) -> str:
    """``pip install "...[extra]"`` for this installation (its checkout, else the index)."""
    source = _source_dir()
    return f'pip install "{source or DISTRIBUTION}[{extra}]"'


def missing_extra_message(what: str, module: str, extra: str) -> str:
    """One line: ``what`` needs ``module``, and the command that installs it here."""
    return f"{what} needs {module}: {extra_install_command(extra)}"
