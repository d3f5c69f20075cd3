"""The Gymnasium ids of the snake robot, registered by ``import snake``.

String entry points only: registering imports gymnasium, not PyBullet, torch or the env
modules; ``gymnasium.make`` imports them (:mod:`snake.training.registered_envs`: tuned
defaults or ``preset="paper"``, Box or ``action_space="dict"`` actions). The ids and
presets are listed in docs/envs.md. SubprocVecEnv workers re-import the main script, so a
script that imports snake registers the ids in its workers too.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

#: Control steps per episode before truncation (30 s and 60 s at 20 ms).
ENV_SPECS = {
    "snake/GoalTracking-v0": ("snake.training.registered_envs:make_goal_tracking", 1500),
    "snake/ContactMaze-v0": ("snake.training.registered_envs:make_contact_maze", 3000),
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
                entry_point=ENV_SPECS["snake/ContactMaze-v0"][0],
                max_episode_steps=steps,
                kwargs={"task": task},
            )


register_envs()

__all__ = ["ENV_SPECS", "TASK_SPECS", "register_envs"]
