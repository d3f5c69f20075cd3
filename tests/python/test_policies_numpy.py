"""NumpyOptionActor (rollouts without torch) against the torch policy, and the clipped log-prob."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402
from support.toy_envs import RegimeGearEnv  # noqa: E402

from snake.control.registry import policy_path  # noqa: E402
from snake.learning.policies import (  # noqa: E402
    NumpyOptionActor,
    _log_ndtr,
    action_log_prob,
)
from snake.learning.policy_file import load_policy, parse_network_spec, save_policy  # noqa: E402
from snake.learning.ppoc import PPOC  # noqa: E402

torch.set_num_threads(1)
#: The numpy actor computes in float64, so it is compared with the torch policy run in
#: float64 (the same formulas: they agree to ~1e-12; 1e-6 is the issue's bound).
TOL = 1e-6
#: Against the float32 torch policy itself the difference is torch's float32 rounding: a few
#: ulps (1.2e-7 relative) over 64-wide sums, e.g. 2.7e-5 on the shipped C1's Q of 130.
REL32 = 2e-6


def _model(n_envs: int = 4, **kwargs) -> PPOC:
    venv = make_vec_env(RegimeGearEnv, n_envs=n_envs, seed=0, vec_env_cls=DummyVecEnv)
    model = PPOC("MlpPolicy", venv, seed=0, n_steps=64, batch_size=64, n_epochs=1,
                 device="cpu", **kwargs)
    # weights away from the orthogonal init's near-zero heads, so every output is non-trivial
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for p in model.policy.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=gen))
    return model


def _obs(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack([rng.choice([-1.0, 1.0], n), rng.uniform(0, 1, n)], axis=1).astype(np.float32)


def _double(policy):
    """A float64 copy of ``policy`` (SB3's preprocessing would cast observations to float32;
    the features of a flat Box are the observation itself)."""
    policy64 = copy.deepcopy(policy).double()
    policy64.extract_features = lambda obs, extractor: obs.reshape(len(obs), -1)
    return policy64


def _compare_heads(policy, obs: np.ndarray) -> None:
    actor = NumpyOptionActor(policy)
    mine = actor.heads(obs)
    with torch.no_grad():
        h64 = _double(policy).heads(torch.as_tensor(obs, dtype=torch.float64))
        h32 = policy.heads(torch.as_tensor(obs))
    for name in ("mean", "q", "option_logits", "beta"):
        np.testing.assert_allclose(mine[name], getattr(h64, name).numpy(), rtol=0, atol=TOL,
                                   err_msg=name)
        ref = getattr(h32, name).numpy()
        scale = np.abs(ref).max() + 1.0
        np.testing.assert_allclose(mine[name], ref, rtol=0, atol=REL32 * scale, err_msg=name)


def test_heads_equal_torch_within_1e_6():
    model = _model()
    obs = _obs(512)
    _compare_heads(model.policy, obs)
    assert np.abs(NumpyOptionActor(model.policy).heads(obs)["q"]).max() > 0.1  # not trivial


@pytest.mark.parametrize("name", ["c1", "r2_af"])
def test_heads_of_the_shipped_policies_equal_torch(name):
    policy = load_policy(policy_path(name))
    low = np.maximum(policy.observation_space.low, -5.0)
    high = np.minimum(policy.observation_space.high, 5.0)
    obs = np.random.default_rng(0).uniform(low, high, (1000, len(low))).astype(np.float32)
    _compare_heads(policy, obs)


def test_deterministic_act_and_continuation_equal_torch():
    model = _model()
    actor = NumpyOptionActor(model.policy)
    rng = np.random.default_rng(2)
    obs, prev = _obs(256), rng.integers(0, 2, 256)
    starts = rng.random(256) < 0.3
    policy64 = _double(model.policy)
    obs64 = torch.as_tensor(obs, dtype=torch.float64)
    with torch.no_grad():
        ref = policy64.act(obs64, torch.as_tensor(prev), torch.as_tensor(starts),
                           deterministic=True)
        ref_u = policy64.continuation_value(obs64, torch.as_tensor(prev))
    mine = actor.act(obs, prev, starts, np.random.default_rng(0), deterministic=True)
    np.testing.assert_array_equal(mine["options"], ref.options.numpy())
    np.testing.assert_array_equal(mine["selected"], ref.selected.numpy())
    for name in ("actions", "log_prob", "q", "state_value", "q_prev", "beta_prev",
                 "option_log_prob", "action_log_probs"):
        np.testing.assert_allclose(mine[name], getattr(ref, name).numpy(), rtol=0, atol=TOL,
                                   err_msg=name)
    np.testing.assert_allclose(actor.continuation_value(obs, prev), ref_u.numpy(), atol=TOL)


def test_sampled_steps_have_torchs_log_prob_and_the_policys_frequencies():
    model = _model()
    policy = model.policy
    actor = NumpyOptionActor(policy)
    n = 20000
    obs = np.tile(_obs(1, seed=4), (n, 1))
    prev, starts = np.zeros(n, np.int64), np.zeros(n, bool)
    step = actor.act(obs, prev, starts, np.random.default_rng(5))
    with torch.no_grad():
        h = policy.heads(torch.as_tensor(obs[:1]))
        opts = torch.as_tensor(step["options"])
        mean = h.mean[0][opts]
        std = torch.exp(policy.log_std)[opts]
        ref = policy._log_prob(torch.as_tensor(step["actions"]), mean, std)
    low, high = policy.primitive_space.low, policy.primitive_space.high
    clipped = (step["actions"] >= high) | (step["actions"] <= low)
    assert 0 < clipped.mean() < 1  # both branches of the clipped log-prob are exercised
    np.testing.assert_allclose(step["action_log_probs"], ref.numpy(), rtol=1e-5, atol=TOL)
    # terminations and re-selections at the policy's probabilities (binomial 4-sigma bounds)
    beta = float(h.beta[0, 0])
    assert abs(step["selected"].mean() - beta) < 4 * math.sqrt(beta * (1 - beta) / n)
    probs = torch.softmax(h.option_logits[0], -1).numpy()
    chosen = step["options"][step["selected"]]
    for k, pk in enumerate(probs):
        assert abs((chosen == k).mean() - pk) < 4 * math.sqrt(pk * (1 - pk) / len(chosen)) + 1e-3


def test_log_ndtr_matches_torch():
    z = np.r_[np.linspace(-80.0, 8.0, 400), -30.0, -30.000001, 0.0]
    ref = torch.special.log_ndtr(torch.as_tensor(z, dtype=torch.float64)).numpy()
    np.testing.assert_allclose(_log_ndtr(z), ref, rtol=1e-10, atol=1e-12)


def test_clipped_log_prob_is_the_clipped_actions_probability():
    mean = torch.tensor([[1.0, 0.0, -0.5]])
    std = torch.tensor([[0.2, 0.5, 0.3]])
    low, high = torch.full((3,), -1.0), torch.full((3,), 1.0)
    samples = torch.tensor([[1.7, 0.3, -2.5]])  # beyond high, inside, beyond low
    clipped = action_log_prob(samples, mean, std, low, high, clipped=True)
    gaussian = action_log_prob(samples, mean, std, low, high, clipped=False)
    normal = torch.distributions.Normal(mean, std)
    # a mean on the bound clips half of the samples: P = 0.5 whatever the sample
    assert clipped[0, 0].item() == pytest.approx(math.log(0.5), abs=1e-6)
    assert clipped[0, 1].item() == pytest.approx(normal.log_prob(samples)[0, 1].item(), abs=1e-6)
    assert clipped[0, 2].item() == pytest.approx(
        math.log(normal.cdf(torch.tensor(-1.0))[0, 2].item()), abs=1e-5)
    # the unclipped density of a far sample says nothing about the action the env received
    assert gaussian[0, 0].item() < math.log(0.5) - 4


def test_rollout_buffer_log_probs_are_the_policys(tmp_path):
    # the ratio of PPO's first epoch is 1 only if the stored log-probs are the policy's own
    model = _model(numpy_rollouts=True)

    class Go(BaseCallback):
        def _on_step(self) -> bool:
            return True

    _, callback = model._setup_learn(64 * 4, Go())
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)
    buf = model.rollout_buffer
    obs = torch.as_tensor(buf.observations.reshape(-1, 2))
    with torch.no_grad():
        ev = model.policy.evaluate(obs, torch.as_tensor(buf.actions.reshape(-1, 1)),
                                   torch.as_tensor(buf.options.reshape(-1)),
                                   torch.as_tensor(buf.prev_options.reshape(-1)))
    np.testing.assert_allclose(buf.log_probs.reshape(-1), ev["log_prob"].numpy(), atol=1e-5)
    np.testing.assert_allclose(buf.values.reshape(-1), ev["q"].numpy(), atol=TOL)
    # the distribution travels with the policy files
    weights = save_policy(model.policy, tmp_path / "p")
    assert load_policy(weights).action_distribution == "clipped"


def test_specs_without_a_distribution_are_the_gaussian_of_their_time():
    model = _model()
    from snake.learning.policy_file import network_spec

    spec = network_spec(model.policy)
    assert spec["action_distribution"] == "clipped"
    del spec["action_distribution"]
    assert parse_network_spec(spec)["action_distribution"] == "gaussian"
    with pytest.raises(ValueError, match="action_distribution"):
        parse_network_spec({**spec, "action_distribution": "tanh"})
