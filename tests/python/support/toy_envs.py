"""Test support: a small env where the choice of option matters, and an episode runner.

:class:`RegimeGearEnv` mimics the structure of the snake task at toy scale: an option
is a "gear" (a speed multiplier, like the CPG frequency ratio ``K_f``) and the primitive
action is a continuous command that is multiplied by the gear. Which gear is best depends
on a regime that is observed and flips at random times, so the agent must (1) pick the
gear that matches the regime, (2) pick a primitive action that depends on both, and
(3) terminate its option when the regime flips.

Registered with gymnasium as ``"support.toy_envs:RegimeGear-v0"`` (importing the
module registers ``"RegimeGear-v0"``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from snake.learning.interface import option_action_space, split_option_action

__all__ = ["RegimeGearEnv", "TriggeredActionEnv", "make_regime_gear_env", "run_episodes"]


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


class TriggeredActionEnv(gym.Env):
    """An event-triggered actuator at toy scale (R2's case): most actions are discarded.

    One option, two action components. Component 0 acts only on trigger steps (an
    observed flag, drawn with probability ``trigger_prob`` per step), where the reward is
    ``-(a_0 - target) ** 2``; component 1 never acts. Every step adds N(0, reward_noise²)
    to the reward, the part of the return no action changes (C1's goal tracking in the
    maze). ``info["action_used"]`` reports which components acted.

    Parameters
    ----------
    episode_length : int, default 16
    trigger_prob : float, default 0.1
    target : float, default 0.5
    reward_noise : float, default 1.0
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(self, episode_length: int = 16, trigger_prob: float = 0.1,
                 target: float = 0.5, reward_noise: float = 1.0) -> None:
        super().__init__()
        self.episode_length = int(episode_length)
        self.trigger_prob = float(trigger_prob)
        self.target = float(target)
        self.reward_noise = float(reward_noise)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)
        # wide bounds: clipping would move the best mean of a wide Gaussian off the target
        self.action_space = option_action_space([-3.0, -3.0], [3.0, 3.0], 1)
        self._t = 0
        self._trigger = False

    def _draw(self) -> np.ndarray:
        self._trigger = bool(self.np_random.random() < self.trigger_prob)
        return np.array([float(self._trigger)], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """New episode; the first step's trigger is drawn."""
        super().reset(seed=seed)
        self._t = 0
        return self._draw(), {}

    def step(self, action: np.ndarray):
        """Reward of ``action``'s used component plus the noise."""
        primitive, _ = split_option_action(action, 1)
        a = np.clip(np.asarray(primitive, dtype=float), -3.0, 3.0)
        reward = self.reward_noise * float(self.np_random.standard_normal())
        if self._trigger:
            reward -= (a[0] - self.target) ** 2
        info = {"action_used": np.array([self._trigger, False])}
        self._t += 1
        return self._draw(), reward, False, self._t >= self.episode_length, info


def make_regime_gear_env(**kwargs: Any) -> RegimeGearEnv:
    """Picklable factory for :class:`RegimeGearEnv` (for ``SubprocVecEnv``)."""
    return RegimeGearEnv(**kwargs)


gym.register(id="RegimeGear-v0", entry_point="support.toy_envs:RegimeGearEnv")


def run_episodes(
    model,
    env_fn: Callable[[], Any],
    n_episodes: int,
    deterministic: bool = True,
    seed: int = 0,
) -> dict[str, Any]:
    """Roll out full episodes with ``model.predict`` carrying the option state.

    Parameters
    ----------
    model : PPOC (or any SB3 model whose ``predict`` returns ``[primitive..., option]``)
    env_fn : callable
        Returns a fresh gymnasium env (not vectorized).
    n_episodes : int
    deterministic : bool, default True
    seed : int, default 0
        Episode ``i`` is reset with ``seed + i``.

    Returns
    -------
    dict
        ``"returns"``: (n_episodes,) undiscounted returns; ``"lengths"``: (n_episodes,);
        ``"switches"``: (n_episodes,) number of steps whose option differs from the
        previous step's; ``"options"``: list of int arrays (length = episode length);
        ``"infos"``: list of lists of the step infos.
    """
    env = env_fn()
    returns, lengths, switches, all_options, all_infos = [], [], [], [], []
    try:
        for i in range(n_episodes):
            obs, _ = env.reset(seed=seed + i)
            state = None
            start = np.ones(1, dtype=bool)
            ret, opts, infos = 0.0, [], []
            done = False
            while not done:
                action, state = model.predict(
                    obs, state=state, episode_start=start, deterministic=deterministic
                )
                opts.append(int(state[0][0]))  # type: ignore[index]
                obs, reward, terminated, truncated, info = env.step(action)
                ret += float(reward)
                infos.append(info)
                start = np.zeros(1, dtype=bool)
                done = terminated or truncated
            options = np.asarray(opts, dtype=np.int64)
            returns.append(ret)
            lengths.append(options.size)
            switches.append(int(np.count_nonzero(np.diff(options))))
            all_options.append(options)
            all_infos.append(infos)
    finally:
        env.close()
    return {
        "returns": np.asarray(returns),
        "lengths": np.asarray(lengths),
        "switches": np.asarray(switches),
        "options": all_options,
        "infos": all_infos,
    }
