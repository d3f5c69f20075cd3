"""``snake/GoalTracking-v0``: obstacle-free goal reaching, the task of C1.

Observation (13, float32): C1's 8 states ``[rho_g (m), v_g (m/s), theta_g (rad),
d theta_g / dt (rad/s), kappa_1..kappa_4 (rad/m)]`` followed by the previous
primitive action (4, in [-1, 1]) and the previous option's K_f.

Action: ``{"tonic": Box(-1, 1, (4,)), "option": Discrete(len(options))}``;
alpha = alpha_scale * tonic, u_e = u_max sigmoid(alpha), u_f = u_max sigmoid(-alpha),
K_f = options[option]. No sensory feedback (p = 0).

Goals follow the curriculum level ``config.reward.level``: distance and direction
(relative to the current heading) drawn from the level's ranges.
"""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np
from gymnasium import spaces

from snake.envs.base import EnvConfig, SnakeEnv, observation_box
from snake.envs.curriculum import CURRICULUM
from snake.envs.reward import RewardConfig


class GoalTrackingEnv(SnakeEnv):
    """Goal reaching without obstacles (C1's training task)."""

    @classmethod
    def default_config(cls) -> EnvConfig:
        return EnvConfig(reward=RewardConfig(level=0))

    def _action_space(self) -> gymnasium.Space:
        return spaces.Dict(
            {
                "tonic": spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32),
                "option": spaces.Discrete(len(self.config.options)),
            }
        )

    def _observation_space(self) -> gymnasium.Space:
        k_max = max(self.config.options)
        return observation_box(np.r_[np.full(4, -1.0), 0.0], np.r_[np.full(4, 1.0), k_max])

    def _level(self):
        return CURRICULUM[min(self.config.reward.level, len(CURRICULUM) - 1)]

    def _goal_from(self, rng, head, heading) -> np.ndarray:
        level = self._level()
        d = rng.uniform(*level.distance)
        ang = heading + np.deg2rad(rng.uniform(*level.angle_deg))
        return head + d * np.array([np.cos(ang), np.sin(ang)])

    def _build_task(self, rng):
        heading = rng.uniform(-np.pi, np.pi)
        robot = self.config.physics.robot
        # place the head so that the robot's COM starts at the origin
        head = 0.5 * robot.total_length * np.array([np.cos(heading), np.sin(heading)])
        return np.zeros((0, 2)), head, heading, None, self._goal_from(rng, head, heading)

    def _sample_goal(self, rng) -> np.ndarray:
        return self._goal_from(rng, self.head, self.heading)

    def _preprocess_action(self, action):
        tonic = np.clip(np.asarray(action["tonic"], dtype=float), -1.0, 1.0)
        option = int(action["option"])
        self.prev_alpha = tonic
        self.prev_option = float(self.config.options[option])
        return tonic, self.prev_option, None, None

    def _compute_obs(self) -> np.ndarray:
        obs = np.concatenate([self.c1_observation(), self.prev_alpha, [self.prev_option]])
        sp = self.observation_space
        return np.clip(obs, sp.low, sp.high).astype(np.float32)


def make_config(**overrides) -> EnvConfig:
    """:meth:`GoalTrackingEnv.default_config` with fields replaced."""
    return dataclasses.replace(GoalTrackingEnv.default_config(), **overrides)
