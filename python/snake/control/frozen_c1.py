"""A trained, frozen C1 as the maze env's tonic policy (AF-/MPF-learning).

``snake/ContactMaze-v0`` with ``feedback_owner="regulator"`` calls
``tonic_policy(c1_obs)`` every step with C1's raw 13 observations and expects
``(action (4,), option index, termination probability)``.
:class:`FrozenC1Tonic` does exactly that with a shipped or trained C1 policy file; wrap the env
in :class:`snake.training.train_tasks.TonicPolicyReset` (or call :meth:`reset`) so the
option state starts fresh every episode. :class:`BatchedFrozenC1` is the same policy for
all envs of a vector env at once (one forward pass per step).
"""

from __future__ import annotations

import os

import numpy as np

from snake.control.adapters import C1_OBS_SCALE, scale_observation
from snake.control.option_policy import BatchedOptionPolicy, OptionPolicy

__all__ = ["BatchedFrozenC1", "FrozenC1Tonic"]


class FrozenC1Tonic:
    """Callable tonic policy from a C1 policy file (loaded on first use, so it pickles cheaply).

    Parameters
    ----------
    model_path : str or os.PathLike
    deterministic : bool, default True
    scale : numpy.ndarray, shape (13,), optional
        Observation divisors of C1's training (its settings' ``obs_scale(13)``; default
        :data:`snake.control.adapters.C1_OBS_SCALE`).
    trust : bool, default False
        Allow a C1 zip outside a run directory (:class:`OptionPolicy`).
    """

    def __init__(self, model_path: str | os.PathLike, deterministic: bool = True,
                 scale: np.ndarray | None = None, trust: bool = False) -> None:
        self.model_path = str(model_path)
        self.deterministic = deterministic
        self.trust = bool(trust)
        self.scale = np.asarray(C1_OBS_SCALE if scale is None else scale, np.float32)
        self._policy = None

    @property
    def policy(self):
        """The loaded :class:`snake.control.option_policy.OptionPolicy`."""
        if self._policy is None:
            self._policy = OptionPolicy(self.model_path, self.deterministic, self.trust)
        return self._policy

    def reset(self, seed: int | None = None) -> None:
        """New episode: forget the active option."""
        self.policy.reset(seed)

    def __call__(self, c1_obs: np.ndarray) -> tuple[np.ndarray, int, float]:
        """``(action (4,), option index, beta)`` for C1's raw 13 observations."""
        return self.policy(scale_observation(c1_obs, self.scale))

    def __getstate__(self) -> dict:
        return {"model_path": self.model_path, "deterministic": self.deterministic,
                "scale": self.scale, "trust": self.trust, "_policy": None}


class BatchedFrozenC1:
    """A frozen C1 for ``n`` robots: raw C1 observations (n, 13) -> tonic, option, beta.

    Parameters
    ----------
    model_path : str or os.PathLike
    n : int
    deterministic : bool, default True
    scale : numpy.ndarray, shape (13,), optional
        As :class:`FrozenC1Tonic`.
    trust : bool, default False
        Allow a C1 zip outside a run directory.
    """

    def __init__(self, model_path: str | os.PathLike, n: int, deterministic: bool = True,
                 scale: np.ndarray | None = None, trust: bool = False) -> None:
        self.scale = np.asarray(C1_OBS_SCALE if scale is None else scale, np.float32)
        self.policy = BatchedOptionPolicy(model_path, n, deterministic, trust)

    def reset(self, index: int | None = None) -> None:
        """New episode of robot ``index`` (all if None): forget its option."""
        self.policy.reset(index)

    def __call__(self, c1_obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(tonic (n, 4), options (n,), beta (n,))`` for raw observations (n, 13)."""
        return self.policy(scale_observation(c1_obs, self.scale))
