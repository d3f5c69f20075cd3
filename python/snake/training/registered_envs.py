"""Entry points of the registered Gymnasium ids: tuned defaults, presets and Box actions.

``import snake`` registers the ids (:mod:`snake.envs`, string entry points, no PyBullet
import); ``gymnasium.make(id)`` calls :func:`make_goal_tracking` or
:func:`make_contact_maze` here, which build the env with

* the **preset** settings (keyword ``preset``, see docs/envs.md):

  - ``"tuned"`` (default) -- what the project trains and evaluates with: the
    :class:`~snake.control.settings.ControllerSettings` of new policies plus nominal
    physics, i.e. :data:`snake.training.train_tasks.C1_ENV_OVERRIDES`; the maze's
    default tonic policy (``feedback_owner="regulator"``) is C1's steering teacher
    (:func:`snake.training.train_tasks.c1_teacher`).
  - ``"paper"`` -- the paper's literal values (:data:`PAPER_SETTINGS`: 20 ms control
    step, K_f 0.5-1.5, alpha = 4 a, p unscaled, the global event trigger, no jam grace)
    with the Table II domain randomization on.

  Keyword arguments (``EnvConfig`` fields, ``feedback_owner``, ``task``, ...) override the
  preset; a full ``config=EnvConfig(...)`` replaces it (and excludes ``preset``).
* a **Box action** (keyword ``action_space``): ``"box"`` (default) maps the option-critic's
  ``Dict(tonic, option[, termination])`` to one ``Box`` ``[a_1..a_4, o]`` with
  ``a`` in [-1, 1] and ``o`` in [0, n_options - 1] (rounded and clipped to the option
  index, :func:`snake.learning.interface.split_option_action`; the maze's termination
  entry zeta_14 is sent as 0), so plain SB3 algorithms train on every id. ``"dict"``
  keeps the option-critic's ``Dict`` action. R2's maze (``feedback_owner="regulator"``)
  already acts through ``Box(-1, 1, (4,))``; both values leave it unchanged.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from snake.control.adapters import FlatOptionAction
from snake.control.settings import LEGACY_CONTROL_DT, ControllerSettings
from snake.envs.base import EnvConfig
from snake.envs.contact_maze import ContactMazeEnv
from snake.envs.goal_tracking import GoalTrackingEnv
from snake.training.train_tasks import C1_ENV_OVERRIDES, c1_teacher

__all__ = [
    "ACTION_SPACES",
    "PAPER_SETTINGS",
    "PRESETS",
    "make_contact_maze",
    "make_goal_tracking",
    "preset_overrides",
]

#: Values of the ``preset`` keyword of the registered ids.
PRESETS = ("tuned", "paper")
#: Values of the ``action_space`` keyword of the registered ids.
ACTION_SPACES = ("box", "dict")
#: The paper's settings: the record of the policies trained before settings were
#: recorded (:meth:`ControllerSettings.from_env_overrides` of an empty record), i.e. the
#: paper's 20 ms time step, K_f options 0.5-1.5, the global event trigger ||f|| > eps,
#: p entering the CPG unscaled (feedback gain 1), alpha_scale 4 and no jam grace.
PAPER_SETTINGS = ControllerSettings.from_env_overrides({}, control_dt=LEGACY_CONTROL_DT)


def preset_overrides(preset: str) -> dict[str, Any]:
    """``EnvConfig`` fields of a preset (see the module docstring).

    Parameters
    ----------
    preset : {"tuned", "paper"}

    Returns
    -------
    dict
        Keyword arguments of the snake envs.
    """
    if preset == "tuned":
        return dict(C1_ENV_OVERRIDES)
    if preset == "paper":
        return PAPER_SETTINGS.env_overrides()  # randomization stays on (EnvConfig default)
    raise ValueError(f"preset must be one of {PRESETS}, got {preset!r}")


def _kwargs(preset: str | None, config: EnvConfig | None, kwargs: dict) -> dict:
    if config is not None:
        if preset is not None:
            raise ValueError("give either preset or a full config, not both")
        return {"config": config, **kwargs}
    return {**preset_overrides(preset or "tuned"), **kwargs}


def _wrap(env: gym.Env, action_space: str) -> gym.Env:
    if action_space not in ACTION_SPACES:
        raise ValueError(f"action_space must be one of {ACTION_SPACES}, got {action_space!r}")
    if action_space == "box" and isinstance(env.action_space, gym.spaces.Dict):
        return FlatOptionAction(env)
    return env


def make_goal_tracking(preset: str | None = None, action_space: str = "box",
                       config: EnvConfig | None = None, **kwargs: Any) -> gym.Env:
    """``snake/GoalTracking-v0`` (:class:`snake.envs.goal_tracking.GoalTrackingEnv`).

    Parameters
    ----------
    preset : {"tuned", "paper"}, optional
        Settings (default ``"tuned"``); not with ``config``.
    action_space : {"box", "dict"}
        ``"box"``: ``Box(5,)`` ``[a_1..a_4, option]``; ``"dict"``: ``Dict(tonic, option)``.
    config : EnvConfig, optional
        Complete settings instead of a preset.
    **kwargs
        ``render_mode``, ``gui`` and :class:`~snake.envs.base.EnvConfig` fields.
    """
    return _wrap(GoalTrackingEnv(**_kwargs(preset, config, kwargs)), action_space)


def make_contact_maze(preset: str | None = None, action_space: str = "box",
                      config: EnvConfig | None = None, **kwargs: Any) -> gym.Env:
    """``snake/ContactMaze-v0`` and its tasks (:class:`snake.envs.contact_maze.ContactMazeEnv`).

    Parameters
    ----------
    preset : {"tuned", "paper"}, optional
        Settings (default ``"tuned"``, whose R2 maze runs C1's steering teacher as the
        tonic policy unless ``tonic_policy`` is given); not with ``config``.
    action_space : {"box", "dict"}
        For ``feedback_owner`` ``"local"`` / ``"none"``: ``"box"`` gives ``Box(5,)``
        ``[a_1..a_4, option]`` (termination entry 0), ``"dict"`` the
        ``Dict(tonic, option, termination)``. R2's action is a ``Box(4,)`` either way.
    config : EnvConfig, optional
        Complete settings instead of a preset.
    **kwargs
        ``feedback_owner``, ``tonic_policy``, ``task``, ``maze``, ``render_mode``, ... and
        :class:`~snake.envs.base.EnvConfig` fields.
    """
    kwargs = _kwargs(preset, config, kwargs)
    tuned = config is None and (preset or "tuned") == "tuned"
    if tuned and kwargs.get("feedback_owner", "regulator") == "regulator":
        kwargs.setdefault("tonic_policy", c1_teacher())
    return _wrap(ContactMazeEnv(**kwargs), action_space)
