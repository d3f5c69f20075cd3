"""Frozen PPOC policy with call-and-return option state, for inference in the controllers.

A :class:`BatchedOptionPolicy` wraps a saved :class:`snake.learning.ppoc.PPOC` policy (a
shipped or exported ``<name>.safetensors`` with its ``<name>.json``, or a checkpoint zip
written by :func:`snake.learning.train.train`; zips outside a run directory need ``trust``,
:func:`snake.learning.policy_file.load_policy`) for ``n`` robots at once: one forward pass
per call for all of them (a frozen C1 across a vector env, ``snake.training.batched_c1``).
It keeps each robot's active option between calls, like the learner does during
rollouts, and reports the termination probability ``beta(s, o)`` of the active option
(the maze observation entry zeta_14). :class:`OptionPolicy` is the one-robot view.
"""

from __future__ import annotations

import logging
import os

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["BatchedOptionPolicy", "OptionPolicy"]


class BatchedOptionPolicy:
    """``n`` robots' view of one trained PPOC model.

    Parameters
    ----------
    model_path : str or os.PathLike
        Policy file (``.safetensors``, or a PPOC checkpoint ``.zip``).
    n : int
        Number of robots.
    deterministic : bool, default True
        Mean primitive action, ``argmax pi_Omega``, terminate iff ``beta > 0.5``;
        ``False`` samples all three (seeded by :meth:`reset`).
    trust : bool, default False
        Allow a zip outside a run directory (it is unpickled).

    Attributes
    ----------
    options : numpy.ndarray, shape (n,), int
        Active option of each robot (-1 before its first call after a reset).
    beta : numpy.ndarray, shape (n,)
        Termination probability ``beta(s_t, o_t)`` of each robot's option at the last call.
    """

    def __init__(self, model_path: str | os.PathLike, n: int = 1,
                 deterministic: bool = True, trust: bool = False) -> None:
        import torch as th

        from snake.learning.policy_file import load_policy

        if n < 1:
            raise ValueError(f"need at least one robot, got n={n}")
        th.set_num_threads(1)
        self._th = th
        self.net = load_policy(model_path, trust=trust)
        self.deterministic = deterministic
        self.n = int(n)
        self.n_options = int(self.net.n_options)
        self.obs_dim = int(self.net.observation_space.shape[0])
        space = self.net.primitive_space
        self._low, self._high = space.low, space.high
        self.options = np.full(self.n, -1, dtype=np.int64)
        self.beta = np.zeros(self.n)
        self._generator = th.Generator().manual_seed(0)
        self._rows = np.arange(self.n)

    def reset(self, index: int | None = None, seed: int | None = None) -> None:
        """Forget the active option of robot ``index`` (all if None); reseed if ``seed``."""
        if index is None:
            self.options[:] = -1
            self.beta[:] = 0.0
        else:
            self.options[index] = -1
            self.beta[index] = 0.0
        if seed is not None:
            self._generator.manual_seed(int(seed))

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Act on the (already scaled) observations of all robots.

        Parameters
        ----------
        obs : numpy.ndarray, shape (n, obs_dim)

        Returns
        -------
        actions : numpy.ndarray, shape (n, n_primitive)
            Primitive actions clipped to the training bounds.
        options : numpy.ndarray, shape (n,), int
            Active option of each robot after termination / re-selection.
        beta : numpy.ndarray, shape (n,)
            ``beta(s, option)``.
        """
        # Only the network and the random draws run in torch: on a few rows, each small
        # torch op costs more than its numpy twin. The picks are exact either way.
        th = self._th
        x = th.as_tensor(np.asarray(obs, dtype=np.float32).reshape(self.n, self.obs_dim))
        rows, generator = self._rows, self._generator
        with th.no_grad():
            means, logits, betas = self.net.actor_heads(x)
            means, betas = means.numpy(), betas.numpy()
            current = self.options
            beta_now = betas[rows, np.maximum(current, 0)]
            if self.deterministic:
                ends = beta_now > 0.5
            else:
                ends = th.bernoulli(th.from_numpy(beta_now), generator=generator).numpy() > 0
            select = (current < 0) | ends
            if select.any():
                if self.deterministic:
                    chosen = logits.numpy().argmax(axis=-1)
                else:
                    probs = th.softmax(logits, dim=-1)
                    chosen = th.multinomial(probs, 1, generator=generator)[:, 0].numpy()
                current = np.where(select, chosen, current)
            action = means[rows, current]
            if not self.deterministic:
                std = th.exp(self.net.log_std[th.from_numpy(current)])
                noise = th.randn(action.shape, generator=generator)
                action = (th.from_numpy(action) + std * noise).numpy()
        self.options = current.astype(np.int64)
        self.beta = betas[rows, current].astype(float)
        return np.clip(action, self._low, self._high), self.options.copy(), self.beta.copy()


class OptionPolicy:
    """One robot's view of a trained PPOC model (a :class:`BatchedOptionPolicy` of one).

    Parameters
    ----------
    model_path : str or os.PathLike
        Policy file (``.safetensors``, or a PPOC checkpoint ``.zip``).
    deterministic : bool, default True
        See :class:`BatchedOptionPolicy`.
    trust : bool, default False
        Allow a zip outside a run directory (it is unpickled).

    Attributes
    ----------
    option : int or None
        Active option index (None before the first call after :meth:`reset`).
    beta : float
        Termination probability ``beta(s_t, o_t)`` of the option chosen at the last call.
    """

    def __init__(self, model_path: str | os.PathLike, deterministic: bool = True,
                 trust: bool = False) -> None:
        self._batch = BatchedOptionPolicy(model_path, 1, deterministic, trust)
        self.net = self._batch.net
        self.deterministic = deterministic
        self.n_options = self._batch.n_options
        self.obs_dim = self._batch.obs_dim

    @property
    def option(self) -> int | None:
        """Active option index, None before the first call after :meth:`reset`."""
        o = int(self._batch.options[0])
        return None if o < 0 else o

    @property
    def beta(self) -> float:
        """``beta(s_t, o_t)`` of the option chosen at the last call."""
        return float(self._batch.beta[0])

    def reset(self, seed: int | None = None) -> None:
        """Forget the active option (new episode); reseed the sampling if ``seed`` is given."""
        self._batch.reset(None, seed)

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, int, float]:
        """``(action (n_primitive,), option, beta)`` for one scaled observation (obs_dim,)."""
        actions, options, beta = self._batch(np.asarray(obs).reshape(1, -1))
        return actions[0], int(options[0]), float(beta[0])
