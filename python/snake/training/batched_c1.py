"""A frozen C1 evaluated once per vector-env step for all envs (R2's training).

R2's maze env asks its tonic policy, a frozen C1, for the tonic inputs at every step.
With :class:`snake.control.frozen_c1.FrozenC1Tonic` inside each worker that is one
small torch forward pass per worker step, which costs about as much as a tenth of the
physics step. Here the workers carry C1's raw observation out with their observation
(:class:`ExternalTonicChannel`) and take the tonic input in with their action; the main
process runs C1 on all of them in one batched call (:class:`BatchedC1VecEnv`). The
trajectories are those of the per-worker C1 (``tests/python/test_batched_c1.py``).
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from snake.control.frozen_c1 import BatchedFrozenC1
from snake.envs.tonic import GivenTonic

__all__ = ["C1_OBS_SIZE", "TONIC_CHANNEL_SIZE", "BatchedC1VecEnv", "ExternalTonicChannel"]

#: Entries of C1's raw observation appended to the worker's observation.
C1_OBS_SIZE = 13
#: Entries appended to the worker's action: tonic (4), option index, beta.
TONIC_CHANNEL_SIZE = 6


class ExternalTonicChannel(gym.Wrapper):
    """Worker side: observation + C1's raw observation; action + C1's answer.

    The wrapped env's maze must have a :class:`snake.envs.tonic.GivenTonic` as its
    ``tonic_policy``. Observation: ``[obs (m,), c1_obs (13,)]`` float32. Action:
    ``[action (k,), tonic (4,), option, beta]``.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped.tonic_policy, GivenTonic):
            raise ValueError("ExternalTonicChannel needs a maze with tonic_policy=GivenTonic()")
        obs, act = env.observation_space, env.action_space
        n_opt = len(env.unwrapped.config.options)
        inf = np.full(C1_OBS_SIZE, np.inf, np.float32)
        self.observation_space = spaces.Box(np.r_[obs.low, -inf].astype(np.float32),
                                            np.r_[obs.high, inf].astype(np.float32),
                                            dtype=np.float32)
        self.action_space = spaces.Box(
            np.r_[act.low, -np.ones(4), 0.0, 0.0].astype(np.float32),
            np.r_[act.high, np.ones(4), n_opt - 1, 1.0].astype(np.float32), dtype=np.float32)

    def _with_c1(self, obs: np.ndarray) -> np.ndarray:
        c1 = self.env.unwrapped.c1_observation()
        return np.concatenate([np.asarray(obs, np.float32), np.asarray(c1, np.float32)])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        return self._with_c1(obs), info

    def step(self, action):
        action = np.asarray(action, dtype=float)
        inner, channel = action[:-TONIC_CHANNEL_SIZE], action[-TONIC_CHANNEL_SIZE:]
        self.env.unwrapped.tonic_policy.set(channel[:4], round(float(channel[4])), channel[5])
        obs, reward, terminated, truncated, info = self.env.step(inner)
        return self._with_c1(obs), reward, terminated, truncated, info


class BatchedC1VecEnv(VecEnvWrapper):
    """Main side: one frozen-C1 call for all envs of a vector env of :class:`ExternalTonicChannel`.

    The learner sees the workers' own observation and action spaces (the channel's
    entries stripped), as with the per-worker C1.

    Parameters
    ----------
    venv : VecEnv
        Envs wrapped in :class:`ExternalTonicChannel`.
    c1_path : str or os.PathLike
        Frozen C1 zip.
    scale : numpy.ndarray, shape (13,), optional
        C1's observation divisors (its settings' ``obs_scale(13)``).
    trust : bool, default False
        Allow a C1 zip outside a run directory.
    """

    def __init__(self, venv: VecEnv, c1_path: str | os.PathLike,
                 scale: np.ndarray | None = None, trust: bool = False) -> None:
        obs, act = venv.observation_space, venv.action_space
        self._n_obs = obs.shape[0] - C1_OBS_SIZE
        n_act = act.shape[0] - TONIC_CHANNEL_SIZE
        super().__init__(
            venv,
            observation_space=spaces.Box(obs.low[: self._n_obs], obs.high[: self._n_obs],
                                         dtype=obs.dtype),
            action_space=spaces.Box(act.low[:n_act], act.high[:n_act], dtype=act.dtype))
        self.c1 = BatchedFrozenC1(c1_path, venv.num_envs, scale=scale, trust=trust)
        self._c1_obs = np.zeros((venv.num_envs, C1_OBS_SIZE), np.float32)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self.c1.reset()
        self._c1_obs = obs[:, self._n_obs:]
        return obs[:, : self._n_obs]

    def step_async(self, actions: np.ndarray) -> None:
        tonic, options, beta = self.c1(self._c1_obs)
        channel = np.concatenate([tonic, options[:, None], beta[:, None]], axis=1)
        self.venv.step_async(np.concatenate([np.asarray(actions, np.float32),
                                             channel.astype(np.float32)], axis=1))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._c1_obs = obs[:, self._n_obs:]
        for i in np.flatnonzero(dones):
            self.c1.reset(int(i))  # the worker has reset its env: a new episode for C1
            terminal = infos[i].get("terminal_observation")
            if terminal is not None:
                infos[i]["terminal_observation"] = terminal[: self._n_obs]
        return obs[:, : self._n_obs], rewards, dones, infos
