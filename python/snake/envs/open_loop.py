"""Open-loop driving of the robot through the envs' control path, for identification.

:class:`OpenLoopEnv` takes the CPG's inputs directly: per-link tonic biases alpha
(before the tonic map ``u_e = u_max sigmoid(alpha)``), the frequency ratio K_f and the
sensory feedback p_e, p_f. Everything after that (feedback gain, CPG, actuation, valves,
physics) is :class:`snake.envs.base.SnakeEnv`'s, the same code the learned controllers run
through. The scripted trials of :mod:`snake.experiments.envelope` use it.

Action (13, float64): ``[alpha_1..4, K_f, p_e_1..4, p_f_1..4]`` (``alpha_scale`` is set to
:data:`ALPHA_LIMIT`, so the tonic map sees ``alpha`` itself).
Observation (14, float64): ``[B1..B5 x, y (10), link angles L1..L4 (rad)]``.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from snake.envs.base import EnvConfig, SnakeEnv
from snake.sim.robot import N_BODIES, N_LINKS

#: Largest |alpha| accepted (the tonic map is flat beyond: sigmoid(12) = 1 - 6e-6).
ALPHA_LIMIT = 12.0
#: Largest K_f accepted (10 x the paper's nominal 1).
KF_LIMIT = 10.0


class OpenLoopEnv(SnakeEnv):
    """The robot among fixed cylinders, driven by scripted CPG inputs.

    Parameters
    ----------
    config : EnvConfig, optional
        ``randomization=None`` by default (nominal physics).
    obstacles : ndarray, shape (M, 2), optional
        Cylinder centres [m].
    start : array_like, shape (2,)
        Head COM at reset [m].
    heading : float
        Heading of the straight robot at reset [rad].
    **overrides
        Fields of :class:`EnvConfig`.
    """

    def __init__(self, config: EnvConfig | None = None, obstacles=None, start=(0.0, 0.0),
                 heading: float = 0.0, **overrides):
        self.obstacles = np.zeros((0, 2)) if obstacles is None else np.asarray(
            obstacles, float).reshape(-1, 2)
        self.start = np.asarray(start, float).reshape(2)
        self.start_heading = float(heading)
        # the action is alpha itself: the tonic map's scale is the accepted alpha range
        overrides["alpha_scale"] = ALPHA_LIMIT
        super().__init__(config, None, False, **overrides)

    @classmethod
    def default_config(cls) -> EnvConfig:
        return EnvConfig(randomization=None, jam_time=1e9)

    def _action_space(self) -> gymnasium.Space:
        low = np.r_[np.full(N_LINKS, -ALPHA_LIMIT), 1e-3, np.zeros(2 * N_LINKS)]
        high = np.r_[np.full(N_LINKS, ALPHA_LIMIT), KF_LIMIT, np.ones(2 * N_LINKS)]
        return spaces.Box(low, high, dtype=np.float64)

    def _observation_space(self) -> gymnasium.Space:
        return spaces.Box(-np.inf, np.inf, shape=(2 * N_BODIES + N_LINKS,), dtype=np.float64)

    def _build_task(self, rng):
        goal = self.start + 100.0 * np.array([np.cos(self.start_heading),
                                              np.sin(self.start_heading)])
        return self.obstacles, self.start, self.start_heading, None, goal

    def _sample_goal(self, rng) -> np.ndarray:
        return self.goal

    def _preprocess_action(self, action):
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (13,) or not np.isfinite(a).all():
            raise ValueError(f"action must be 13 finite values, got {a!r}")
        if not self.action_space.contains(a):
            raise ValueError(f"action outside {self.action_space}: {a!r}")
        tonic = a[:N_LINKS] / ALPHA_LIMIT  # alpha = alpha_scale * tonic (alpha_scale forced)
        return tonic, float(a[N_LINKS]), a[N_LINKS + 1:N_LINKS + 5], a[N_LINKS + 5:]

    def _compute_reward(self) -> float:
        return 0.0

    def _compute_obs(self) -> np.ndarray:
        return np.concatenate([self.sim.robot.state.pos.reshape(-1),
                               self.sim.robot.link_angles()])
