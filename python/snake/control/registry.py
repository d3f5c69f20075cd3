"""Shipped policy files (package data in :mod:`snake.policies`).

Each trained policy is ``snake/policies/<name>.safetensors`` (the PPOC policy's weights,
loaded without unpickling, :mod:`snake.learning.policy_file`) with ``<name>.json`` (the
network it belongs to; how it was produced: command, seed, config, steps, wall time,
measured results; and the ``settings`` it runs with, :mod:`snake.control.settings`) and
``<name>_curve.png`` (its training curve). SB3 zips are not shipped: convert a trained
checkpoint with ``tools/convert_policies.py`` (or ship a run's checkpoint with
``python -m snake.training.ship``). Names:
``c1`` (goal tracking), ``r2_af`` / ``r2_mpf`` (learned regulators) and ``c1plus``.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

__all__ = [
    "POLICY_NAMES",
    "available_policies",
    "policy_metadata",
    "policy_path",
]

#: Policy file stem of each learned component.
POLICY_NAMES = {"c1": "c1", "r2_af": "r2_af", "r2_mpf": "r2_mpf", "c1+": "c1plus"}


def _file(stem: str, suffix: str) -> Path:
    ref = resources.files("snake.policies") / f"{stem}{suffix}"
    return Path(str(ref))


#: Suffix of a shipped policy's weights (:data:`snake.learning.policy_file.POLICY_SUFFIX`).
SHIPPED_SUFFIX = ".safetensors"


def policy_path(name: str) -> Path:
    """Path of the shipped weights of ``name`` (a key of :data:`POLICY_NAMES`).

    Raises
    ------
    FileNotFoundError
        If that policy is not shipped (not trained yet).
    """
    if name not in POLICY_NAMES:
        raise ValueError(f"unknown policy {name!r}; choose from {sorted(POLICY_NAMES)}")
    path = _file(POLICY_NAMES[name], SHIPPED_SUFFIX)
    if not path.is_file():
        if path.with_suffix(".zip").is_file():
            raise FileNotFoundError(
                f"the shipped policy {name!r} is an SB3 zip ({path.with_suffix('.zip').name}); "
                "convert it with `python tools/convert_policies.py` (docs/policies.md)")
        raise FileNotFoundError(
            f"no shipped policy {name!r} ({path.name}); train it with `snake train` "
            "(see docs/controllers.md)")
    return path


def policy_metadata(name: str) -> dict:
    """The JSON metadata shipped next to the policy ``name``."""
    path = policy_path(name).with_suffix(".json")
    return json.loads(path.read_text())


def available_policies() -> list[str]:
    """Names of the policies that are shipped."""
    return [n for n, stem in POLICY_NAMES.items() if _file(stem, SHIPPED_SUFFIX).is_file()]
