"""The batched frozen C1 of R2's training gives the trajectories of the per-worker C1."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from snake.control.option_policy import BatchedOptionPolicy, OptionPolicy
from snake.control.registry import policy_path
from snake.training.batched_c1 import BatchedC1VecEnv
from snake.training.train_tasks import make_r2_env, task_settings

C1 = str(policy_path("c1"))


def test_batched_option_policy_matches_one_robot_at_a_time() -> None:
    batch = BatchedOptionPolicy(C1, n=3)
    singles = [OptionPolicy(C1) for _ in range(3)]
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs = rng.normal(size=(3, batch.obs_dim)).astype(np.float32)
        actions, options, beta = batch(obs)
        for i, single in enumerate(singles):
            a, o, b = single(obs[i])
            # float32 matmuls of one row vs three rows: equal to rounding
            np.testing.assert_allclose(actions[i], a, atol=1e-6)
            assert options[i] == o
            assert beta[i] == pytest.approx(b, abs=1e-6)


# n = 1: the same torch kernels, so the trajectories are identical. n = 2: a 2-row matmul
# rounds differently in the last float32 bit (~1e-7); contact dynamics amplify that to 1e-5
# after ~100 steps, so the comparison covers 60 steps at 1e-4.
@pytest.mark.parametrize(("n", "steps", "atol"), [(1, 150, 0.0), (2, 60, 1e-4)])
def test_batched_c1_vec_env_reproduces_the_per_worker_c1(n: int, steps: int,
                                                          atol: float) -> None:
    feedback = "af"
    scale = task_settings("r2", C1).obs_scale(13)
    plain = DummyVecEnv([functools.partial(make_r2_env, C1, feedback)] * n)
    batched = BatchedC1VecEnv(
        DummyVecEnv([functools.partial(make_r2_env, C1, feedback, True)] * n), C1, scale)
    assert batched.observation_space == plain.observation_space
    assert batched.action_space == plain.action_space
    for venv in (plain, batched):
        venv.seed(7)
    obs_p, obs_b = plain.reset(), batched.reset()
    np.testing.assert_array_equal(obs_p, obs_b)
    rng = np.random.default_rng(1)
    low, high = plain.action_space.low, plain.action_space.high
    for _ in range(steps):
        action = rng.uniform(low, high, size=(n, low.size)).astype(np.float32)
        obs_p, rew_p, done_p, _ = plain.step(action)
        obs_b, rew_b, done_b, _ = batched.step(action)
        np.testing.assert_allclose(obs_b, obs_p, rtol=0, atol=atol)
        np.testing.assert_allclose(rew_b, rew_p, rtol=0, atol=atol)
        np.testing.assert_array_equal(done_b, done_p)
    plain.close()
    batched.close()


def test_batched_option_policy_acts_as_the_learner_deterministically() -> None:
    """The frozen policy's option bookkeeping (numpy) is the learner's ``act`` (torch).

    Chained over steps with terminations and re-selections, and with a reset robot;
    both pick by comparisons and indexing only, so they agree bit for bit.
    """
    import torch as th

    n = 4
    batch = BatchedOptionPolicy(C1, n=n)
    rng = np.random.default_rng(0)
    prev = th.zeros(n, dtype=th.long)
    starts = th.ones(n, dtype=th.bool)
    switches = 0
    for k in range(200):
        if k == 100:
            batch.reset(2)
            starts[2] = True
        # wide observations, so options end and are re-selected: the shipped C1 keeps
        # K_f 0.5 on its goals, and switches 2 times in these 200 steps at a scale of 2,
        # 26 times at 30
        obs = (30.0 * rng.normal(size=(n, batch.obs_dim))).astype(np.float32)
        actions, options, beta = batch(obs)
        with th.no_grad():
            step = batch.net.act(th.as_tensor(obs), prev, starts, deterministic=True)
            heads = batch.net.heads(th.as_tensor(obs))
        low, high = batch.net.primitive_space.low, batch.net.primitive_space.high
        np.testing.assert_array_equal(actions, np.clip(step.actions.numpy(), low, high))
        np.testing.assert_array_equal(options, step.options.numpy())
        np.testing.assert_array_equal(beta, heads.beta[th.arange(n), step.options].numpy())
        switches += int((step.options != prev)[~starts].sum())
        prev, starts = step.options, th.zeros(n, dtype=th.bool)
    assert switches > 20  # the comparison covered many option switches
