"""Training episodes that meet obstacles, the task reward, failure rules in seconds (issue 40)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

pytest.importorskip("pybullet")

import snake
from snake.control.controllers import load_controller
from snake.control.settings import ControllerSettings
from snake.envs.base import EnvConfig
from snake.envs.contact_maze import ContactMazeEnv
from snake.envs.curriculum import OBSTACLE_CURRICULUM
from snake.envs.goal_tracking import GoalTrackingEnv
from snake.sim.world import MazeSpec, maze_layout
from snake.training.configs import load_recipe
from snake.training.goal_stats import return_success_correlation
from snake.training.train_tasks import MazeLevel, make_maze_agent_env


def _backward_failure_time(control_dt: float) -> float:
    """Walk straight away from a goal 3 m behind the head; time of the backward failure."""
    st = dataclasses.replace(ControllerSettings(), control_dt=control_dt)
    env = GoalTrackingEnv(**{**st.env_overrides(), "randomization": None})
    try:
        env.reset(seed=0)
        env.goal = env.head - 3.0 * np.array([np.cos(env.heading), np.sin(env.heading)])
        env._update_kinematics(first=True)
        env._start_goal()
        action = {"tonic": np.zeros(4, np.float32), "option": 0}  # K_f 0.5
        for _ in range(3000):
            _, _, _, _, info = env.step(action)
            if info["failure"] is not None:
                assert info["failure"] == "backward"
                return float(info["time"])
    finally:
        env.close()
    raise AssertionError("no backward failure")


def test_backward_rule_is_a_time_whatever_the_control_rate():
    t30 = _backward_failure_time(1 / 30)
    t50 = _backward_failure_time(0.02)
    # 7.2 s of moving away after the start from rest (v_g changes sign while the gait
    # starts, ~1.8 s here); 360 steps at 30 Hz were 12 s
    assert 7.2 <= t30 < 10.0 and 7.2 <= t50 < 10.0
    assert t30 == pytest.approx(t50, abs=0.1)  # a few control steps of either rate


def test_old_backward_steps_records_convert_to_seconds():
    cfg = EnvConfig(backward_steps=360)  # an old record at the default 20 ms step
    assert cfg.backward_steps is None
    assert cfg.backward_time == pytest.approx(360 * cfg.sim.control_dt)
    assert EnvConfig().backward_time == 7.2 and EnvConfig().jam_time == 0.9
    with pytest.raises(ValueError, match="not both"):
        EnvConfig(backward_steps=100, backward_time=3.0)


def _c1_task_env(**kwargs):
    ctrl = load_controller("c1")
    reward = dataclasses.replace(ContactMazeEnv.default_config().reward, kind="task",
                                 gamma=0.99)
    return ctrl, ctrl.make_env("maze", reward=reward, **kwargs)


def test_task_reward_is_terminal_plus_potential_shaping():
    ctrl, env = _c1_task_env(one_goal=True, goal_timeout=30.0)
    outcomes = set()
    try:
        for seed in range(4):
            obs, info = env.reset(seed=seed)
            ctrl.reset(seed)
            rho_0 = info["distance"]
            shaped, total, discount, phis = 0.0, 0.0, 1.0, []
            while True:
                obs, r, term, trunc, info = env.step(ctrl.act(obs, info))
                total += r
                shaped += discount * info["r_att"]
                discount *= 0.99
                phis.append((rho_0 - info["distance"]) / rho_0)
                if term or trunc:
                    break
            assert term, "a one-goal episode ends with its goal"
            assert info["success"] or info["failure"] is not None
            outcomes.add(bool(info["success"]))
            # Phi = 0 at the goal's start and end: the discounted shaping sums to 0 (Ng 1999)
            assert shaped == pytest.approx(0.0, abs=1e-9)
            assert info["r_goal"] == (1.0 if info["success"] else -1.0)
            # undiscounted, the shaping telescopes to -(1 - gamma) sum_{t=1}^{T-1} Phi_t
            assert total - info["r_goal"] == pytest.approx(-0.01 * sum(phis[:-1]), abs=1e-9)
    finally:
        env.close()
    assert outcomes == {True, False}  # seeds 0-3: C1 reaches some goals and jams on one


def test_one_goal_episodes_draw_a_fresh_obstacle_field_per_goal():
    env = ContactMazeEnv(feedback_owner="local", one_goal=True, randomization=None)
    try:
        env.reset(seed=3)
        first = env.sim.obstacles.centers.copy()
        env.reset()
        second = env.sim.obstacles.centers.copy()
    finally:
        env.close()
    assert first.shape != second.shape or not np.allclose(first, second)


def test_pocket_share_builds_escape_pockets_and_zero_keeps_the_mazes():
    env = ContactMazeEnv(feedback_owner="local", randomization=None)
    pocket = ContactMazeEnv(feedback_owner="local", randomization=None, pocket_share=1.0)
    try:
        env.reset(seed=11)
        goal_rng = np.random.default_rng(11)
        heading = goal_rng.uniform(-np.pi, np.pi)
        goal = env._goal_from(goal_rng, np.zeros(2), heading)
        expected = maze_layout(goal_rng, np.zeros(2), goal, env.maze)
        assert np.allclose(env.sim.obstacles.centers, expected)
        pocket.reset(seed=11)
        # the escape pocket: the robot starts bent and touching, the exit-side goal
        assert pocket.sim.touching()
        assert not np.allclose(pocket.escape_exit, 0.0)
        assert np.linalg.norm(pocket.goal - pocket.escape_exit) == pytest.approx(
            pocket.escape.goal_from_exit, rel=1e-6)
    finally:
        env.close()
        pocket.close()


def test_maze_level_sets_the_obstacle_curriculum():
    env = MazeLevel(make_maze_agent_env("none", "none"))
    try:
        env.set_level(len(OBSTACLE_CURRICULUM) - 1)
        base = env.unwrapped
        assert base.maze.gap == OBSTACLE_CURRICULUM[-1].gap == (0.085, 0.150)
        assert base.pocket_share == OBSTACLE_CURRICULUM[-1].pocket_share > 0
        assert env.get_level() == len(OBSTACLE_CURRICULUM) - 1
        env.set_level(0)
        assert base.maze.gap == MazeSpec().gap and base.pocket_share == 0.0
    finally:
        env.close()


def test_feedback_rules_mirror_and_hold_the_reflex():
    env = ContactMazeEnv(feedback_owner="local", feedback_rule="mirrored", randomization=None)
    hold = ContactMazeEnv(feedback_owner="local", feedback_rule="hold", randomization=None)
    try:
        env.reset(seed=0)
        hold.reset(seed=0)
        touch = np.array([0.0, 0.6, 0.0, 0.0, 0.0])  # B2 pressed on its left
        env.contact = touch
        reflex = [np.asarray(p) for p in snake.local_reflex(touch)]
        p_e, p_f = env._local_feedback()
        assert np.allclose(p_e, reflex[1]) and np.allclose(p_f, reflex[0])
        assert np.any(reflex[0] + reflex[1] > 0)
        hold.contact = touch
        first = [p.copy() for p in hold._local_feedback()]
        hold.contact = 0.3 * touch  # the touch goes on, weaker: the held p stays
        again = hold._local_feedback()
        assert np.allclose(again[0], first[0]) and np.allclose(again[1], first[1])
        hold.contact = np.zeros(5)  # the touch ends: p = 0
        assert not np.any(np.concatenate(hold._local_feedback()))
    finally:
        env.close()
        hold.close()
    with pytest.raises(ValueError, match="feedback_rule"):
        ContactMazeEnv(feedback_owner="local", feedback_rule="bend")


def test_recipes_of_the_maze_read_episode_reward_and_eval_keys():
    r2 = load_recipe("r2")
    assert r2["episode"] == "goal" and r2["reward"] == "task"
    assert r2["ppoc"]["gamma"] == pytest.approx(0.997)
    paper = load_recipe("r2", sets=["reward=paper", "episode=paper", "eval_every=4096"])
    assert paper["reward"] == "paper" and paper["episode"] == "paper"
    assert paper["eval_every"] == 4096
    with pytest.raises(ValueError, match="reward"):
        load_recipe("c1+", sets=["reward=speed"])
    with pytest.raises(ValueError, match="max_obstacle_level"):
        load_recipe("r2", sets=[f"max_obstacle_level={len(OBSTACLE_CURRICULUM)}"])


def test_return_success_correlation():
    assert return_success_correlation([1, 1, -1, -1], [1, 1, 0, 0]) == pytest.approx(1.0)
    assert return_success_correlation([2.0, 0.5, 1.0, 0.1], [0, 1, 1, 0]) == pytest.approx(
        np.corrcoef([2.0, 0.5, 1.0, 0.1], [0, 1, 1, 0])[0, 1])
    assert np.isnan(return_success_correlation([1, 2], [1, 1]))


def test_c1plus_warm_start_uses_the_recorded_log_std(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from snake.control.registry import policy_path
    from snake.training.train_tasks import RECIPES, _WarmStartFromC1

    kwargs = RECIPES["c1+"]["ppoc"]
    assert kwargs["policy_kwargs"]["log_std_init"] == -0.5
    venv = DummyVecEnv([lambda: make_maze_agent_env("none", "none")])
    try:
        model = _WarmStartFromC1(str(policy_path("c1")), kwargs)(venv, seed=0)
    finally:
        venv.close()
    # C1's own log std is -1.5; the run records and must use the recipe's -0.5
    assert np.allclose(model.policy.log_std.detach().numpy(), -0.5)
    assert json.loads(json.dumps(kwargs))["policy_kwargs"]["log_std_init"] == -0.5
