"""Small environments where the choice of option matters (torch-free; used by the tests).

:class:`RegimeGearEnv` mimics the structure of the snake task at toy scale: an option
is a "gear" (a speed multiplier, like the CPG frequency ratio ``K_f``) and the primitive
action is a continuous command that is multiplied by the gear. Which gear is best depends
on a regime that is observed and flips at random times, so the agent must (1) pick the
gear that matches the regime, (2) pick a primitive action that depends on both, and
(3) terminate its option when the regime flips.

Registered with gymnasium as ``"snake.learning.toy_envs:RegimeGear-v0"`` (importing the
module registers ``"RegimeGear-v0"``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from snake.learning.interface import option_action_space, split_option_action

__all__ = ["RegimeGearEnv", "make_regime_gear_env"]


class RegimeGearEnv(gym.Env):
    """Two-regime "gear box" task with two options.

    Each step, with regime ``r`` in {0, 1}, option (gear) ``o`` and primitive action
    ``a`` in [-1, 1], the reward is

    ``reward = -(gears[o] * (a + noise_std * eps) - targets[r]) ** 2``,  ``eps ~ N(0, 1)``.

    With the defaults ``gears = (0.5, 2.0)``, ``targets = (-0.4, 1.6)``,
    ``noise_std = 0.3``:

    * regime 0: both gears reach the target (``a = -0.8`` or ``-0.2``), but the execution
      noise is scaled by the gear, so gear 0 costs ``0.5**2 * 0.09 = 0.0225`` per step and
      gear 1 costs ``4 * 0.09 = 0.36``: option 0 is better by 0.34 per step;
    * regime 1: only gear 1 reaches 1.6 (``a = 0.8``, cost 0.36); gear 0 saturates at
      0.5 (cost >= 1.21): option 1 is better by >= 0.85 per step.

    The best expected return of an episode of 32 steps is therefore about
    ``-32 * (0.0225 + 0.36) / 2 = -6.1`` (half the time in each regime).

    Parameters
    ----------
    episode_length : int, default 32
        Steps per episode; the last step returns ``truncated=True``.
    flip_prob : float, default 0.1
        Probability per step that the regime flips (expected 3.2 flips per episode).
    gears, targets : tuple of float, default (0.5, 2.0), (-0.4, 1.6)
        Option multipliers and regime targets (unitless).
    noise_std : float, default 0.3
        Std of the execution noise added to ``a`` before the gear.

    Notes
    -----
    Observation, shape (2,), float32: ``[2 r - 1, t / episode_length]``.
    Action: ``[a, o]`` (see :mod:`snake.learning.interface`). ``info`` holds
    ``"regime"`` and ``"option"`` (ints) of the step.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        episode_length: int = 32,
        flip_prob: float = 0.1,
        gears: tuple[float, float] = (0.5, 2.0),
        targets: tuple[float, float] = (-0.4, 1.6),
        noise_std: float = 0.3,
    ) -> None:
        super().__init__()
        if episode_length < 1 or not 0.0 <= flip_prob <= 1.0:
            raise ValueError("episode_length >= 1 and flip_prob in [0, 1] required")
        self.episode_length = int(episode_length)
        self.flip_prob = float(flip_prob)
        self.gears = np.asarray(gears, dtype=np.float64)
        self.targets = np.asarray(targets, dtype=np.float64)
        self.noise_std = float(noise_std)
        self.n_options = self.gears.size
        self.observation_space = spaces.Box(
            low=np.array([-1.0, 0.0], dtype=np.float32),
            high=np.array([1.0, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        self.action_space = option_action_space([-1.0], [1.0], self.n_options)
        self._t = 0
        self._regime = 0

    def _obs(self) -> np.ndarray:
        return np.array([2.0 * self._regime - 1.0, self._t / self.episode_length], dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in a uniformly drawn regime; ``options={"regime": r}`` forces it."""
        super().reset(seed=seed)
        self._t = 0
        if options is not None and "regime" in options:
            self._regime = int(options["regime"])
        else:
            self._regime = int(self.np_random.integers(2))
        return self._obs(), {"regime": self._regime}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``[a, o]``; returns ``(obs, reward, terminated=False, truncated, info)``."""
        primitive, option = split_option_action(action, self.n_options)
        a = float(np.clip(primitive[0], -1.0, 1.0))
        eps = float(self.np_random.standard_normal())
        effect = self.gears[option] * (a + self.noise_std * eps)
        reward = -((effect - self.targets[self._regime]) ** 2)
        info = {"regime": self._regime, "option": option}
        self._t += 1
        if self.np_random.random() < self.flip_prob:
            self._regime = 1 - self._regime
        truncated = self._t >= self.episode_length
        return self._obs(), float(reward), False, truncated, info


def make_regime_gear_env(**kwargs: Any) -> RegimeGearEnv:
    """Picklable factory for :class:`RegimeGearEnv` (for ``SubprocVecEnv``)."""
    return RegimeGearEnv(**kwargs)


gym.register(id="RegimeGear-v0", entry_point="snake.learning.toy_envs:RegimeGearEnv")
