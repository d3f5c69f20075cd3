"""GroupedSubprocVecEnv: the envs of a DummyVecEnv, a group per worker process."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

from snake.control.registry import policy_path
from snake.learning.grouped_vec_env import GroupedSubprocVecEnv
from snake.training.train_tasks import TaskLevel, make_c1_env, make_r2_env


def test_same_trajectories_as_a_dummy_vec_env() -> None:
    n, steps = 5, 80
    fn = functools.partial(make_r2_env, str(policy_path("c1")), "af", True)
    plain = make_vec_env(fn, n_envs=n, seed=11, vec_env_cls=DummyVecEnv)
    grouped = make_vec_env(fn, n_envs=n, seed=11, vec_env_cls=GroupedSubprocVecEnv,
                           vec_env_kwargs={"n_workers": 2})
    try:
        assert grouped.num_envs == n
        np.testing.assert_array_equal(grouped.reset(), plain.reset())
        rng = np.random.default_rng(0)
        low, high = plain.action_space.low, plain.action_space.high
        for _ in range(steps):
            action = rng.uniform(low, high, size=(n, low.size)).astype(np.float32)
            action[:, -2] = 2  # the channel's option index
            obs_p, rew_p, done_p, info_p = plain.step(action)
            obs_g, rew_g, done_g, info_g = grouped.step(action)
            # the same processes' arithmetic in another process: bit-identical
            np.testing.assert_array_equal(obs_g, obs_p)
            np.testing.assert_array_equal(rew_g, rew_p)
            np.testing.assert_array_equal(done_g, done_p)
            assert [i.get("time") for i in info_g] == [i.get("time") for i in info_p]
    finally:
        plain.close()
        grouped.close()


def test_attributes_and_methods_reach_the_right_envs() -> None:
    venv = make_vec_env(functools.partial(make_c1_env, 0), n_envs=3, seed=0,
                        vec_env_cls=GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": 2})
    try:
        venv.env_method("set_level", 4, indices=[1])
        assert venv.env_method("get_level") == [0, 4, 0]
        assert venv.env_is_wrapped(TaskLevel) == [True, True, True]
        assert len(venv.get_attr("spec")) == 3
    finally:
        venv.close()
    with pytest.raises(ValueError, match="n_workers"):
        GroupedSubprocVecEnv([functools.partial(make_c1_env, 0)], n_workers=2)


def _r2_vec_env(grouped: bool, n: int = 4):
    from snake.training.batched_c1 import BatchedC1VecEnv
    from snake.training.train_tasks import task_settings

    c1 = str(policy_path("c1"))
    fn = functools.partial(make_r2_env, c1, "af", True, max_episode_steps=40)
    venv = make_vec_env(fn, n_envs=n, seed=5,
                        vec_env_cls=GroupedSubprocVecEnv if grouped else DummyVecEnv,
                        vec_env_kwargs={"n_workers": 2} if grouped else None)
    return BatchedC1VecEnv(venv, c1, task_settings("r2", c1).obs_scale(13))


def _nearly_deterministic(model) -> None:
    """Option 0 always, no terminations, std 1e-13: the random draws no longer matter."""
    import torch as th

    p = model.policy
    with th.no_grad():
        p.log_std.fill_(-30.0)
        p.termination_head.weight.zero_()
        p.termination_head.bias.fill_(-40.0)
        p.option_head.weight.zero_()
        p.option_head.bias.copy_(th.tensor([40.0] + [0.0] * (p.n_options - 1)))


def test_pipelined_rollout_is_the_synchronous_one() -> None:
    """PPOC acting on one worker's envs while the other steps records the transitions of
    the batched loop on a DummyVecEnv: same observations, actions, rewards, episode starts
    and option data, buffer slot by buffer slot (episodes of 40 steps: two ends and
    resets inside the 64-step rollout)."""
    from snake.learning.grouped_vec_env import step_groups
    from snake.learning.ppoc import PPOC
    from snake.training.train_tasks import RECIPES

    buffers, counts = [], []
    for grouped in (True, False):
        venv = _r2_vec_env(grouped)
        try:
            assert (step_groups(venv) is not None) == grouped
            kw = {**RECIPES["r2"]["ppoc"], "n_steps": 64, "batch_size": 64, "n_epochs": 1}
            model = PPOC("MlpPolicy", venv, seed=0, **kw)
            _nearly_deterministic(model)
            model.learn(64 * venv.num_envs)  # one rollout (then one update)
            b = model.rollout_buffer
            buffers.append({k: np.array(getattr(b, k)) for k in
                            ("observations", "actions", "rewards", "episode_starts",
                             "options", "prev_options", "selected", "values")})
            counts.append((model.num_timesteps, len(model.ep_info_buffer)))
        finally:
            venv.close()
    pipelined, synchronous = buffers
    assert counts[0] == counts[1] == (256, 4)
    for key in pipelined:
        # the C1 forward per group of 2 instead of 4 rows, and actions = mean + 1e-13 noise:
        # last-bit differences only (measured < 1e-6 over the 64 steps)
        np.testing.assert_allclose(pipelined[key], synchronous[key], atol=1e-4, err_msg=key)
    assert synchronous["episode_starts"][1:].sum() == 4  # each env ended once inside


def test_stopping_a_pipelined_rollout_leaves_no_reply_unread() -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    from snake.learning.ppoc import PPOC
    from snake.training.train_tasks import RECIPES

    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            return self.num_timesteps < 40

    venv = _r2_vec_env(True)
    model = PPOC("MlpPolicy", venv, seed=0, **{**RECIPES["r2"]["ppoc"], "n_steps": 32})
    model.learn(10_000, callback=StopAt())
    assert model.num_timesteps == 40
    # both workers answer the next step (a reply left unread would be taken for it)
    obs = venv.reset()
    venv.step(np.zeros((venv.num_envs, venv.action_space.shape[0]), np.float32))
    assert obs.shape[0] == 4
    venv.close()
