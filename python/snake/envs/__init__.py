"""Gymnasium environments of the snake robot (paper Sec. "Simulated Training and Evaluation").

Importing this package registers the ids (it imports gymnasium, not PyBullet;
PyBullet is imported when an environment is created):

* ``snake/GoalTracking-v0`` -> :class:`snake.envs.goal_tracking.GoalTrackingEnv`
* ``snake/ContactMaze-v0`` -> :class:`snake.envs.contact_maze.ContactMazeEnv`
* ``snake/Escape-v0``, ``snake/SquareWaypoints-v0``, ``snake/TriangleWaypoints-v0``:
  the same class with ``task="escape"`` / ``"square"`` / ``"triangle"`` (2 min episodes)

Without importing it first, ``gymnasium.make("snake.envs:snake/ContactMaze-v0")``
imports it on the fly.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

#: Control steps per episode before truncation (30 s and 60 s at 20 ms).
ENV_SPECS = {
    "snake/GoalTracking-v0": ("snake.envs.goal_tracking:GoalTrackingEnv", 1500),
    "snake/ContactMaze-v0": ("snake.envs.contact_maze:ContactMazeEnv", 3000),
}
#: Ids that are ContactMaze with another ``task`` (id -> (task, control steps)).
TASK_SPECS = {
    "snake/Escape-v0": ("escape", 6000),
    "snake/SquareWaypoints-v0": ("square", 6000),
    "snake/TriangleWaypoints-v0": ("triangle", 6000),
}


def register_envs() -> None:
    """Register the snake ids with Gymnasium (idempotent)."""
    for env_id, (entry_point, steps) in ENV_SPECS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=steps)
    for env_id, (task, steps) in TASK_SPECS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point="snake.envs.contact_maze:ContactMazeEnv",
                max_episode_steps=steps,
                kwargs={"task": task},
            )


register_envs()

__all__ = ["ENV_SPECS", "TASK_SPECS", "register_envs"]
