"""Learning algorithms of the snake controllers (PPO option-critic); no snake recipes.

The recipes that train the controllers (tasks, warm starts, shipping, evaluation) are
:mod:`snake.training`, which sits above :mod:`snake.control` as rl-zoo sits on SB3.

Submodules
----------
interface
    Flat ``[primitive..., option]`` Box action interface envs implement (torch-free).
policies, buffers, ppoc
    :class:`~snake.learning.ppoc.PPOC` and its policy/buffer (need torch and
    stable-baselines3); :class:`~snake.learning.policies.NumpyOptionActor`, the policy's
    numpy twin for rollouts.
train
    :func:`~snake.learning.train.train` with checkpoints, resume and progress reporting.

Names are exported lazily: ``import snake.learning`` imports neither torch nor SB3;
``from snake.learning import PPOC`` does.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "n_options_of": "interface",
    "option_action_space": "interface",
    "primitive_space_of": "interface",
    "split_option_action": "interface",
    "NumpyOptionActor": "policies",
    "OptionCriticPolicy": "policies",
    "OptionRolloutBuffer": "buffers",
    "PPOC": "ppoc",
    "TrainConfig": "train",
    "train": "train",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"snake.learning.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'snake.learning' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
