"""Adapters between the PPOC learner and the snake envs (flat option actions, fixed obs scaling).

The envs take ``Dict`` actions (``{"tonic", "option"[, "termination"]}``) and give raw
observations in physical units; PPOC (:mod:`snake.learning.ppoc`) emits one flat Box
``[a_1..a_n, option_index]`` and learns best from inputs of order one. The two wrappers
here are used identically in training and in the controllers, so a shipped policy sees
exactly what it was trained on.

Fixed (not running) observation scales are used so that a policy file is self-contained:
no normalization statistics need to be shipped with it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from snake.control.settings import DEFAULT_C1_OBS_SCALE
from snake.learning.interface import option_action_space, split_option_action

__all__ = [
    "C1_OBS_SCALE",
    "MAZE_OBS_SCALE",
    "OBS_CLIP",
    "FlatOptionAction",
    "ScaledObservation",
    "scale_observation",
]

#: Divisors of C1's 13 observation entries of new policies (see
#: :data:`snake.control.settings.DEFAULT_C1_OBS_SCALE`; a policy's own are in its settings).
C1_OBS_SCALE = np.array(DEFAULT_C1_OBS_SCALE, dtype=np.float32)
#: Divisors of the maze's 19 entries: C1's 13, termination probability, 5 contact
#: entries N (normalized, |N_1| < 2, |N_2..5| < 1).
MAZE_OBS_SCALE = np.concatenate([C1_OBS_SCALE, np.ones(6, dtype=np.float32)])
#: Scaled observations are clipped to [-OBS_CLIP, OBS_CLIP].
OBS_CLIP = 10.0


def scale_observation(obs: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``clip(obs / scale, -OBS_CLIP, OBS_CLIP)`` as float32 (works on (..., n) arrays)."""
    return np.clip(np.asarray(obs, dtype=np.float32) / scale, -OBS_CLIP, OBS_CLIP).astype(
        np.float32)


class ScaledObservation(gym.ObservationWrapper):
    """Divide observations by fixed per-entry scales and clip to ``[-OBS_CLIP, OBS_CLIP]``.

    Parameters
    ----------
    env : gymnasium.Env
        Env with a 1-D Box observation of the same length as ``scale``.
    scale : numpy.ndarray
        Positive divisors, e.g. :data:`C1_OBS_SCALE` or :data:`MAZE_OBS_SCALE`.
    """

    def __init__(self, env: gym.Env, scale: np.ndarray) -> None:
        super().__init__(env)
        self.scale = np.asarray(scale, dtype=np.float32)
        if env.observation_space.shape != self.scale.shape or np.any(self.scale <= 0):
            raise ValueError(f"scale {self.scale.shape} does not fit the observation "
                             f"{env.observation_space.shape} or is not positive")
        n = self.scale.size
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(n,), dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        """Scaled, clipped float32 copy of ``observation``."""
        return scale_observation(observation, self.scale)


class FlatOptionAction(gym.ActionWrapper):
    """Expose a ``Dict(tonic, option[, termination])`` env as the flat option Box of PPOC.

    The learner's action ``[a_1..a_4, o]`` becomes ``{"tonic": a, "option": o}``; if the
    inner env also wants ``"termination"`` (the maze with ``feedback_owner`` "local" or
    "none", where it only fills the observation entry zeta_14), :attr:`termination` is
    sent, which the owner of the wrapper may set before each step (PPOC does not emit
    beta; a controller that computes it can).

    Parameters
    ----------
    env : gymnasium.Env
        Env whose action space is a ``Dict`` with a 4-dim Box ``"tonic"`` and a
        ``Discrete`` ``"option"``.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        inner = env.action_space
        if not isinstance(inner, spaces.Dict) or "tonic" not in inner.spaces:
            raise ValueError(f"expected a Dict action space with 'tonic', got {inner}")
        tonic = inner["tonic"]
        self.n_options = int(inner["option"].n)
        self.has_termination = "termination" in inner.spaces
        self.termination = 0.0
        self.action_space = option_action_space(tonic.low, tonic.high, self.n_options)

    def action(self, action: np.ndarray) -> dict:
        """The inner env's ``Dict`` action for a flat ``[a..., option]``."""
        primitive, option = split_option_action(action, self.n_options)
        out = {"tonic": np.clip(primitive, -1.0, 1.0).astype(np.float32), "option": option}
        if self.has_termination:
            out["termination"] = np.array([self.termination], dtype=np.float32)
        return out
