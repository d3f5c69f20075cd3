"""Behaviour-cloning warm starts of C1 and R2 (snake.training.warm_start)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from snake.control.adapters import C1_OBS_SCALE, MAZE_OBS_SCALE
from snake.control.registry import policy_path
from snake.envs.tonic import HeadingTonicPolicy
from snake.training.train_tasks import (
    C1_OPTIONS,
    C1_TEACHER_KF,
    RECIPES,
    c1_teacher,
    make_c1_env,
    make_r2_env,
)
from snake.training.warm_start import (
    ReflexTeacher,
    _discounted,
    behaviour_clone,
    collect_demonstrations,
)

ENV_FN = functools.partial(make_c1_env, 0)
TEACHER = HeadingTonicPolicy(gain=2.0, option=C1_OPTIONS.index(C1_TEACHER_KF))


def test_discounted_returns():
    np.testing.assert_allclose(_discounted([1.0, 0.0, 2.0], 0.5), [1.5, 1.0, 2.0])


def test_c1_teacher_runs_at_the_given_k_f():
    # the option is the K_f's index; the pattern is the steering map measured at that K_f
    # (its ratios move by < 1 % over the options, snake.analysis.steering)
    for kf in C1_OPTIONS:
        teacher = c1_teacher(kf)
        assert teacher.option == C1_OPTIONS.index(kf)
        assert teacher.pattern[0] == pytest.approx(1.0)
        np.testing.assert_allclose(teacher.pattern, c1_teacher().pattern, atol=0.01)
    assert c1_teacher() == c1_teacher(C1_TEACHER_KF)
    with pytest.raises(ValueError, match="not one of C1's options"):
        c1_teacher(0.3)


def test_demonstrations_hold_the_teacher_actions():
    demos = collect_demonstrations(ENV_FN, TEACHER, C1_OBS_SCALE, 150, range(0, 7, 6), seed=0)
    assert len(demos) == 300
    assert demos.obs.shape == (300, 13) and demos.actions.shape == (300, 4)
    assert demos.returns.shape == (300,) and demos.option == TEACHER.option
    # the returns restart at each level's segment: replaying the teacher on level 0 gives
    # rewards r_t with returns[t] = r_t + 0.99 returns[t + 1] and returns[149] = r_149
    env = ENV_FN()
    try:
        env.get_wrapper_attr("set_level")(0)
        obs, _ = env.reset(seed=0)
        rewards = []
        for _ in range(150):
            action, option, _ = TEACHER(obs * C1_OBS_SCALE)
            obs, r, *_ = env.step(np.append(action, option).astype(np.float32))
            rewards.append(r)
    finally:
        env.close()
    np.testing.assert_allclose(demos.returns[:150], _discounted(rewards, 0.99), rtol=1e-5)
    assert demos.returns[149] == pytest.approx(rewards[-1], rel=1e-5)
    # the teacher's rule on the raw heading error (C1_OBS_SCALE[2] = 1 rad)
    expected = np.clip(-2.0 * demos.obs[:, 2], -1, 1)
    np.testing.assert_allclose(demos.actions, np.repeat(expected[:, None], 4, 1), atol=1e-6)
    # level 6 goals lie up to 45 deg off the heading: the teacher steers, not a constant
    assert np.ptp(demos.actions[:, 0]) > 0.5
    with pytest.raises(ValueError, match="steps_per_level"):
        collect_demonstrations(ENV_FN, TEACHER, C1_OBS_SCALE, 0, range(1))


def test_behaviour_clone_imitates_the_teacher_on_new_states():
    import torch as th
    from stable_baselines3.common.vec_env import DummyVecEnv

    from snake.learning.ppoc import PPOC

    train = collect_demonstrations(ENV_FN, TEACHER, C1_OBS_SCALE, 600, range(0, 7, 2), seed=0)
    held_out = collect_demonstrations(ENV_FN, TEACHER, C1_OBS_SCALE, 300, range(1, 7, 2),
                                      seed=100)
    venv = DummyVecEnv([ENV_FN])
    try:
        model = PPOC("MlpPolicy", venv, seed=0, **RECIPES["c1"]["ppoc"])
    finally:
        venv.close()
    o = TEACHER.option
    x = th.as_tensor(held_out.obs)

    def mse() -> float:
        with th.no_grad():
            return float(((model.policy.heads(x).mean[:, o] - th.as_tensor(held_out.actions))
                          ** 2).mean())

    before = mse()
    losses = behaviour_clone(model, train, epochs=40, seed=0)
    after = mse()
    # measured: before 0.19 (untrained mean ~ 0), after ~ 0.002 on unseen states; the
    # steering law is smooth in theta_g, so 10x lower is a loose bound for a fitted policy
    assert after < 0.1 * before, (before, after)
    assert losses["mean_mse"] < 0.01
    with th.no_grad():
        h = model.policy.heads(x)
    # the policy over options picks the teacher's K_f and keeps it (beta < 0.5)
    assert (h.option_logits.argmax(1) == o).all()
    assert (h.beta[:, o] < 0.5).all()
    # the critic fits the teacher's returns better than their mean (where it starts) does,
    # on the training states: the returns of the short recorded segments are cut at the
    # segment end, which the observation does not show (measured: 0.76 x the variance)
    with th.no_grad():
        q = model.policy.heads(th.as_tensor(train.obs)).q[:, o]
    q_err = float(((q - th.as_tensor(train.returns)) ** 2).mean())
    assert q_err < 0.9 * float(np.var(train.returns)), (q_err, np.var(train.returns))
    with pytest.raises(ValueError, match="beta_target"):
        behaviour_clone(model, train, epochs=1, beta_target=1.0)


def test_noisy_demonstrations_keep_clean_labels():
    """With action noise the robot visits other states; labels stay the teacher's action."""
    env_fn = functools.partial(make_r2_env, str(policy_path("c1")), "af")
    teacher = ReflexTeacher()
    clean = collect_demonstrations(env_fn, teacher, MAZE_OBS_SCALE, 600, None, seed=1)
    noisy = collect_demonstrations(env_fn, teacher, MAZE_OBS_SCALE, 600, None, seed=1,
                                   action_noise=0.5)
    assert len(clean) == len(noisy) == 600 and clean.obs.shape == (600, 19)
    for demos in (clean, noisy):
        labels = np.array([teacher(o * MAZE_OBS_SCALE)[0] for o in demos.obs])
        np.testing.assert_allclose(demos.actions, labels, atol=1e-6)
    touched = np.abs(clean.actions).max(1) > 0
    assert touched.mean() > 0.05  # the maze's cans were touched, the reflex acted
    # the same seeded maze and C1, different executed p: the trajectories part
    assert np.abs(clean.obs - noisy.obs).max() > 0.1
    with pytest.raises(ValueError, match="action_noise"):
        collect_demonstrations(env_fn, teacher, MAZE_OBS_SCALE, 10, None, action_noise=-1.0)
