"""Frozen PPOC policy with call-and-return option state, for inference in the controllers.

A :class:`OptionPolicy` wraps a saved :class:`snake.learning.ppoc.PPOC` policy: a shipped
or exported ``<name>.safetensors`` (with its ``<name>.json``), or a checkpoint zip written
by :func:`snake.learning.train.train` (zips outside a run directory need ``trust``,
:func:`snake.learning.policy_file.load_policy`). It keeps the active option of one robot
between calls, like the learner does during rollouts, and also reports the termination
probability ``beta(s, o)`` of the active option (the maze observation entry zeta_14).
"""

from __future__ import annotations

import logging
import os

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["OptionPolicy"]


class OptionPolicy:
    """One robot's view of a trained PPOC model.

    Parameters
    ----------
    model_path : str or os.PathLike
        Policy file (``.safetensors``, or a PPOC checkpoint ``.zip``).
    deterministic : bool, default True
        Mean primitive action, ``argmax pi_Omega``, terminate iff ``beta > 0.5``;
        ``False`` samples all three (seeded by :meth:`reset`).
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
        import torch as th

        from snake.learning.policy_file import load_policy

        th.set_num_threads(1)
        self._th = th
        self.net = load_policy(model_path, trust=trust)
        self.deterministic = deterministic
        self.n_options = int(self.net.n_options)
        self.obs_dim = int(self.net.observation_space.shape[0])
        self.option: int | None = None
        self.beta = 0.0
        self._generator = th.Generator().manual_seed(0)

    def reset(self, seed: int | None = None) -> None:
        """Forget the active option (new episode); reseed the sampling if ``seed`` is given."""
        self.option = None
        self.beta = 0.0
        if seed is not None:
            self._generator.manual_seed(int(seed))

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, int, float]:
        """Act on one (already scaled) observation.

        Parameters
        ----------
        obs : numpy.ndarray, shape (obs_dim,)

        Returns
        -------
        action : numpy.ndarray, shape (n_primitive,)
            Primitive action clipped to the training bounds.
        option : int
            Active option index after termination / re-selection.
        beta : float
            ``beta(s, option)``.
        """
        th = self._th
        policy = self.net
        x = th.as_tensor(np.asarray(obs, dtype=np.float32).reshape(1, -1))
        with th.no_grad():
            h = policy.heads(x)
            beta_all = h.beta[0]
            if self.option is None:
                select = True
            elif self.deterministic:
                select = bool(beta_all[self.option] > 0.5)
            else:
                select = bool(th.bernoulli(beta_all[self.option], generator=self._generator))
            if select:
                logits = h.option_logits[0]
                if self.deterministic:
                    self.option = int(logits.argmax())
                else:
                    probs = th.softmax(logits, dim=-1)
                    self.option = int(th.multinomial(probs, 1, generator=self._generator))
            mean = h.mean[0, self.option]
            if self.deterministic:
                action = mean
            else:
                std = th.exp(h.log_std[self.option])
                action = mean + std * th.randn(mean.shape, generator=self._generator)
            self.beta = float(beta_all[self.option])
        space = self.net.primitive_space
        return np.clip(action.numpy(), space.low, space.high), self.option, self.beta
