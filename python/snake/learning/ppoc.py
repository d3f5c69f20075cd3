"""PPO option-critic (PPOC, Klissarov et al. 2017) for continuous primitive actions.

Algorithm
---------
Call-and-return execution with ``O`` options, per env and step ``t``:

1. at an episode start the policy over options picks ``o_t ~ pi_Omega(. | s_t)``;
   otherwise the previous option terminates with probability ``beta(s_t, o_{t-1})``
   and, if it does, ``o_t ~ pi_Omega(. | s_t)``, else ``o_t = o_{t-1}``;
2. the intra-option Gaussian policy gives ``a_t ~ pi_{o_t}(. | s_t)``;
3. the env receives ``[clip(a_t), o_t]`` (see :mod:`snake.learning.interface`).

Learning from a rollout of ``n_steps x n_envs`` transitions:

* critic ``Q(s, o)``: GAE(lambda) on the sequence ``Q(s_t, o_t)`` (an on-policy estimate of
  the call-and-return option value); bootstrap at rollout ends and time-limit truncations
  with ``U(s', o) = (1 - beta(s', o)) Q(s', o) + beta(s', o) V(s')``,
  ``V(s) = sum_o pi_Omega(o|s) Q(s, o)``. Loss ``vf_coef * (G_t - Q(s_t, o_t))^2``.
* intra-option policies: PPO clipped surrogate with the GAE advantage ``A_t``
  (normalized per minibatch), entropy bonus ``ent_coef``.
* policy over options: PPO clipped surrogate on ``log pi_Omega(o_t | s_t)`` restricted to
  steps where the option was (re-)selected, advantage ``A^Omega_t = G_t - V(s_t)``
  (standardized over the rollout), weight ``option_coef``, entropy bonus
  ``option_ent_coef``.
* terminations (option-critic termination gradient with deliberation cost ``xi``):
  ``termination_coef * mean_t[ beta(s_t, o_{t-1}) * (A^beta_t + xi) ]`` over steps that have
  a previous option, ``A^beta_t = Q(s_t, o_{t-1}) - V(s_t)`` from collection time
  (constants), divided by its rollout standard deviation with
  ``normalize_termination_advantage`` (then ``xi`` is in those units, the scale on which
  Harb et al. 2018 say it matters; else in reward units). ``xi > 0`` makes terminating
  costlier, so options last longer.

Training hygiene (each a hyperparameter, see the class): rewards scaled by a running
standard deviation of the discounted return (``normalize_reward``, as SB3's ``VecNormalize``
``norm_reward``); gradient norms clipped per head (``clip_grad_per_head``: policy, value,
option and termination losses each to ``max_grad_norm``); the first ``value_warmup_steps``
env steps fit the critic alone, the policy frozen; rollouts act with a numpy copy of the
networks (``numpy_rollouts``).

Rollout data recorded per step (see :class:`snake.learning.buffers.OptionRolloutBuffer`):
the active option, the previous option, whether it (re-)selected (terminated), the
log-probabilities under both policies and ``Q``/``V`` values.

Logged extras: ``rollout/termination_rate`` (previous option terminated, per step),
``rollout/switch_rate`` (active option changed, per step), ``rollout/option_<k>_frac``,
``train/grad_norm_{policy,value,option,termination}`` (before clipping, mean over the
minibatches; ``train/grad_norm_total``, the norm of their sum, with one global clip),
``train/log_std`` (mean), ``rollout/reward_scale`` (with ``normalize_reward``).
"""

from __future__ import annotations

import logging
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import FloatSchedule, explained_variance, obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv

from snake.learning.buffers import OptionRolloutBuffer
from snake.learning.interface import n_options_of, primitive_space_of
from snake.learning.policies import NumpyOptionActor, OptionCriticPolicy

__all__ = ["PPOC"]

logger = logging.getLogger(__name__)

SelfPPOC = TypeVar("SelfPPOC", bound="PPOC")


class PPOC(OnPolicyAlgorithm):
    """PPO option-critic with Gaussian intra-option policies (SB3 ``OnPolicyAlgorithm``).

    Parameters
    ----------
    policy : str or type
        ``"MlpPolicy"`` or a subclass of :class:`~snake.learning.policies.OptionCriticPolicy`.
    env : gymnasium.Env, VecEnv or str
        Env whose action space is the flat option Box ``[primitive..., option]``.
    learning_rate : float or callable, default 3e-4
    n_steps : int, default 2048
        Steps per env per rollout.
    batch_size : int, default 64
        Minibatch size.
    n_epochs : int, default 10
    gamma : float, default 0.99
    gae_lambda : float, default 0.95
    clip_range : float or callable, default 0.2
        PPO clip for both the intra-option policies and the policy over options.
    clip_range_vf : float, callable or None, default None
        Clip of the critic update (None = no clipping).
    normalize_advantage : bool, default True
        Normalize ``A_t`` per minibatch and ``A^Omega_t`` over the rollout.
    ent_coef : float, default 0.0
        Entropy bonus of the intra-option policies.
    option_ent_coef : float, default 0.01
        Entropy bonus of the policy over options.
    vf_coef : float, default 0.5
    option_coef : float, default 1.0
        Weight of the policy-over-options surrogate.
    termination_coef : float, default 1.0
        Weight of the termination loss.
    option_critic_coef : float, default 0.0
        Weight of an extra, dense objective for the policy over options that ascends
        ``sum_o pi_Omega(o|s) (Q(s, o) - V(s))`` at every state (Q, V constant). Off by
        default: on the toy env it made ``pi_Omega`` greedy with respect to the early,
        poor ``Q`` estimates and locked in a single option.
    deliberation_cost : float, default 0.01
        Termination regularizer ``xi``, ``>= 0``: in units of the termination advantage's
        standard deviation with ``normalize_termination_advantage``, else reward units.
    normalize_termination_advantage : bool, default True
        Divide ``Q(s, o_prev) - V(s)`` by its standard deviation over the rollout before the
        termination loss, so ``termination_coef`` and ``xi`` do not depend on the return's
        scale (on the shipped R2, Q is 52-80 and xi = 0.01 in reward units did nothing).
    normalize_reward : bool, default True
        Divide each reward by the running standard deviation of the discounted return
        (per env, reset at episode ends; SB3 ``VecNormalize(norm_reward=True)``), taken
        at the start of each rollout (the first rollout keeps its rewards), and clip it to
        ``+-reward_clip``: the critic then fits
        returns of order 1, not of the task's reward units. When the divisor changes the
        critic's output layer is rescaled so that its values in reward units are kept
        (PopArt's "preserving outputs", van Hasselt et al. 2016): a critic fitted in reward
        units (a warm start) stays fitted. The episode returns logged stay the env's.
    reward_clip : float, default 10.0
        Bound of the scaled rewards.
    clip_grad_per_head : bool, default True
        Clip the gradient of each loss (policy, value, option, termination) to
        ``max_grad_norm`` on its own, instead of one clip of their sum: a large critic
        gradient then no longer scales the policy's step down (one global clip scaled
        everything by 0.0057 on the shipped R2).
    value_warmup_steps : int, default 0
        Env steps (from the start of training, rounded up to whole rollouts) during which
        only the critic learns, the policies and terminations frozen: a from-scratch critic
        first fits the returns of the behaviour it starts from.
    value_warmup_learning_rate : float or None, default None
        Learning rate of the warm-up's critic updates (None: the schedule's). Only the
        critic moves then, so a rate well above the policy's is safe.
    numpy_rollouts : bool, default True
        Act during rollouts with :class:`~snake.learning.policies.NumpyOptionActor` (a numpy
        copy of the networks taken after each update; the same numbers, numpy's random
        draws) where the policy allows it, instead of torch.
    max_grad_norm : float, default 0.5
    target_kl : float or None, default None
        Early stop of the epochs when the intra-option KL exceeds ``1.5 * target_kl``.
    mask_unused_actions : bool, default False
        Leave out of the intra-option policy gradient the action components the env did
        not apply, as its step's ``info["action_used"]`` (A,) bool reports them (R2's
        event trigger: a link's action acts only while its sensors touch). Their
        likelihood ratio carries no information about the return, only variance: an
        unbiased estimate of the same gradient with less noise. The env must report the
        key at every step.
    stats_window_size, tensorboard_log, policy_kwargs, verbose, seed, device,
    _init_setup_model :
        As in SB3's ``PPO``.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": OptionCriticPolicy}
    policy: OptionCriticPolicy
    rollout_buffer: OptionRolloutBuffer

    def __init__(
        self,
        policy: str | type[OptionCriticPolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        ent_coef: float = 0.0,
        option_ent_coef: float = 0.01,
        vf_coef: float = 0.5,
        option_coef: float = 1.0,
        termination_coef: float = 1.0,
        option_critic_coef: float = 0.0,
        deliberation_cost: float = 0.01,
        normalize_termination_advantage: bool = True,
        normalize_reward: bool = True,
        reward_clip: float = 10.0,
        clip_grad_per_head: bool = True,
        value_warmup_steps: int = 0,
        value_warmup_learning_rate: float | None = None,
        numpy_rollouts: bool = True,
        max_grad_norm: float = 0.5,
        target_kl: float | None = None,
        mask_unused_actions: bool = False,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,  # type: ignore[arg-type]
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            use_sde=False,
            sde_sample_freq=-1,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box,),
        )
        if deliberation_cost < 0:
            raise ValueError(f"deliberation_cost must be >= 0, got {deliberation_cost}")
        if not reward_clip > 0:
            raise ValueError(f"reward_clip must be > 0, got {reward_clip}")
        if value_warmup_steps < 0:
            raise ValueError(f"value_warmup_steps must be >= 0, got {value_warmup_steps}")
        if value_warmup_learning_rate is not None and not value_warmup_learning_rate > 0:
            raise ValueError("value_warmup_learning_rate must be > 0 or None, got "
                             f"{value_warmup_learning_rate}")
        if batch_size < 2 and normalize_advantage:
            raise ValueError("batch_size must be > 1 when normalize_advantage=True")
        if env is not None:
            buffer_size = self.env.num_envs * n_steps  # type: ignore[union-attr]
            if buffer_size <= 1 and normalize_advantage:
                raise ValueError("n_steps * n_envs must be > 1 when normalize_advantage=True")
            if buffer_size % batch_size > 0:
                logger.warning(
                    "minibatch size %d does not divide the rollout size %d; the last "
                    "minibatch has %d transitions",
                    batch_size,
                    buffer_size,
                    buffer_size % batch_size,
                )
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.clip_range = clip_range
        self.clip_range_vf = clip_range_vf
        self.normalize_advantage = normalize_advantage
        self.option_ent_coef = option_ent_coef
        self.option_coef = option_coef
        self.termination_coef = termination_coef
        self.option_critic_coef = option_critic_coef
        self.deliberation_cost = deliberation_cost
        self.normalize_termination_advantage = bool(normalize_termination_advantage)
        self.normalize_reward = bool(normalize_reward)
        self.reward_clip = float(reward_clip)
        self.clip_grad_per_head = bool(clip_grad_per_head)
        self.value_warmup_steps = int(value_warmup_steps)
        self.value_warmup_learning_rate = value_warmup_learning_rate
        self.numpy_rollouts = bool(numpy_rollouts)
        self.target_kl = target_kl
        self.mask_unused_actions = bool(mask_unused_actions)
        self._last_options: np.ndarray | None = None
        if _init_setup_model:
            self._setup_model()

    # ----------------------------------------------------------------- setup
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.n_options = n_options_of(self.action_space)
        self.primitive_space = primitive_space_of(self.action_space)  # type: ignore[arg-type]
        self.rollout_buffer = OptionRolloutBuffer(
            self.n_steps,
            self.observation_space,  # type: ignore[arg-type]
            self.primitive_space,
            device=self.device,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            n_envs=self.n_envs,
            normalize_option_advantage=self.normalize_advantage,
            normalize_termination_advantage=self.normalize_termination_advantage,
        )
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        )
        self.policy = self.policy.to(self.device)
        # running std of the discounted return (normalize_reward); a loaded model keeps its own
        if getattr(self, "return_rms", None) is None:
            self.return_rms = RunningMeanStd(shape=())
            self.reward_scale = 1.0  # the divisor of the current rollout's rewards
            self._reward_scale_set = False
        self._discounted_returns = np.zeros(self.n_envs)
        # the rollouts' random draws with numpy_rollouts (SB3 seeds torch and numpy's global)
        if getattr(self, "_rollout_rng", None) is None:
            self._rollout_rng = np.random.default_rng(self.seed)
        self.clip_range = FloatSchedule(self.clip_range)
        if self.clip_range_vf is not None:
            if isinstance(self.clip_range_vf, (float, int)) and self.clip_range_vf <= 0:
                raise ValueError("clip_range_vf must be positive or None")
            self.clip_range_vf = FloatSchedule(self.clip_range_vf)

    # -------------------------------------------------------------- rollouts
    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: OptionRolloutBuffer,  # type: ignore[override]
        n_rollout_steps: int,
    ) -> bool:
        """Collect ``n_rollout_steps`` per env with call-and-return option execution.

        Returns
        -------
        bool
            False if a callback stopped training during the rollout.
        """
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        if self._last_options is None or self._last_options.shape != (env.num_envs,):
            self._last_options = np.zeros(env.num_envs, dtype=np.int64)
            self._last_episode_starts = np.ones(env.num_envs, dtype=bool)
        rollout_buffer.reset()
        callback.on_rollout_start()
        n_steps = 0
        n_term = n_switch = n_cont = 0
        option_counts = np.zeros(self.n_options, dtype=np.int64)
        n_used = 0.0
        low, high = self.primitive_space.low, self.primitive_space.high
        if self.normalize_reward:
            self._rescale_critic()
        actor = (NumpyOptionActor(self.policy)
                 if self.numpy_rollouts and self.policy.supports_numpy else None)
        if self._discounted_returns.shape != (env.num_envs,):
            self._discounted_returns = np.zeros(env.num_envs)
        while n_steps < n_rollout_steps:
            starts = np.asarray(self._last_episode_starts, dtype=bool)
            prev = self._last_options
            if actor is not None:
                step = _NumpyStep(**actor.act(np.asarray(self._last_obs), prev, starts,
                                              self._rollout_rng))
            else:
                with th.no_grad():
                    obs_tensor = obs_as_tensor(self._last_obs, self.device)  # type: ignore[arg-type]
                    step = _NumpyStep.of(self.policy.act(
                        obs_tensor,
                        th.as_tensor(prev, device=self.device),
                        th.as_tensor(starts, device=self.device),
                    ))
            actions, selected = step.actions, step.selected
            options = step.options.astype(np.int64)
            env_actions = np.concatenate(
                [np.clip(actions, low, high), options[:, None].astype(actions.dtype)], axis=1
            )
            new_obs, rewards, dones, infos = env.step(env_actions)
            self.num_timesteps += env.num_envs

            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            n_steps += 1

            has_prev = ~starts
            n_cont += int(has_prev.sum())
            n_term += int((selected & has_prev).sum())
            n_switch += int((has_prev & (options != prev)).sum())
            option_counts += np.bincount(options, minlength=self.n_options)
            log_prob, action_mask = step.log_prob, None
            if self.mask_unused_actions:
                action_mask = _used_actions(infos, actions.shape)
                log_prob = (step.action_log_probs * action_mask).sum(axis=-1)
                n_used += float(action_mask.sum())
            rewards = self._scale_rewards(np.asarray(rewards, dtype=np.float64), dones)

            for idx, done in enumerate(dones):
                if (
                    done
                    and infos[idx].get("terminal_observation") is not None
                    and infos[idx].get("TimeLimit.truncated", False)
                ):
                    terminal_value = self._continuation_value(
                        actor, infos[idx]["terminal_observation"], options[idx : idx + 1])
                    rewards[idx] += self.gamma * float(terminal_value[0])

            rollout_buffer.add_option_step(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                starts,
                step.q,
                log_prob,
                options=options,
                prev_options=prev,
                selected=selected,
                option_log_prob=step.option_log_prob,
                state_value=step.state_value,
                q_prev=step.q_prev,
                action_mask=action_mask,
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
            self._last_options = options

        last_values = th.as_tensor(
            self._continuation_value(actor, new_obs, self._last_options), dtype=th.float32)
        rollout_buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)

        total = max(n_steps * env.num_envs, 1)
        self.logger.record("rollout/termination_rate", n_term / max(n_cont, 1))
        self.logger.record("rollout/switch_rate", n_switch / max(n_cont, 1))
        for k in range(self.n_options):
            self.logger.record(f"rollout/option_{k}_frac", option_counts[k] / total)
        if self.mask_unused_actions:
            self.logger.record("rollout/used_action_frac", n_used / (total * actions.shape[1]))
        if self.normalize_reward:
            self.logger.record("rollout/reward_scale", self.reward_scale)

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _continuation_value(self, actor: NumpyOptionActor | None, obs: np.ndarray,
                            options: np.ndarray) -> np.ndarray:
        """``U(s, o)`` (B,) of observations ``obs`` (B, *obs_shape), numpy or torch."""
        if actor is not None:
            return actor.continuation_value(np.asarray(obs).reshape(len(options), -1), options)
        obs_tensor = self.policy.obs_to_tensor(obs)[0]
        with th.no_grad():
            return self.policy.continuation_value(
                obs_tensor,  # type: ignore[arg-type]
                th.as_tensor(options, device=self.device),
            ).cpu().numpy()

    def _rescale_critic(self) -> None:
        """Take the running return std as this rollout's reward divisor and rescale the
        critic's output layer by old / new divisor, so that its values in reward units stay
        the same (the "preserving outputs" half of PopArt, van Hasselt et al. 2016): a critic
        fitted before, in reward units (a warm start's), is not thrown off."""
        if self.return_rms.count < 2:
            return  # no return seen yet: the first rollout keeps the divisor
        new = float(np.sqrt(self.return_rms.var + 1e-8))
        with th.no_grad():
            self.policy.q_head.weight.mul_(self.reward_scale / new)
            self.policy.q_head.bias.mul_(self.reward_scale / new)
        self.reward_scale = new
        self._reward_scale_set = True

    def _scale_rewards(self, rewards: np.ndarray, dones: np.ndarray) -> np.ndarray:
        """``rewards`` (n_envs,) over the running return std, clipped (``normalize_reward``)."""
        if not self.normalize_reward:
            return rewards
        self._discounted_returns = self._discounted_returns * self.gamma + rewards
        self.return_rms.update(self._discounted_returns)
        self._discounted_returns[np.asarray(dones, dtype=bool)] = 0.0
        if not self._reward_scale_set:
            return rewards  # the first rollout: no scale yet, nothing to clip against
        return np.clip(rewards / self.reward_scale, -self.reward_clip, self.reward_clip)

    # -------------------------------------------------------------- training
    def train(self) -> None:
        """Run ``n_epochs`` of minibatch PPOC updates on the current rollout."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        clip_range_vf = None
        if self.clip_range_vf is not None:
            clip_range_vf = self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]

        stats: dict[str, list[float]] = {
            k: []
            for k in (
                "policy_gradient_loss",
                "value_loss",
                "entropy_loss",
                "option_policy_loss",
                "option_entropy",
                "termination_loss",
                "beta_prev",
                "clip_fraction",
                "approx_kl",
                *(f"grad_norm_{head}" for head in _HEADS),
            )
        }
        # the first value_warmup_steps env steps: the critic alone (the policy frozen)
        warmup = self.num_timesteps <= self.value_warmup_steps
        if warmup and self.value_warmup_learning_rate is not None:
            for group in self.policy.optimizer.param_groups:
                group["lr"] = self.value_warmup_learning_rate
        continue_training = True
        loss = th.zeros(())
        for epoch in range(self.n_epochs):
            approx_kl_divs: list[float] = []
            for data in self.rollout_buffer.get(self.batch_size):
                ev = self.policy.evaluate(
                    data.observations,
                    data.actions,
                    data.options,
                    data.prev_options,
                    data.action_masks if self.mask_unused_actions else None,
                )
                # intra-option policies
                advantages = data.advantages
                if self.normalize_advantage and len(advantages) > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                ratio = th.exp(ev["log_prob"] - data.old_log_prob)
                policy_loss = -th.min(
                    advantages * ratio, advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
                ).mean()
                entropy_loss = -ev["entropy"].mean()

                # critic Q(s, o)
                q = ev["q"]
                if clip_range_vf is not None:
                    q = data.old_values + th.clamp(
                        q - data.old_values, -clip_range_vf, clip_range_vf
                    )
                value_loss = th.nn.functional.mse_loss(data.returns, q)

                # policy over options: only where the option was (re-)selected
                sel = data.selected
                n_sel = sel.sum().clamp(min=1.0)
                ratio_o = th.exp(ev["option_log_prob"] - data.old_option_log_prob)
                adv_o = data.option_advantages
                option_loss = (
                    -(
                        th.min(
                            adv_o * ratio_o,
                            adv_o * th.clamp(ratio_o, 1 - clip_range, 1 + clip_range),
                        )
                        * sel
                    ).sum()
                    / n_sel
                )
                if self.option_critic_coef > 0:
                    # expected ("all options") gradient of V(s) w.r.t. pi_Omega at every state
                    q_all = ev["q_all"].detach()
                    adv_all = q_all - (ev["option_probs"].detach() * q_all).sum(-1, keepdim=True)
                    if self.normalize_advantage:
                        adv_all = adv_all / (adv_all.std() + 1e-8)
                    option_loss = (
                        option_loss
                        - self.option_critic_coef * (ev["option_probs"] * adv_all).sum(-1).mean()
                    )
                option_entropy = ev["option_entropy"].mean()

                # terminations with deliberation cost
                has_prev = data.has_prev
                n_prev = has_prev.sum().clamp(min=1.0)
                termination_loss = (
                    ev["beta_prev"]
                    * (data.termination_advantages + self.deliberation_cost)
                    * has_prev
                ).sum() / n_prev

                head_losses = {
                    "policy": policy_loss + self.ent_coef * entropy_loss,
                    "value": self.vf_coef * value_loss,
                    "option": self.option_coef * option_loss
                    - self.option_ent_coef * option_entropy,
                    "termination": self.termination_coef * termination_loss,
                }
                if warmup:
                    head_losses = {"value": head_losses["value"]}
                loss = th.stack(list(head_losses.values())).sum()

                with th.no_grad():
                    log_ratio = ev["log_prob"] - data.old_log_prob
                    approx_kl = float(th.mean((th.exp(log_ratio) - 1) - log_ratio))
                approx_kl_divs.append(approx_kl)
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    continue_training = False
                    logger.info("early stop at epoch %d: approx KL %.4f", epoch, approx_kl)
                    break

                self.policy.optimizer.zero_grad()
                norms = self._backward(head_losses)
                self.policy.optimizer.step()
                for head, norm in norms.items():
                    stats.setdefault(f"grad_norm_{head}", []).append(norm)

                stats["policy_gradient_loss"].append(policy_loss.item())
                stats["value_loss"].append(value_loss.item())
                stats["entropy_loss"].append(entropy_loss.item())
                stats["option_policy_loss"].append(option_loss.item())
                stats["option_entropy"].append(option_entropy.item())
                stats["termination_loss"].append(termination_loss.item())
                stats["beta_prev"].append(
                    float((ev["beta_prev"].detach() * has_prev).sum() / n_prev)
                )
                stats["clip_fraction"].append(
                    float(th.mean((th.abs(ratio - 1) > clip_range).float()))
                )
            stats["approx_kl"].extend(approx_kl_divs)
            self._n_updates += 1
            if not continue_training:
                break

        explained_var = explained_variance(
            self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()
        )
        for key, values in stats.items():
            if values:
                self.logger.record(f"train/{key}", float(np.mean(values)))
        self.logger.record("train/loss", float(loss.item()))
        self.logger.record("train/explained_variance", float(explained_var))
        self.logger.record("train/std", float(th.exp(self.policy.log_std).mean().item()))
        self.logger.record("train/log_std", float(self.policy.log_std.mean().item()))
        if self.value_warmup_steps:
            self.logger.record("train/value_warmup", float(warmup))
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)

    def _head_parameters(self) -> dict[str, list[th.nn.Parameter]]:
        """Parameters each head's loss reaches: ``policy``, ``value``, ``option`` (the ``opt``
        trunk and the option logits), ``termination`` (the ``opt`` trunk and beta's head);
        ``shared``: the features extractor's."""
        p = self.policy
        trunk = list(p.opt_net.parameters())
        return {
            "policy": [*p.pi_net.parameters(), *p.mean_head.parameters(), p.log_std],
            "value": [*p.vf_net.parameters(), *p.q_head.parameters()],
            "option": trunk + list(p.option_head.parameters()),
            "termination": trunk + list(p.termination_head.parameters()),
            "shared": list(p.features_extractor.parameters()),
        }

    def _backward(self, head_losses: dict[str, th.Tensor]) -> dict[str, float]:
        """Gradients of the summed head losses into ``.grad``, clipped per head
        (``clip_grad_per_head``) or as one vector; returns each head's norm before clipping."""
        params = self._head_parameters()
        names = list(head_losses)
        grads: dict[str, list[th.Tensor]] = {}
        # The heads' parameter sets overlap only in the opt trunk (option, termination) and
        # the features extractor's (none for a flat Box). Without shared features, one
        # backward pass of the losses but the termination's gives the other three heads'
        # gradients apart, and a second pass the termination's.
        apart = names if params["shared"] else [h for h in names if h == "termination"]
        together = [h for h in names if h not in apart]
        for k, head in enumerate(apart):
            targets = params[head] + params["shared"]
            g = th.autograd.grad(head_losses[head], targets,
                                 retain_graph=bool(together) or k < len(apart) - 1,
                                 allow_unused=True)
            grads[head] = [th.zeros_like(t) if gi is None else gi
                           for t, gi in zip(targets, g, strict=True)]
        if together:
            targets = [t for h in together for t in params[h]]
            g = th.autograd.grad(th.stack([head_losses[h] for h in together]).sum(), targets,
                                 allow_unused=True)
            g = [th.zeros_like(t) if gi is None else gi for t, gi in zip(targets, g, strict=True)]
            for h in together:
                grads[h], g = g[: len(params[h])], g[len(params[h]):]
        norms = {head: float(th.linalg.vector_norm(th.stack(
            [th.linalg.vector_norm(gi) for gi in grads[head]]))) for head in names}
        if self.clip_grad_per_head:
            for head in names:
                scale = min(1.0, self.max_grad_norm / (norms[head] + 1e-6))
                grads[head] = [gi * scale for gi in grads[head]]
        for head in names:
            for t, gi in zip(params[head] + params["shared"], grads[head], strict=True):
                t.grad = gi.clone() if t.grad is None else t.grad + gi
        if not self.clip_grad_per_head:
            total = th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            norms["total"] = float(total)
        return norms

    def learn(
        self: SelfPPOC,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "PPOC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfPPOC:
        """Train for ``total_timesteps`` env steps (summed over envs); see SB3 ``learn``."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    # ------------------------------------------------------------- inspection
    def option_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """Policy over options ``pi_Omega(. | s)``.

        Parameters
        ----------
        observation : numpy.ndarray, shape (*obs_shape,) or (B, *obs_shape)

        Returns
        -------
        numpy.ndarray, shape (B, n_options)
        """
        obs_tensor, _ = self.policy.obs_to_tensor(observation)
        with th.no_grad():
            heads = self.policy.heads(obs_tensor)
        return th.softmax(heads.option_logits, dim=-1).cpu().numpy()

    def termination_probabilities(self, observation: np.ndarray) -> np.ndarray:
        """Termination functions ``beta(s, o)``, shape (B, n_options)."""
        obs_tensor, _ = self.policy.obs_to_tensor(observation)
        with th.no_grad():
            heads = self.policy.heads(obs_tensor)
        return heads.beta.cpu().numpy()


#: Heads whose losses :meth:`PPOC._backward` clips apart.
_HEADS = ("policy", "value", "option", "termination")


def _used_actions(infos: list[dict], shape: tuple[int, int]) -> np.ndarray:
    """``(n_envs, A)`` float mask from each env's ``info["action_used"]``."""
    mask = np.empty(shape, dtype=np.float32)
    for idx, info in enumerate(infos):
        used = info.get("action_used")
        if used is None:
            raise ValueError("mask_unused_actions needs an env that reports info['action_used'] "
                             "at every step (the maze with feedback_owner='regulator')")
        used = np.asarray(used)
        if used.shape != shape[1:]:
            raise ValueError(f"info['action_used'] must have shape {shape[1:]}, got {used.shape}")
        mask[idx] = used
    return mask


class _NumpyStep:
    """One acting step's fields (:class:`~snake.learning.policies.OptionStep`) as numpy arrays."""

    __slots__ = ("action_log_probs", "actions", "beta_prev", "log_prob", "option_log_prob",
                 "options", "q", "q_prev", "selected", "state_value")

    def __init__(self, **fields: np.ndarray) -> None:
        for name in self.__slots__:
            setattr(self, name, fields[name])

    @classmethod
    def of(cls, step) -> _NumpyStep:
        """From a torch :class:`~snake.learning.policies.OptionStep`."""
        return cls(**{name: getattr(step, name).cpu().numpy() for name in cls.__slots__})
