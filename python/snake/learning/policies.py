"""Option-critic actor-critic policy for :class:`snake.learning.ppoc.PPOC` (torch, SB3 style).

Heads (``B`` = batch, ``O`` = number of options, ``A`` = primitive action dimension):

* intra-option Gaussian policies ``pi_o(a | s)``: means ``(B, O, A)`` from the ``pi``
  trunk, state-independent log-std parameter ``(O, A)``; the env receives the sample clipped
  to the action bounds, and ``action_distribution`` says which log-probability PPO uses
  (``"clipped"``: that of the clipped sample, Fujita and Maeda 2018; ``"gaussian"``: that of
  the unclipped sample, as SB3's PPO);
* option-value critic ``Q(s, o)``: ``(B, O)`` from the ``vf`` trunk;
* policy over options ``pi_Omega(o | s)``: logits ``(B, O)`` and termination functions
  ``beta(s, o) = sigmoid(.)``: ``(B, O)``, both from the ``opt`` trunk.

``V(s) = sum_o pi_Omega(o | s) Q(s, o)`` and the value of continuing option ``o`` into
``s`` is ``U(s, o) = (1 - beta(s, o)) Q(s, o) + beta(s, o) V(s)``.

The option is the recurrent state of the policy: :meth:`OptionCriticPolicy.predict`
takes and returns ``state = (options,)`` (int64, shape ``(n_envs,)``), like SB3's
recurrent policies, and re-selects the option at ``episode_start``.

:class:`NumpyOptionActor` is a numpy copy of the networks for rollouts: on the few
rows of a rollout step, torch's per-op overhead costs more than the matrix products.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import (
    BaseFeaturesExtractor,
    FlattenExtractor,
    create_mlp,
)
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from snake.learning.interface import n_options_of, primitive_space_of

__all__ = ["ACTION_DISTRIBUTIONS", "NumpyOptionActor", "OptionCriticPolicy", "OptionHeads",
           "OptionStep"]

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))  # as torch.distributions.Normal.log_prob
#: Values of ``action_distribution``: the log-probability of the clipped sample the env
#: receives (``"clipped"``), or of the Gaussian sample before the clip (``"gaussian"``).
ACTION_DISTRIBUTIONS = ("clipped", "gaussian")
#: Activations :class:`NumpyOptionActor` reproduces.
_NUMPY_ACTIVATIONS = {nn.Tanh: np.tanh, nn.ReLU: lambda x: np.maximum(x, 0.0)}


class OptionHeads(NamedTuple):
    """All network outputs for a batch of observations (shapes in the module docstring)."""

    mean: th.Tensor  # (B, O, A)
    log_std: th.Tensor  # (O, A)
    q: th.Tensor  # (B, O)
    option_logits: th.Tensor  # (B, O)
    beta: th.Tensor  # (B, O), termination probabilities in (0, 1)

    @property
    def option_log_probs(self) -> th.Tensor:
        """``log pi_Omega(o | s)``, shape (B, O)."""
        return th.log_softmax(self.option_logits, dim=-1)

    @property
    def state_value(self) -> th.Tensor:
        """``V(s) = sum_o pi_Omega(o|s) Q(s, o)``, shape (B,)."""
        return (th.softmax(self.option_logits, dim=-1) * self.q).sum(dim=-1)


class OptionStep(NamedTuple):
    """Result of one acting step (all tensors have leading dimension B)."""

    actions: th.Tensor  # (B, A) primitive actions (unclipped samples)
    options: th.Tensor  # (B,) int64 active option after termination/selection
    selected: th.Tensor  # (B,) bool, option (re-)selected by pi_Omega this step
    log_prob: th.Tensor  # (B,) log pi_o(a | s) of the active option
    q: th.Tensor  # (B,) Q(s, o) of the active option
    state_value: th.Tensor  # (B,) V(s)
    q_prev: th.Tensor  # (B,) Q(s, o_prev) (0 where there is no previous option)
    beta_prev: th.Tensor  # (B,) beta(s, o_prev) (0 where there is no previous option)
    option_log_prob: th.Tensor  # (B,) log pi_Omega(o | s)
    action_log_probs: th.Tensor  # (B, A) log-density of each action component


def _run(layers: nn.Sequential, x: th.Tensor) -> th.Tensor:
    """``layers(x)`` through each layer's ``forward``, skipping nn.Module's call machinery.

    Rollouts evaluate the heads on a few rows per step, where that machinery costs about
    a third of the heads' time. The policy registers no hooks.
    """
    for layer in layers:
        x = layer.forward(x)
    return x


def _gather(x: th.Tensor, idx: th.Tensor) -> th.Tensor:
    """``x[b, idx[b]]`` for x of shape (B, O, ...) and idx of shape (B,)."""
    return x[th.arange(x.shape[0], device=x.device), idx.long()]


def action_log_prob(actions: th.Tensor, mean: th.Tensor, std: th.Tensor, low: th.Tensor,
                    high: th.Tensor, clipped: bool) -> th.Tensor:
    """Per-component log-probability (B, A) of Gaussian samples ``actions`` (before the clip).

    With ``clipped``, a sample at or beyond a bound is the clipped action the env received:
    its probability is the Gaussian's tail mass beyond that bound (the censored Gaussian of
    clipped-action policy gradients, Fujita and Maeda 2018). Otherwise the Gaussian density of
    the sample itself.
    """
    log_prob = -((actions - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI
    if not clipped:
        return log_prob
    above = th.special.log_ndtr((mean - high) / std)  # log P(sample >= high)
    below = th.special.log_ndtr((low - mean) / std)  # log P(sample <= low)
    return th.where(actions >= high, above, th.where(actions <= low, below, log_prob))


class OptionCriticPolicy(BasePolicy):
    """Actor-critic policy with options, intra-option Gaussians and terminations.

    Parameters
    ----------
    observation_space : gymnasium.spaces.Box
        Observation space.
    action_space : gymnasium.spaces.Box
        Flat option action space ``[primitive..., option]`` (see
        :mod:`snake.learning.interface`); ``n_options = high[-1] + 1``.
    lr_schedule : callable
        Learning-rate schedule (progress remaining -> learning rate).
    net_arch : dict or list of int, optional
        Hidden layer sizes; a list is used for all three trunks, a dict may set
        ``"pi"``, ``"vf"`` and ``"opt"`` separately. Default ``[64, 64]`` each.
    activation_fn : type of torch.nn.Module, default torch.nn.Tanh
        Activation of the hidden layers.
    log_std_init : float, default 0.0
        Initial log standard deviation of the intra-option Gaussians.
    ortho_init : bool, default True
        Orthogonal initialization as in SB3's ``ActorCriticPolicy``.
    use_sde : bool, default False
        Must be False (gSDE is not supported); accepted for SB3 compatibility.
    action_distribution : {"clipped", "gaussian"}, default "clipped"
        Log-probability of an action (see :func:`action_log_prob`): ``"clipped"`` is that of
        the clipped action the env received (its Gaussian tail mass at a bound), so a policy
        whose mean sits at a bound is not pushed by samples the clip discarded;
        ``"gaussian"`` the density of the unclipped sample (SB3's PPO; the policies shipped
        before this choice). Acting is the same for both. The entropy bonus uses the
        Gaussian's entropy for both.
    features_extractor_class, features_extractor_kwargs, normalize_images,
    optimizer_class, optimizer_kwargs :
        As in SB3's ``ActorCriticPolicy``.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        log_std_init: float = 0.0,
        ortho_init: bool = True,
        use_sde: bool = False,
        action_distribution: str = "clipped",
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        if use_sde:
            raise ValueError("OptionCriticPolicy does not support gSDE")
        if action_distribution not in ACTION_DISTRIBUTIONS:
            raise ValueError(f"action_distribution must be one of {ACTION_DISTRIBUTIONS}, "
                             f"got {action_distribution!r}")
        if optimizer_kwargs is None:
            optimizer_kwargs = {}
            if optimizer_class == th.optim.Adam:
                optimizer_kwargs["eps"] = 1e-5
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            normalize_images=normalize_images,
            squash_output=False,
        )
        self.n_options = n_options_of(action_space)
        self.primitive_space = primitive_space_of(action_space)
        self.primitive_dim = int(self.primitive_space.shape[0])
        self.action_distribution = action_distribution
        # plain tensors, not buffers: the state dict (the policy files) holds the weights only
        self._low = th.as_tensor(self.primitive_space.low, dtype=th.float32)
        self._high = th.as_tensor(self.primitive_space.high, dtype=th.float32)
        if net_arch is None:
            net_arch = [64, 64]
        if isinstance(net_arch, dict):
            arch = {k: list(net_arch.get(k, [64, 64])) for k in ("pi", "vf", "opt")}
        else:
            arch = {k: list(net_arch) for k in ("pi", "vf", "opt")}
        self.net_arch = net_arch
        self.activation_fn = activation_fn
        self.log_std_init = log_std_init
        self.ortho_init = ortho_init

        self.features_extractor = self.make_features_extractor()
        self.features_dim = self.features_extractor.features_dim
        n_o, n_a = self.n_options, self.primitive_dim

        def trunk(sizes: list[int]) -> tuple[nn.Module, int]:
            layers = create_mlp(self.features_dim, -1, sizes, activation_fn)
            return nn.Sequential(*layers), (sizes[-1] if sizes else self.features_dim)

        self.pi_net, pi_dim = trunk(arch["pi"])
        self.vf_net, vf_dim = trunk(arch["vf"])
        self.opt_net, opt_dim = trunk(arch["opt"])
        self.mean_head = nn.Linear(pi_dim, n_o * n_a)
        self.log_std = nn.Parameter(th.full((n_o, n_a), float(log_std_init)))
        self.q_head = nn.Linear(vf_dim, n_o)
        self.option_head = nn.Linear(opt_dim, n_o)
        self.termination_head = nn.Linear(opt_dim, n_o)

        if ortho_init:
            gains = {
                self.features_extractor: np.sqrt(2),
                self.pi_net: np.sqrt(2),
                self.vf_net: np.sqrt(2),
                self.opt_net: np.sqrt(2),
                self.mean_head: 0.01,
                self.q_head: 1.0,
                self.option_head: 0.01,
                self.termination_head: 0.01,
            }
            for module, gain in gains.items():
                module.apply(partial(self.init_weights, gain=gain))
        self.optimizer = self.optimizer_class(
            self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            {
                "net_arch": self.net_arch,
                "activation_fn": self.activation_fn,
                "log_std_init": self.log_std_init,
                "ortho_init": self.ortho_init,
                "action_distribution": self.action_distribution,
                "lr_schedule": self._dummy_schedule,
            }
        )
        return data

    # ------------------------------------------------------------------ networks
    def heads(self, obs: PyTorchObs) -> OptionHeads:
        """Evaluate every head.

        Parameters
        ----------
        obs : torch.Tensor, shape (B, *obs_shape)

        Returns
        -------
        OptionHeads
        """
        features = self.extract_features(obs, self.features_extractor)
        mean, option_logits, beta = self._actor(features)
        return OptionHeads(
            mean=mean,
            log_std=self.log_std,
            q=self.q_head.forward(_run(self.vf_net, features)),
            option_logits=option_logits,
            beta=beta,
        )

    def actor_heads(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """The heads a robot acting with a frozen policy needs: no critic.

        Parameters
        ----------
        obs : torch.Tensor, shape (B, *obs_shape)

        Returns
        -------
        mean : torch.Tensor, shape (B, O, A)
        option_logits : torch.Tensor, shape (B, O)
        beta : torch.Tensor, shape (B, O)
            The same numbers as :meth:`heads`' fields of those names.
        """
        return self._actor(self.extract_features(obs, self.features_extractor))

    def _actor(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        mean = self.mean_head.forward(_run(self.pi_net, features))
        latent_opt = _run(self.opt_net, features)
        return (mean.view(-1, self.n_options, self.primitive_dim),
                self.option_head.forward(latent_opt),
                th.sigmoid(self.termination_head.forward(latent_opt)))

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> OptionStep:
        """Act from scratch (every env re-selects its option); see :meth:`act`."""
        n = obs.shape[0]  # type: ignore[union-attr]
        zeros = th.zeros(n, dtype=th.long, device=self.device)
        return self.act(obs, zeros, th.ones(n, dtype=th.bool, device=self.device), deterministic)

    def act(
        self,
        obs: PyTorchObs,
        prev_options: th.Tensor,
        episode_starts: th.Tensor,
        deterministic: bool = False,
    ) -> OptionStep:
        """One call-and-return step: terminate, maybe select a new option, sample an action.

        Parameters
        ----------
        obs : torch.Tensor, shape (B, *obs_shape)
        prev_options : torch.Tensor, shape (B,), int64
            Option active at the previous step (ignored where ``episode_starts``).
        episode_starts : torch.Tensor, shape (B,), bool
            True where a new episode starts: the option is always (re-)selected.
        deterministic : bool, default False
            Terminate iff ``beta > 0.5``, pick the most probable option, use the mean action.

        Returns
        -------
        OptionStep
        """
        # The distributions' formulas written out: torch.distributions objects cost more
        # than the network on the rollout's few rows. Same ops, same random draws.
        h = self.heads(obs)
        prev = prev_options.long()
        has_prev = ~episode_starts.bool()
        beta_prev = _gather(h.beta, prev) * has_prev
        if deterministic:
            terminate = beta_prev > 0.5
        else:
            terminate = th.bernoulli(beta_prev).bool()
        selected = terminate | ~has_prev
        option_log_probs = h.option_logits - h.option_logits.logsumexp(dim=-1, keepdim=True)
        if deterministic:
            new_options = h.option_logits.argmax(dim=-1)
        else:
            new_options = th.multinomial(th.softmax(option_log_probs, dim=-1), 1, True)[:, 0]
        options = th.where(selected, new_options, prev)
        mean = _gather(h.mean, options)
        std = th.exp(h.log_std)[options]
        actions = mean if deterministic else th.normal(mean, std)
        log_prob = self._log_prob(actions, mean, std)
        return OptionStep(
            actions=actions,
            options=options,
            selected=selected,
            log_prob=log_prob.sum(dim=-1),
            q=_gather(h.q, options),
            state_value=h.state_value,
            q_prev=_gather(h.q, prev) * has_prev,
            beta_prev=beta_prev,
            option_log_prob=_gather(option_log_probs, options),
            action_log_probs=log_prob,
        )

    def _log_prob(self, actions: th.Tensor, mean: th.Tensor, std: th.Tensor) -> th.Tensor:
        """Per-component log-probabilities (B, A) of this policy's action distribution."""
        return action_log_prob(actions, mean, std, self._low.to(mean.device),
                               self._high.to(mean.device), self.action_distribution == "clipped")

    @property
    def supports_numpy(self) -> bool:
        """Whether :class:`NumpyOptionActor` reproduces this policy (flatten features,
        tanh or ReLU trunks)."""
        return (isinstance(self.features_extractor, FlattenExtractor)
                and self.activation_fn in _NUMPY_ACTIVATIONS)

    def continuation_value(self, obs: PyTorchObs, options: th.Tensor) -> th.Tensor:
        """``U(s, o) = (1 - beta(s, o)) Q(s, o) + beta(s, o) V(s)``, shape (B,).

        Used to bootstrap at rollout ends and time-limit truncations.
        """
        h = self.heads(obs)
        beta = _gather(h.beta, options)
        return (1.0 - beta) * _gather(h.q, options) + beta * h.state_value

    def evaluate(
        self,
        obs: PyTorchObs,
        actions: th.Tensor,
        options: th.Tensor,
        prev_options: th.Tensor,
        action_mask: th.Tensor | None = None,
    ) -> dict[str, th.Tensor]:
        """Quantities for the PPOC losses on a minibatch.

        Parameters
        ----------
        obs : torch.Tensor, shape (B, *obs_shape)
        actions : torch.Tensor, shape (B, A)
            Primitive actions that were sampled (the Gaussian samples, before the clip).
        options : torch.Tensor, shape (B,)
            Active options.
        prev_options : torch.Tensor, shape (B,)
            Options active at the previous step (any value where there was none).
        action_mask : torch.Tensor, shape (B, A), optional
            1 where an action component acted on the env, 0 where it was discarded; the
            log-probability and entropy then sum over the used components only (default:
            all).

        Returns
        -------
        dict of torch.Tensor, each shape (B,)
            ``log_prob`` (:func:`action_log_prob`), ``entropy`` (intra-option, the
            Gaussian's), ``q`` (Q(s, o)),
            ``option_log_prob``, ``option_entropy``, ``beta_prev`` (beta(s, o_prev));
            and of shape (B, O): ``option_probs`` (pi_Omega(. | s)), ``q_all`` (Q(s, .)).
        """
        h = self.heads(obs)
        options = options.long()
        mean = _gather(h.mean, options)
        std = th.exp(h.log_std)[options]
        dist_omega = th.distributions.Categorical(logits=h.option_logits)
        log_prob = self._log_prob(actions, mean, std)
        entropy = (0.5 + _LOG_SQRT_2PI + std.log()).expand_as(log_prob)  # Gaussian entropy
        if action_mask is not None:
            log_prob, entropy = log_prob * action_mask, entropy * action_mask
        return {
            "log_prob": log_prob.sum(dim=-1),
            "entropy": entropy.sum(dim=-1),
            "q": _gather(h.q, options),
            "option_log_prob": dist_omega.log_prob(options),
            "option_entropy": dist_omega.entropy(),
            "beta_prev": _gather(h.beta, prev_options.long()),
            "option_probs": th.softmax(h.option_logits, dim=-1),
            "q_all": h.q,
        }

    # ---------------------------------------------------------------- prediction
    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        """Full env action ``[primitive..., option]`` with the option re-selected (B, A + 1)."""
        step = self.forward(observation, deterministic)
        return th.cat([step.actions, step.options.unsqueeze(-1).to(step.actions.dtype)], dim=-1)

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """Env action from observations, carrying the active option as state.

        Parameters
        ----------
        observation : numpy.ndarray, shape (*obs_shape,) or (n_envs, *obs_shape)
        state : tuple of one numpy.ndarray (n_envs,) int64, optional
            Options active at the previous step; ``None`` = start of episode everywhere.
        episode_start : numpy.ndarray, shape (n_envs,), bool, optional
            True where an episode starts (option re-selected). ``None`` means False if
            ``state`` is given, else True.
        deterministic : bool, default False
            See :meth:`act`.

        Returns
        -------
        action : numpy.ndarray, shape (A + 1,) or (n_envs, A + 1), float32
            ``[primitive (clipped to bounds)..., option index]``.
        state : tuple of one numpy.ndarray (n_envs,) int64
            Active options, to pass back at the next call.
        """
        self.set_training_mode(False)
        obs_tensor, vectorized = self.obs_to_tensor(observation)
        n = obs_tensor.shape[0]  # type: ignore[union-attr]
        if state is None:
            prev = np.zeros(n, dtype=np.int64)
            starts = np.ones(n, dtype=bool) if episode_start is None else episode_start
        else:
            prev = np.asarray(state[0], dtype=np.int64).reshape(n)
            starts = np.zeros(n, dtype=bool) if episode_start is None else episode_start
        starts = np.asarray(starts, dtype=bool).reshape(n)
        with th.no_grad():
            step = self.act(
                obs_tensor,
                th.as_tensor(prev, device=self.device),
                th.as_tensor(starts, device=self.device),
                deterministic,
            )
        prim = np.clip(
            step.actions.cpu().numpy(), self.primitive_space.low, self.primitive_space.high
        )
        options = step.options.cpu().numpy().astype(np.int64)
        action = np.concatenate([prim, options[:, None].astype(prim.dtype)], axis=1)
        action = action.astype(self.action_space.dtype)
        if not vectorized:
            action = action.squeeze(axis=0)
        return action, (options,)


def _log_ndtr(z: np.ndarray) -> np.ndarray:
    """``log Phi(z)`` elementwise (float64), as ``torch.special.log_ndtr``.

    ``erfc`` down to z = -30 (where float64 still holds it), the asymptotic series
    ``-z^2/2 - log(-z) - log sqrt(2 pi) + log(1 - 1/z^2 + 3/z^4 - 15/z^6 + 105/z^8)`` below
    (its next term is < 1e-12 there).
    """
    z = np.asarray(z, dtype=np.float64)
    out = np.empty_like(z)
    far = z < -30.0
    near = ~far
    out[near] = np.log(0.5 * np.array([math.erfc(-v / math.sqrt(2.0)) for v in z[near]]))
    if far.any():
        zf = z[far]
        r = 1.0 / zf**2
        out[far] = (-0.5 * zf**2 - np.log(-zf) - _LOG_SQRT_2PI
                    + np.log1p(-r + 3 * r**2 - 15 * r**3 + 105 * r**4))
    return out


class NumpyOptionActor:
    """Numpy copy of an :class:`OptionCriticPolicy` acting as its :meth:`act`.

    For rollouts: a snapshot of the weights (take a new one after every update), the same
    formulas in float64, numpy's random generator instead of torch's. The outputs are those
    of the torch policy run in float64 (to 1e-6, tests/python/test_policies_numpy.py; the
    float32 torch policy differs from both by its own rounding, ~1e-7 relative).

    Parameters
    ----------
    policy : OptionCriticPolicy
        A policy with :attr:`~OptionCriticPolicy.supports_numpy`.
    """

    def __init__(self, policy: OptionCriticPolicy) -> None:
        if not policy.supports_numpy:
            raise ValueError("NumpyOptionActor needs a FlattenExtractor and tanh or ReLU trunks")

        def _linear(layer: nn.Linear) -> tuple[np.ndarray, np.ndarray]:
            return (layer.weight.detach().cpu().double().numpy().T.copy(),
                    layer.bias.detach().cpu().double().numpy().copy())

        def weights(layers) -> list[tuple[np.ndarray, np.ndarray] | None]:
            # None marks an activation
            return [_linear(layer) if isinstance(layer, nn.Linear) else None for layer in layers]

        self._act_fn = _NUMPY_ACTIVATIONS[policy.activation_fn]
        self._pi, self._vf, self._opt = (weights(policy.pi_net), weights(policy.vf_net),
                                         weights(policy.opt_net))
        self._mean, self._q = _linear(policy.mean_head), _linear(policy.q_head)
        self._option, self._termination = (_linear(policy.option_head),
                                           _linear(policy.termination_head))
        self.log_std = policy.log_std.detach().cpu().double().numpy().copy()
        self.std = np.exp(self.log_std)
        self.n_options, self.primitive_dim = policy.n_options, policy.primitive_dim
        self.low = policy.primitive_space.low.astype(np.float64)
        self.high = policy.primitive_space.high.astype(np.float64)
        self.clipped = policy.action_distribution == "clipped"

    def _trunk(self, layers, x: np.ndarray) -> np.ndarray:
        for layer in layers:
            x = self._act_fn(x) if layer is None else x @ layer[0] + layer[1]
        return x

    def heads(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """``mean`` (B, O, A), ``q``, ``option_logits``, ``beta`` (B, O), float64.

        Parameters
        ----------
        obs : numpy.ndarray, shape (B, *obs_shape)
        """
        # the float32 observation torch would see, then float64 arithmetic
        x = np.asarray(obs, dtype=np.float32).astype(np.float64).reshape(len(obs), -1)
        w, b = self._mean
        mean = (self._trunk(self._pi, x) @ w + b).reshape(-1, self.n_options, self.primitive_dim)
        w, b = self._q
        q = self._trunk(self._vf, x) @ w + b
        latent = self._trunk(self._opt, x)
        w, b = self._option
        logits = latent @ w + b
        w, b = self._termination
        beta = 0.5 * (1.0 + np.tanh(0.5 * (latent @ w + b)))  # sigmoid without overflow
        return {"mean": mean, "q": q, "option_logits": logits, "beta": beta}

    @staticmethod
    def _state_value(q: np.ndarray, logits: np.ndarray) -> np.ndarray:
        z = logits - logits.max(axis=-1, keepdims=True)
        probs = np.exp(z) / np.exp(z).sum(axis=-1, keepdims=True)
        return (probs * q).sum(axis=-1)

    def log_prob(self, actions: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
        """Per-component log-probabilities (B, A), as :func:`action_log_prob`."""
        log_prob = -((actions - mean) ** 2) / (2 * std**2) - np.log(std) - _LOG_SQRT_2PI
        if self.clipped:
            above, below = actions >= self.high, actions <= self.low
            if above.any():
                log_prob[above] = _log_ndtr(((mean - self.high) / std)[above])
            if below.any():
                log_prob[below] = _log_ndtr(((self.low - mean) / std)[below])
        return log_prob

    def act(self, obs: np.ndarray, prev_options: np.ndarray, episode_starts: np.ndarray,
            rng: np.random.Generator, deterministic: bool = False) -> dict[str, np.ndarray]:
        """One call-and-return step, as :meth:`OptionCriticPolicy.act`, in numpy.

        Parameters
        ----------
        obs : numpy.ndarray, shape (B, *obs_shape)
        prev_options : numpy.ndarray, shape (B,), int
        episode_starts : numpy.ndarray, shape (B,), bool
        rng : numpy.random.Generator
            Source of the termination, option and action draws.
        deterministic : bool, default False

        Returns
        -------
        dict of numpy.ndarray
            The fields of :class:`OptionStep`.
        """
        h = self.heads(obs)
        n = len(prev_options)
        rows = np.arange(n)
        prev = np.asarray(prev_options, dtype=np.int64)
        has_prev = ~np.asarray(episode_starts, dtype=bool)
        beta_prev = h["beta"][rows, prev] * has_prev
        terminate = beta_prev > 0.5 if deterministic else rng.random(n) < beta_prev
        selected = terminate | ~has_prev
        logits = h["option_logits"]
        z = logits - logits.max(axis=-1, keepdims=True)
        option_log_probs = z - np.log(np.exp(z).sum(axis=-1, keepdims=True))
        if deterministic:
            new_options = logits.argmax(axis=-1)
        else:
            cdf = np.cumsum(np.exp(option_log_probs), axis=-1)
            new_options = np.minimum((rng.random(n)[:, None] * cdf[:, -1:] > cdf).sum(axis=-1),
                                     self.n_options - 1)
        options = np.where(selected, new_options, prev)
        mean = h["mean"][rows, options]
        std = self.std[options]
        actions = mean if deterministic else (
            mean + std * rng.standard_normal(mean.shape))
        # the float32 action the buffer stores, so that its log-prob is the stored one's
        actions = actions.astype(np.float32).astype(np.float64)
        log_prob = self.log_prob(actions, mean, std)
        q = h["q"]
        return {
            "actions": actions,
            "options": options,
            "selected": selected,
            "log_prob": log_prob.sum(axis=-1),
            "q": q[rows, options],
            "state_value": self._state_value(q, logits),
            "q_prev": q[rows, prev] * has_prev,
            "beta_prev": beta_prev,
            "option_log_prob": option_log_probs[rows, options],
            "action_log_probs": log_prob,
        }

    def continuation_value(self, obs: np.ndarray, options: np.ndarray) -> np.ndarray:
        """``U(s, o) = (1 - beta(s, o)) Q(s, o) + beta(s, o) V(s)``, shape (B,)."""
        h = self.heads(obs)
        rows = np.arange(len(options))
        beta = h["beta"][rows, options]
        return ((1.0 - beta) * h["q"][rows, options]
                + beta * self._state_value(h["q"], h["option_logits"]))
