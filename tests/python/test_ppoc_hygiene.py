"""PPOC's training hygiene: return scaling, per-head gradient clips, normalized termination
advantages, the critic warm-up."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402
from support.toy_envs import RegimeGearEnv  # noqa: E402

from snake.learning.ppoc import PPOC  # noqa: E402

torch.set_num_threads(1)
KWARGS = {"n_steps": 64, "batch_size": 64, "n_epochs": 2, "learning_rate": 1e-3, "gamma": 0.9,
          "device": "cpu"}


class ScaledReward(gym.RewardWrapper):
    """The toy task in other reward units (x ``scale``)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale = scale

    def reward(self, reward: float) -> float:
        return self.scale * reward


def _model(scale: float = 1.0, **kwargs) -> PPOC:
    venv = make_vec_env(lambda: ScaledReward(RegimeGearEnv(), scale), n_envs=4, seed=0,
                        vec_env_cls=DummyVecEnv)
    return PPOC("MlpPolicy", venv, seed=0, **{**KWARGS, **kwargs})


def _rollout(model: PPOC) -> None:
    class Go(BaseCallback):
        def _on_step(self) -> bool:
            return True

    _, callback = model._setup_learn(model.n_steps * model.n_envs, Go())
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)


@pytest.mark.parametrize("normalize", [True, False])
def test_scaled_rewards_do_not_depend_on_the_reward_units(normalize):
    # the same reward stream in units x1 and x1000: once the first rollout has given the
    # return's scale, the scaled rewards are the same numbers
    rng = np.random.default_rng(0)
    rewards = rng.normal(-0.5, 1.0, (2, 64, 4))
    dones = rng.random((2, 64, 4)) < 1 / 32
    scaled = {}
    for units in (1.0, 1000.0):
        model = _model(normalize_reward=normalize)
        out = []
        for rollout in range(2):
            if normalize:
                model._rescale_critic()  # what collect_rollouts does first
            out.append([model._scale_rewards(units * r, d)
                        for r, d in zip(rewards[rollout], dones[rollout], strict=True)])
        scaled[units] = np.array(out)
    ratio = scaled[1000.0] / scaled[1.0]
    np.testing.assert_allclose(ratio[0], 1000.0, rtol=1e-9)  # the first rollout: as given
    if normalize:
        np.testing.assert_allclose(ratio[1], 1.0, rtol=1e-6)  # the 1e-8 in the variance
        assert np.abs(scaled[1.0][1]).std() < 1.0  # rewards of a return of std 1
    else:
        np.testing.assert_allclose(ratio[1], 1000.0, rtol=1e-9)


def test_rescaling_keeps_the_critics_values_in_reward_units():
    model = _model(1000.0)
    model.learn(2 * 64 * 4)  # two rollouts: the divisor is set before the second
    scale = model.reward_scale
    assert scale > 10.0  # the x1000 task's returns
    obs = torch.as_tensor(np.array([[1.0, 0.2], [-1.0, 0.7]], dtype=np.float32))
    with torch.no_grad():
        before = model.policy.heads(obs).q * model.reward_scale
    model.return_rms.var = model.return_rms.var * 4.0  # the return's std doubles
    model._rescale_critic()
    assert model.reward_scale == pytest.approx(np.sqrt(model.return_rms.var), rel=1e-6)
    assert model.reward_scale > 1.5 * scale
    with torch.no_grad():
        after = model.policy.heads(obs).q * model.reward_scale
    np.testing.assert_allclose(after.numpy(), before.numpy(), rtol=1e-5)


@pytest.mark.parametrize("normalize", [True, False])
def test_termination_advantages_are_on_a_unit_scale(normalize):
    model = _model(1000.0, normalize_reward=False, normalize_termination_advantage=normalize)
    _rollout(model)
    buf = model.rollout_buffer
    prev = buf.has_prev > 0.5
    std = buf.termination_advantages[prev].std()
    raw = (buf.q_prev - buf.state_values)[prev]
    assert np.sign(buf.termination_advantages[prev]).tolist() == np.sign(raw).tolist()
    if normalize:
        assert std == pytest.approx(1.0, rel=1e-4)
    else:
        assert std == pytest.approx(raw.std(), rel=1e-6)


@pytest.mark.parametrize("per_head", [True, False])
def test_each_heads_gradient_is_clipped_on_its_own(per_head):
    model = _model(clip_grad_per_head=per_head, max_grad_norm=0.5)
    p = model.policy
    # losses whose gradients are known: the policy's has norm 0.1 on the mean head's weight
    # (under the clip), the critic's 1e4 (far over it)
    n_mean = p.mean_head.weight.numel()
    losses = {"policy": 0.1 / np.sqrt(n_mean) * p.mean_head.weight.sum(),
              "value": 1e4 / np.sqrt(p.q_head.bias.numel()) * p.q_head.bias.sum(),
              "option": 0.0 * p.option_head.bias.sum(),
              "termination": 3.0 * p.termination_head.bias[0]}
    p.optimizer.zero_grad()
    norms = model._backward(losses)
    assert norms["policy"] == pytest.approx(0.1, rel=1e-5)
    assert norms["value"] == pytest.approx(1e4, rel=1e-5)
    assert norms["termination"] == pytest.approx(3.0, rel=1e-5)
    policy_grad = float(p.mean_head.weight.grad.norm())
    if per_head:
        assert policy_grad == pytest.approx(0.1, rel=1e-5)  # untouched by the critic's size
        assert float(p.q_head.bias.grad.norm()) == pytest.approx(0.5, rel=1e-4)
        assert float(p.termination_head.bias.grad.norm()) == pytest.approx(0.5, rel=1e-4)
    else:
        # one clip of the sum scales the policy's step by 0.5 / 1e4
        assert policy_grad == pytest.approx(0.1 * 0.5 / np.sqrt(1e8 + 0.01 + 9), rel=1e-3)


def test_training_logs_each_heads_gradient_norm():
    model = _model()
    model.learn(2 * 64 * 4)
    logged = model.logger.name_to_value
    for head in ("policy", "value", "option", "termination"):
        assert logged[f"train/grad_norm_{head}"] > 0
    assert "train/log_std" in logged


def test_value_warmup_fits_the_critic_with_the_policy_frozen():
    model = _model(value_warmup_steps=2 * 64 * 4)
    p = model.policy

    def actor():
        return [t.detach().clone() for m in (p.pi_net, p.mean_head, p.opt_net, p.option_head,
                                             p.termination_head) for t in m.parameters()] + [
            p.log_std.detach().clone()]

    before, critic = actor(), [t.detach().clone() for t in p.q_head.parameters()]
    model.learn(2 * 64 * 4)  # both rollouts inside the warm-up
    assert all(torch.equal(a, b) for a, b in zip(actor(), before, strict=True))
    assert not all(torch.equal(a, b) for a, b in
                   zip(p.q_head.parameters(), critic, strict=True))
    assert model.logger.name_to_value["train/value_warmup"] == 1.0
    model.learn(64 * 4, reset_num_timesteps=False)  # past it: the policy learns
    assert not all(torch.equal(a, b) for a, b in zip(actor(), before, strict=True))
    assert model.logger.name_to_value["train/value_warmup"] == 0.0


def test_value_warmup_has_its_own_learning_rate():
    moved = {}
    for lr in (None, 1e-1):
        model = _model(value_warmup_steps=64 * 4, value_warmup_learning_rate=lr)
        start = model.policy.q_head.weight.detach().clone()
        model.learn(64 * 4)
        moved[lr] = float((model.policy.q_head.weight.detach() - start).norm())
    # Adam's steps scale with the rate: 1e-1 against the schedule's 1e-3
    assert moved[1e-1] > 20 * moved[None] > 0


def test_the_reward_scale_travels_with_a_saved_model(tmp_path):
    # a resumed run keeps scaling rewards (and its critic) as it did
    model = _model(1000.0)
    model.learn(2 * 64 * 4)
    model.save(tmp_path / "m.zip")
    loaded = PPOC.load(tmp_path / "m.zip", env=model.env, device="cpu")
    assert loaded.reward_scale == model.reward_scale > 10.0
    assert loaded._reward_scale_set
    assert loaded.return_rms.var == model.return_rms.var
    assert loaded.policy.action_distribution == "clipped"
