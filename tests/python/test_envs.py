"""The snake Gymnasium environments: API compliance, determinism, task rules, rendering."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")
gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import snake.envs  # noqa: E402  (registers the ids; snake.* is used)
from snake.envs.reward import RewardConfig, goal_reward, total_reward  # noqa: E402
from snake.sim import DomainRandomization, maze_layout, waypoints  # noqa: E402
from snake.sim.world import OBSTACLE_DIAMETER, MazeSpec  # noqa: E402

CASES = [
    ("snake/GoalTracking-v0", {}),
    ("snake/ContactMaze-v0", {"feedback_owner": "regulator", "feedback": "af"}),
    ("snake/ContactMaze-v0", {"feedback_owner": "regulator", "feedback": "mpf"}),
    ("snake/ContactMaze-v0", {"feedback_owner": "local", "feedback": "af"}),
    ("snake/ContactMaze-v0", {"feedback_owner": "none", "feedback": "none"}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_check_env(env_id, kwargs):
    env = gymnasium.make(env_id, **kwargs)
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


def _rollout(env_id, kwargs, seed, n=60):
    env = gymnasium.make(env_id, **kwargs)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n)]
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, *_ = env.step(a)
        out.append(obs)
        rewards.append(r)
    env.close()
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize(("env_id", "kwargs"), [CASES[0], CASES[3]])
def test_same_seed_same_trajectory(env_id, kwargs):
    runs = [_rollout(env_id, kwargs, seed=7) for _ in range(3)]
    for obs, rew in runs[1:]:
        np.testing.assert_array_equal(obs, runs[0][0])
        np.testing.assert_array_equal(rew, runs[0][1])
    other, _ = _rollout(env_id, kwargs, seed=8)
    assert not np.array_equal(other, runs[0][0])


def test_several_envs_coexist():
    a = gymnasium.make("snake/GoalTracking-v0", preset="paper", action_space="dict")
    b = gymnasium.make("snake/GoalTracking-v0", preset="paper", action_space="dict")
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    act = {"tonic": np.zeros(4, np.float32), "option": 2}
    for _ in range(20):
        oa, *_ = a.step(act)
        ob, *_ = b.step(act)
    np.testing.assert_array_equal(oa, ob)
    a.close()
    b.close()


def test_maze_observation_sees_contacts():
    # C1's FOC bound (alpha_scale 0.5): the registered default 4 saturates the bias at
    # |theta_g| > 0.125 rad, the CPG stops and the robot never reaches the maze
    env = gymnasium.make(
        "snake/ContactMaze-v0", preset="paper", action_space="dict",
        feedback_owner="local", randomization=None, options=(0.5,),
        alpha_scale=0.5,
    )
    env.reset(seed=0)
    base = env.unwrapped
    seen = 0.0
    for _ in range(600):
        # steer at the goal (the maze lies across the way), constant K_f
        a = float(np.clip(-2.0 * base.theta_g, -1.0, 1.0))
        act = {"tonic": np.full(4, a, np.float32), "option": 0,
               "termination": np.zeros(1, np.float32)}
        obs, *_ = env.step(act)
        seen = max(seen, float(np.abs(obs[14:19]).max()))
    env.close()
    assert obs.shape == (19,)
    assert seen > 0.1  # 12 s towards a goal behind the maze: the sensors must fire


def _stalled_failures(env, action, steps: int):
    failures = []
    for k in range(steps):
        *_, info = env.step(action)
        if info["failure"]:
            failures.append((k, info["failure"]))
    return failures, info


def test_stalled_robot_in_free_space_is_not_jammed():
    """A saturated bias stops the oscillation; with no can around, that is no jam."""
    env = gymnasium.make("snake/GoalTracking-v0", preset="paper", action_space="dict",
                         randomization=None, alpha_scale=4.0)
    env.reset(seed=1)
    failures, _ = _stalled_failures(env, {"tonic": np.ones(4, np.float32), "option": 2}, 120)
    env.close()
    assert all(reason != "jammed" for _, reason in failures)


def test_stalled_robot_touching_a_can_is_jammed():
    """A robot that barely moves with a can pressed on B3's left side: 'jammed' after 900 ms."""
    from snake.envs.open_loop import OpenLoopEnv
    from snake.sim.world import OBSTACLE_DIAMETER

    # B3's COM is 0.235 m behind the head; the can's surface 3 mm inside the 6 mm field
    can = np.array([[-0.235, 0.025 + 0.003 + OBSTACLE_DIAMETER / 2]])
    env = OpenLoopEnv(obstacles=can, jam_time=0.9)
    env.reset(seed=0)
    goal0 = env.goal.copy()
    # K_f 10: a 36 s period, so the robot moves ~3 mm in 0.9 s while it leans on the can
    failures, info = _stalled_failures(env, np.r_[np.zeros(4), 10.0, np.zeros(8)], 80)
    env.close()
    assert failures, "the robot never counted as jammed"
    k, reason = failures[0]
    assert reason == "jammed"
    assert 44 <= k <= 79  # the 45-step (900 ms) window must be full first
    assert np.array_equal(info["goal"], goal0)  # OpenLoopEnv keeps its goal


def test_reward_terms():
    cfg = RewardConfig(radii=(0.5, 0.2, 0.1), level=2, w_goal=2.0, w_att=3.0, k_att=0.5)
    # inside all three circles, heading error 60 deg: cos = 0.5
    assert goal_reward(np.pi / 3, 0.05, cfg) == pytest.approx(0.5 * (2 + 5 + 10))
    assert goal_reward(0.0, 0.15, cfg) == 0.0  # not yet inside the task's circle
    r, r_goal, r_att = total_reward(
        0.0, 1.0, np.array([0.1, 0.0]), np.array([0.0, 0.0]), np.array([1.0, 0.0]), cfg
    )
    assert r_att == pytest.approx(0.1 * 0.5 * 1.0)  # v . (-k (p - g))
    assert r == pytest.approx(3.0 * r_att) and r_goal == 0.0


def test_maze_geometry():
    rng = np.random.default_rng(0)
    start, goal = np.zeros(2), np.array([1.5, 0.0])
    spec = MazeSpec()
    c = maze_layout(rng, start, goal, spec)
    assert 28 <= len(c) <= 30
    xs = np.unique(np.round(c[:, 0], 1))
    assert len(xs) >= 5
    # 5 columns along the axis, centred: the first is >= 0.2 m ahead of the start
    # (U(120,180) mm gaps + 100 mm cans: span 0.88-1.12 m, first column 0.19-0.31 m)
    assert (spec.cols, spec.rows) == (5, 6)
    assert c[:, 0].min() > 0.19 - 0.01 - OBSTACLE_DIAMETER / 2
    # neighbour clearances: U(120, 180) mm plus noise of at most 2 x 10 mm
    grid = maze_layout(
        np.random.default_rng(0), start, goal, MazeSpec(goal_clearance=-1.0)
    ).reshape(spec.cols, spec.rows, 2)
    gaps_x = np.linalg.norm(np.diff(grid, axis=0), axis=2) - OBSTACLE_DIAMETER
    gaps_y = np.linalg.norm(np.diff(grid, axis=1), axis=2) - OBSTACLE_DIAMETER
    for g in (gaps_x, gaps_y):
        assert g.min() > 0.120 - 0.02 - 1e-9 and g.max() < 0.180 + 0.02 + 1e-3


def test_domain_randomization_ranges():
    dr = DomainRandomization()
    rng = np.random.default_rng(5)
    samples = [dr.sample(rng) for _ in range(200)]
    ground = np.array([s.friction.ground_mu for s in samples])
    assert ground.min() >= 0.1 and ground.max() <= 1.5 and np.ptp(ground) > 1.0
    assert all(0.05 <= s.friction.wheel_mu <= 0.10 for s in samples)
    assert all(0.075 <= s.robot.head_mass <= 0.125 for s in samples)
    assert all(5.0 <= s.pneumatics.max_pressure <= 12.0 for s in samples)
    assert all(abs(s.gravity_angle) <= 0.001 for s in samples)
    again = [dr.sample(np.random.default_rng(5)) for _ in range(1)]
    assert again[0] == samples[0]


def test_waypoints():
    sq = waypoints("square", size=1.0)
    assert sq.shape == (5, 2) and np.allclose(sq[0], sq[-1])
    assert np.allclose(np.linalg.norm(np.diff(sq, axis=0), axis=1), 1.0)
    tri = waypoints("triangle", size=0.8)
    assert np.allclose(np.linalg.norm(np.diff(tri, axis=0), axis=1), 0.8)
    with pytest.raises(ValueError):
        waypoints("circle")


def test_rgb_render_and_gif(tmp_path):
    from snake.envs.rendering import save_animation

    env = gymnasium.make("snake/ContactMaze-v0", preset="paper", action_space="dict",
                         render_mode="rgb_array", render_size=(96, 72))
    env.reset(seed=2)
    frames = [env.render()]
    for _ in range(3):
        env.step(env.action_space.sample())
        frames.append(env.render())
    env.close()
    assert frames[0].shape == (72, 96, 3) and frames[0].dtype == np.uint8
    assert frames[0].std() > 5  # not a blank image: ground, cans and robot differ in colour
    path = save_animation(frames, tmp_path / "maze.gif", fps=10)
    assert path.stat().st_size > 500
    # MP4 through imageio's bundled ffmpeg: every frame is in the file, at the asked rate.
    # (ffmpeg's own frame count; imageio's reader leaves its pipes to the GC, which
    # pytest's strict warnings would report as unclosed files.)
    import imageio_ffmpeg

    mp4 = save_animation(frames, tmp_path / "maze.mp4", fps=10)
    n_frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert n_frames == len(frames)
    assert seconds == pytest.approx(len(frames) / 10.0, abs=0.11)  # container rounding


def test_feedback_gain_scales_what_the_cpg_receives():
    """The CPG gets feedback_gain * p: replay the env's own p through a fresh network."""
    gain = 0.3
    env = gymnasium.make("snake/ContactMaze-v0", preset="paper", action_space="dict",
                         feedback_owner="local", randomization=None,
                         options=(0.35,), feedback_gain=gain, alpha_scale=0.5)
    env.reset(seed=2)
    base = env.unwrapped
    net = snake.MatsuokaNetwork(n_links=4, params=snake.MatsuokaParams(c=base.config.c),
                                feedback="af", coupling=np.asarray(base.cpg.coupling))
    fired = 0
    for _ in range(600):
        a = float(np.float32(np.clip(-2.0 * base.theta_g, -1.0, 1.0)))
        act = {"tonic": np.full(4, a, np.float32), "option": 0,
               "termination": np.zeros(1, np.float32)}
        *_, info = env.step(act)
        p_e, p_f = info["feedback_p_e"], info["feedback_p_f"]  # reflex output, before the gain
        fired += bool(np.any(p_e + p_f > 0))
        u_e = 2.0 / (1.0 + np.exp(-0.5 * a))
        z = net.step(0.02, np.full(4, u_e), np.full(4, 2.0 - u_e), gain * p_e, gain * p_f, 0.35)
        np.testing.assert_allclose(info["cpg_output"], z, atol=1e-12)
        assert "action_used" not in info  # every action of a tonic owner acts
    env.close()
    assert fired > 10  # the reflex acted, so the gain was exercised


def test_feedback_gain_is_validated():
    with pytest.raises(ValueError, match="feedback_gain"):
        gymnasium.make("snake/ContactMaze-v0", feedback_gain=-1.0)


@pytest.mark.parametrize(("trigger", "mapping"), [("global", "paper"), ("link", "paper"),
                                                  ("link", "independent")])
def test_regulator_trigger_decides_which_links_get_r2(trigger, mapping):
    """R2's p is its decoded action on all links at any contact (global) or on the links
    whose own sensors touch (link), and info["action_used"] says which (both sides of a link
    with the independent mapping); checked against the readings of every step."""
    from snake.training.train_tasks import C1_ENV_OVERRIDES, c1_teacher

    # the learned controllers' settings and C1's teacher (the steering law along the CPG's
    # steering pattern), which walks into the cans
    env = gymnasium.make("snake/ContactMaze-v0", feedback_owner="regulator",
                         tonic_policy=c1_teacher(),
                         **{**C1_ENV_OVERRIDES, "regulator_trigger": trigger,
                            "regulator_action": mapping})
    env.reset(seed=2)
    base = env.unwrapped
    action = np.array([0.5, -0.5, 0.25, -1.0] * (2 if mapping == "independent" else 1),
                      np.float32)[::-1 if mapping == "independent" else 1].copy()
    d_e, d_f = snake.decode_regulator_action(base.config.regulator_scale * action, mapping)
    eps = base.config.contact_eps
    touched = partial = 0
    # 300 steps (6 s): measured 120 / 97 / 109 steps with R2's p on (global-paper,
    # link-paper, link-independent), 0 / 97 / 106 of them on some links only
    for _ in range(300):
        # R2 acts on the readings it observed (the previous step's)
        sigma_left, sigma_right = base.sigma_left.copy(), base.sigma_right.copy()
        *_, info = env.step(action)
        if trigger == "global":  # the paper: the norm of all 12 readings
            fired = np.full(4, snake.contact_triggered(np.r_[sigma_left, sigma_right], eps))
        else:
            fired = snake.link_contact_triggered(sigma_left, sigma_right, eps)
        np.testing.assert_allclose(info["feedback_p_e"], np.where(fired, d_e, 0.0))
        np.testing.assert_allclose(info["feedback_p_f"], np.where(fired, d_f, 0.0))
        # what PPOC may mask: every action of a triggered link
        np.testing.assert_array_equal(info["action_used"],
                                      np.tile(fired, action.size // 4))
        touched += bool(fired.any())
        partial += bool(fired.any() and not fired.all())
    env.close()
    assert touched > 50  # R2's p was on for a part of the run, off for the rest
    assert touched < 300
    if trigger == "link":
        assert partial > 10  # contacts on some links only: the per-link rule was exercised


def test_regulator_trigger_is_validated():
    with pytest.raises(ValueError, match="regulator_trigger"):
        gymnasium.make("snake/ContactMaze-v0", regulator_trigger="body")


def test_free_goal_tracking_never_jams():
    """False-jam rate of obstacle-free goal tracking (issue: <= 1 % of trials): 0 of 10.

    A steering P-controller (C1's teacher law) from rest, 8 s per trial, no jam grace:
    without obstacles nothing can jam the robot, however slowly it starts.
    """
    from snake.envs.tonic import HeadingTonicPolicy

    steer = HeadingTonicPolicy(gain=2.0, option=1)
    env = gymnasium.make("snake/GoalTracking-v0", preset="paper", action_space="dict",
                         randomization=None, jam_grace=0.0,
                         options=(0.35, 0.5), alpha_scale=0.5)
    jams = 0
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        for _ in range(400):
            tonic, option, _ = steer(obs)
            obs, _, term, trunc, info = env.step({"tonic": tonic.astype(np.float32),
                                                  "option": option})
            jams += info["failure"] == "jammed"
            if term or trunc:
                break
    env.close()
    assert jams == 0
