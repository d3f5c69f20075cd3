"""Rollout buffer with option data for :class:`snake.learning.ppoc.PPOC`.

Extends SB3's ``RolloutBuffer`` (arrays of shape ``(n_steps, n_envs)``) with, per step:

* ``options`` -- option active when the action was taken;
* ``prev_options`` / ``has_prev`` -- option of the previous step and whether there was
  one (False at episode starts);
* ``selected`` -- the option was (re-)selected by the policy over options this step,
  i.e. the previous option terminated or an episode started;
* ``option_log_probs`` -- ``log pi_Omega(o_t | s_t)`` at collection time;
* ``state_values`` -- ``V(s_t)``; ``q_prev`` -- ``Q(s_t, o_{t-1})`` at collection time;
* ``action_masks`` -- shape ``(n_steps, n_envs, A)``: 1 where an action component acted on
  the env (all 1 unless the algorithm masks unused actions);
* ``termination_advantages`` -- ``Q(s_t, o_{t-1}) - V(s_t)``, optionally divided by their
  standard deviation over the rollout's steps that have a previous option.

``values`` holds ``Q(s_t, o_t)``, so the inherited GAE computes option-value advantages
``A_t`` and returns ``G_t = A_t + Q(s_t, o_t)``; the policy over options uses
``A^Omega_t = G_t - V(s_t)``.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.vec_env import VecNormalize

__all__ = ["OptionRolloutBuffer", "OptionRolloutBufferSamples"]


def _numpy(x: th.Tensor | np.ndarray) -> np.ndarray:
    return x.cpu().numpy() if isinstance(x, th.Tensor) else np.asarray(x)


class OptionRolloutBufferSamples(NamedTuple):
    """A minibatch; every tensor has leading dimension B (actions: (B, A))."""

    observations: th.Tensor
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    options: th.Tensor
    prev_options: th.Tensor
    has_prev: th.Tensor
    selected: th.Tensor
    old_option_log_prob: th.Tensor
    option_advantages: th.Tensor
    termination_advantages: th.Tensor
    action_masks: th.Tensor


_EXTRA = (
    "options",
    "prev_options",
    "has_prev",
    "selected",
    "option_log_probs",
    "state_values",
    "q_prev",
    "option_advantages",
    "termination_advantages",
)


class OptionRolloutBuffer(RolloutBuffer):
    """On-policy buffer for PPOC (``action_space`` is the *primitive* Box).

    Parameters are those of SB3's ``RolloutBuffer``, plus

    Parameters
    ----------
    normalize_option_advantage : bool, default True
        Standardize ``A^Omega`` over the selection steps of the whole rollout.
    normalize_termination_advantage : bool, default False
        Divide ``Q(s, o_prev) - V(s)`` by its standard deviation over the rollout's steps with
        a previous option (not centred: its sign says whether to terminate).
    """

    options: np.ndarray
    prev_options: np.ndarray
    has_prev: np.ndarray
    selected: np.ndarray
    option_log_probs: np.ndarray
    state_values: np.ndarray
    q_prev: np.ndarray
    option_advantages: np.ndarray
    action_masks: np.ndarray

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gae_lambda: float = 1,
        gamma: float = 0.99,
        n_envs: int = 1,
        normalize_option_advantage: bool = True,
        normalize_termination_advantage: bool = False,
    ) -> None:
        self.normalize_option_advantage = normalize_option_advantage
        self.normalize_termination_advantage = normalize_termination_advantage
        super().__init__(
            buffer_size, observation_space, action_space, device, gae_lambda, gamma, n_envs
        )

    def reset(self) -> None:
        """Zero all arrays, including the option arrays."""
        shape = (self.buffer_size, self.n_envs)
        for name in _EXTRA:
            self.__dict__[name] = np.zeros(shape, dtype=np.float32)
        self.action_masks = np.ones((*shape, self.action_dim), dtype=np.float32)
        super().reset()

    def add_option_step(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        episode_start: np.ndarray,
        value: th.Tensor,
        log_prob: th.Tensor,
        *,
        options: np.ndarray,
        prev_options: np.ndarray,
        selected: np.ndarray,
        option_log_prob: th.Tensor,
        state_value: th.Tensor,
        q_prev: th.Tensor,
        action_mask: np.ndarray | None = None,
    ) -> None:
        """Store one vectorized step.

        Parameters
        ----------
        obs : numpy.ndarray, shape (n_envs, *obs_shape)
        action : numpy.ndarray, shape (n_envs, A)
            Primitive actions (unclipped samples, for the log-probability ratio).
        reward, episode_start : numpy.ndarray, shape (n_envs,)
        value, log_prob, option_log_prob, state_value, q_prev : torch.Tensor or numpy.ndarray
            Shape (n_envs,): ``Q(s, o)``, ``log pi_o(a|s)``, ``log pi_Omega(o|s)``, ``V(s)``,
            ``Q(s, o_prev)``.
        options, prev_options : numpy.ndarray, shape (n_envs,), int
        selected : numpy.ndarray, shape (n_envs,), bool
        action_mask : numpy.ndarray, shape (n_envs, A), optional
            1 where an action component acted on the env (default: all).
        """
        pos = self.pos
        self.options[pos] = options
        self.prev_options[pos] = prev_options
        self.has_prev[pos] = 1.0 - np.asarray(episode_start, dtype=np.float32)
        self.selected[pos] = selected
        self.option_log_probs[pos] = _numpy(option_log_prob)
        self.state_values[pos] = _numpy(state_value)
        self.q_prev[pos] = _numpy(q_prev)
        self.action_masks[pos] = 1.0 if action_mask is None else action_mask
        self.add(obs, action, reward, episode_start, th.as_tensor(value), th.as_tensor(log_prob))

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: np.ndarray) -> None:
        """GAE on ``Q(s_t, o_t)`` (SB3), then ``A^Omega_t = G_t - V(s_t)``.

        Parameters
        ----------
        last_values : torch.Tensor, shape (n_envs,)
            ``U(s_T, o_{T-1})`` of the observation after the last step.
        dones : numpy.ndarray, shape (n_envs,)
        """
        super().compute_returns_and_advantage(last_values, dones)
        adv = self.returns - self.state_values
        mask = self.selected > 0.5
        if self.normalize_option_advantage and mask.sum() > 1:
            sel = adv[mask]
            adv = (adv - sel.mean()) / (sel.std() + 1e-8)
        self.option_advantages = (adv * mask).astype(np.float32)
        term = self.q_prev - self.state_values
        prev = self.has_prev > 0.5
        if self.normalize_termination_advantage and prev.sum() > 1:
            term = term / (term[prev].std() + 1e-8)
        self.termination_advantages = (term * prev).astype(np.float32)

    def get(
        self, batch_size: int | None = None
    ) -> Generator[OptionRolloutBufferSamples, None, None]:
        """Yield shuffled minibatches of ``batch_size`` transitions (all if None)."""
        assert self.full, "rollout buffer not full"
        # the global numpy RNG is what SB3's set_random_seed seeds (as in RolloutBuffer)
        indices = np.random.permutation(self.buffer_size * self.n_envs)  # noqa: NPY002
        if not self.generator_ready:
            names = ["observations", "actions", "values", "log_probs", "advantages", "returns"]
            for name in (*names, *_EXTRA, "action_masks"):
                self.__dict__[name] = self.swap_and_flatten(self.__dict__[name])
            self.generator_ready = True
        if batch_size is None:
            batch_size = self.buffer_size * self.n_envs
        start = 0
        while start < self.buffer_size * self.n_envs:
            yield self._get_samples(indices[start : start + batch_size])
            start += batch_size

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> OptionRolloutBufferSamples:
        data = (
            self.observations[batch_inds],
            self.actions[batch_inds].astype(np.float32, copy=False),
            self.values[batch_inds].flatten(),
            self.log_probs[batch_inds].flatten(),
            self.advantages[batch_inds].flatten(),
            self.returns[batch_inds].flatten(),
            self.options[batch_inds].flatten(),
            self.prev_options[batch_inds].flatten(),
            self.has_prev[batch_inds].flatten(),
            self.selected[batch_inds].flatten(),
            self.option_log_probs[batch_inds].flatten(),
            self.option_advantages[batch_inds].flatten(),
            self.termination_advantages[batch_inds].flatten(),
            self.action_masks[batch_inds],
        )
        return OptionRolloutBufferSamples(*tuple(map(self.to_torch, data)))
