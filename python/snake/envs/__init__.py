"""Gymnasium environments of the snake robot (paper Sec. "Simulated Training and Evaluation").

``import snake`` (or this package) registers the ids with string entry points; it imports
gymnasium, not PyBullet (PyBullet is imported when an environment is created):

* ``snake/GoalTracking-v0`` -> :class:`snake.envs.goal_tracking.GoalTrackingEnv`
* ``snake/ContactMaze-v0`` -> :class:`snake.envs.contact_maze.ContactMazeEnv`
* ``snake/Escape-v0``, ``snake/SquareWaypoints-v0``, ``snake/TriangleWaypoints-v0``:
  the same class with ``task="escape"`` / ``"square"`` / ``"triangle"`` (2 min episodes)

The entry points (:mod:`snake.training.registered_envs`) give the tuned settings by
default (``preset="paper"``: the paper's values) and a ``Box`` action
(``action_space="dict"``: the option-critic's ``Dict``); docs/envs.md lists ids and presets.
"""

from __future__ import annotations

from snake.registration import ENV_SPECS, TASK_SPECS, register_envs

__all__ = ["ENV_SPECS", "TASK_SPECS", "register_envs"]
