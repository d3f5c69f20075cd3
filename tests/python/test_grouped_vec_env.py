"""GroupedSubprocVecEnv: the envs of a DummyVecEnv, a group per worker process."""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv

from snake.control.registry import policy_path
from snake.learning.grouped_vec_env import GroupedSubprocVecEnv
from snake.training.train_tasks import TaskLevel, make_c1_env, make_r2_env


@pytest.mark.parametrize(("in_main", "poll_seconds"), [(True, 0.005), (False, 0.0)])
def test_same_trajectories_as_a_dummy_vec_env(in_main: bool, poll_seconds: float) -> None:
    # 3 envs on 2 workers: a group of two and a group of one (the calling process's with
    # in_main)
    n, steps = 3, 80
    fn = functools.partial(make_r2_env, str(policy_path("c1")), "af", True)
    plain = make_vec_env(fn, n_envs=n, seed=11, vec_env_cls=DummyVecEnv)
    grouped = make_vec_env(fn, n_envs=n, seed=11, vec_env_cls=GroupedSubprocVecEnv,
                           vec_env_kwargs={"n_workers": 2, "in_main": in_main,
                                           "poll_seconds": poll_seconds})
    try:
        assert grouped.num_envs == n
        assert len(grouped.processes) == (1 if in_main else 2)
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
    # groups [0, 1] (stepped by the calling process) and [2] (a worker)
    venv = make_vec_env(functools.partial(make_c1_env, 0), n_envs=3, seed=0,
                        vec_env_cls=GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": 2})
    try:
        venv.env_method("set_level", 4, indices=[1])
        venv.env_method("set_level", 7, indices=[2])
        assert venv.env_method("get_level") == [0, 4, 7]
        venv.set_attr("note", "a", indices=[0, 2])
        venv.set_attr("note", "b", indices=[1])
        assert venv.get_attr("note") == ["a", "b", "a"]
        assert venv.env_is_wrapped(TaskLevel) == [True, True, True]
        assert len(venv.get_attr("spec")) == 3
    finally:
        venv.close()
    assert venv.closed and not any(p.is_alive() for p in venv.processes)
    with pytest.raises(ValueError, match="n_workers"):
        GroupedSubprocVecEnv([functools.partial(make_c1_env, 0)], n_workers=2)
    with pytest.raises(ValueError, match="poll_seconds"):
        GroupedSubprocVecEnv([functools.partial(make_c1_env, 0)], n_workers=1,
                             poll_seconds=-1.0)


def test_one_group_needs_no_worker_process() -> None:
    venv = GroupedSubprocVecEnv([functools.partial(make_c1_env, 0)] * 2, n_workers=1)
    plain = DummyVecEnv([functools.partial(make_c1_env, 0)] * 2)
    try:
        assert venv.processes == []
        venv.seed(3)
        plain.seed(3)
        np.testing.assert_array_equal(venv.reset(), plain.reset())
        action = np.stack([venv.action_space.sample() for _ in range(2)])
        np.testing.assert_array_equal(venv.step(action)[0], plain.step(action)[0])
    finally:
        venv.close()
        plain.close()


class _FailingStep(gym.Wrapper):
    def step(self, action):
        raise RuntimeError("env failed")


def test_close_after_an_env_in_the_calling_process_failed() -> None:
    # env 0 (the calling process's group) raises inside step_wait; env 1's worker has a
    # reply in flight, which close() must read instead of hanging
    fns = [lambda: _FailingStep(make_c1_env(0)), functools.partial(make_c1_env, 0)]
    venv = GroupedSubprocVecEnv(fns, n_workers=2)
    venv.reset()
    with pytest.raises(RuntimeError, match="env failed"):
        venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
    venv.close()
    assert venv.closed and not any(p.is_alive() for p in venv.processes)
