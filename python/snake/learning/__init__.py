"""Learning algorithms for the snake controllers (PPO option-critic, FOC action map).

Submodules
----------
interface
    Flat ``[primitive..., option]`` Box action interface envs implement (torch-free).
foc
    Free-response oscillation constrained map ``alpha -> (u_e, u_f)`` (numpy only).
toy_envs
    Small gymnasium envs where options matter (torch-free).
policies, buffers, ppoc
    :class:`~snake.learning.ppoc.PPOC` and its policy/buffer (need torch and
    stable-baselines3).
train
    :func:`~snake.learning.train.train` with checkpoints, resume and progress reporting.
warm_start
    Behaviour-cloning warm starts: C1 from a steering teacher, R2 from the local reflex
    (needs torch).

Names are exported lazily: ``import snake.learning`` imports neither torch nor SB3;
``from snake.learning import PPOC`` does.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "DEFAULT_KF_OPTIONS": "interface",
    "OptionValueWrapper": "interface",
    "n_options_of": "interface",
    "option_action_space": "interface",
    "primitive_space_of": "interface",
    "split_option_action": "interface",
    "FocActionMap": "foc",
    "foc_tonic_inputs": "foc",
    "RegimeGearEnv": "toy_envs",
    "OptionCriticPolicy": "policies",
    "OptionRolloutBuffer": "buffers",
    "PPOC": "ppoc",
    "run_episodes": "ppoc",
    "TrainConfig": "train",
    "train": "train",
    "CloneWarmStart": "warm_start",
    "Demonstrations": "warm_start",
    "ReflexTeacher": "warm_start",
    "ReflexWarmStart": "warm_start",
    "SteeringWarmStart": "warm_start",
    "behaviour_clone": "warm_start",
    "collect_demonstrations": "warm_start",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"snake.learning.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'snake.learning' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
