"""The YAML config files of the training recipes and the experiments: one reader.

Both use the rl-baselines3-zoo layout, a top-level entry named after the recipe or the
experiment holding its settings (``snake/configs/c1.yml``: ``c1: {...}``;
``snake/configs/experiments/maze.yml``: ``maze: {...}``), and ``--set key=value``
overrides whose value is YAML. What a setting may hold is checked by each user
(:mod:`snake.training.configs`, :mod:`snake.experiments.config`).
"""

from __future__ import annotations

import re
from collections.abc import Collection
from typing import Any

import yaml

__all__ = ["parse_assignment", "read_entry"]

_FLOAT = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def read_entry(where: str, text: str, name: str, others: Collection[str] = ()) -> dict[str, Any]:
    """The ``name`` entry (a mapping) of a config file's YAML text.

    Parameters
    ----------
    where : str
        The file, for the messages.
    text : str
        Its content.
    name : str
        The entry to read.
    others : collection of str
        Other top-level entries the file may hold (ignored here).

    Raises
    ------
    ValueError
        ``"<where>: <problem>"``: not YAML, no ``name`` mapping, an unknown entry.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"{where}: not valid YAML: {err}") from err
    if not isinstance(data, dict) or name not in data:
        raise ValueError(f"{where}: expected a mapping with the entry {name!r} "
                         "(rl-baselines3-zoo layout, docs/configs.md)")
    unknown = set(data) - {name, *others}
    if unknown:
        raise ValueError(f"{where}: unknown entries {sorted(unknown)} (allowed: "
                         f"{sorted({name, *others})})")
    entry = data[name]
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: {name!r} must be a mapping")
    return dict(entry)


def parse_assignment(text: str) -> tuple[list[str], Any]:
    """``"a.b=value"`` -> ``(["a", "b"], value)``; the value is YAML (``1e-4`` is a float).

    Raises
    ------
    ValueError
        Without ``=`` or with an empty key.
    """
    key, sep, value = text.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", p) for p in parts):
        raise ValueError(f"--set expects key=value with a dotted key, got {text!r}")
    value = value.strip()
    if _FLOAT.match(value):  # YAML 1.1 reads 1e-4 as a string
        parsed: Any = float(value) if any(c in value for c in ".eE") else int(value)
    else:
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise ValueError(f"--set {key}: value is not valid YAML: {err}") from err
    return parts, parsed
