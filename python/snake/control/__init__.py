"""Controllers of the snake robot: C1, AF-/MPF-local, AF-/MPF-learning, C1+.

See :mod:`snake.control.controllers` (one interface, :func:`load_controller`),
:mod:`snake.control.adapters` (learner <-> env adapters), :mod:`snake.control.registry`
(shipped policy files). Importing this package does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "METHODS": "controllers",
    "Controller": "controllers",
    "load_controller": "controllers",
    "available_policies": "registry",
    "policy_path": "registry",
}


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"snake.control.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'snake.control' has no attribute {name!r}")
