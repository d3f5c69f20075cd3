"""Escape and waypoint tasks, the simulator's kinematics kernel and the shared observation math."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")
gymnasium = pytest.importorskip("gymnasium")

import snake.envs  # noqa: E402,F401  (registers the ids)
from snake.observation import link_curvatures  # noqa: E402
from snake.sim import PhysicsParams, SnakeSimulator  # noqa: E402
from snake.sim.world import OBSTACLE_DIAMETER, EscapeSpec  # noqa: E402

LOCAL = {"tonic": np.zeros(4, np.float32), "option": 2, "termination": np.zeros(1, np.float32)}


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_escape_geometry(seed):
    env = gymnasium.make("snake/Escape-v0", preset="paper", action_space="dict",
                         feedback_owner="local")
    env.reset(seed=seed)
    u = env.unwrapped
    spec = EscapeSpec()
    st = u.sim.robot.state
    cans = u.sim.obstacles.centers
    r = OBSTACLE_DIAMETER / 2
    half = u.config.physics.robot.body_width / 2
    # the front wall: the can beside the head and two ahead of it, clearances U(85, 150) mm;
    # each can moved by at most 1.5 mm per coordinate (2 x 1.5 sqrt(2) mm on a distance)
    front = cans[4:7]
    gaps = np.linalg.norm(np.diff(front, axis=0), axis=1) - OBSTACLE_DIAMETER
    assert ((spec.gap[0] - 0.0043 < gaps) & (gaps < spec.gap[1] + 0.0043)).all()
    # goal 540 mm from the exit; exit on the head's left, goal on its right
    assert np.linalg.norm(u.goal - u.escape_exit) == pytest.approx(0.540, abs=1e-9)
    left = np.array([-st.fwd[0, 1], st.fwd[0, 0]])
    assert np.dot(u.escape_exit - st.pos[0], left) > 0 > np.dot(u.goal - st.pos[0], left)
    # the paper's "4 rigid bodies in contact", from both sides: B2 and B4 on the right,
    # B3 and B5 on the left read at rest
    left_r, right_r = u.sim.tactile.left, u.sim.tactile.right
    assert (right_r[[2, 4]] > 0).all() and (left_r[[3, 5]] > 0).all()
    # where the body must pass (every can but the 4 touching ones), the clearance to every
    # body side is at least the tactile field's radius, so a sensor can release
    dist = np.linalg.norm(cans[4:, None] - st.pos[None], axis=2) - r - half
    assert dist.min() >= u.config.tactile.radius - 0.0025  # noise <= 1.5 mm x sqrt(2)
    # no can starts inside a body
    d = np.linalg.norm(cans[:, None] - st.pos[None], axis=2)
    assert d.min() > r + half - 1e-3
    # the head starts inside the pocket
    assert u._compute_info()["in_pocket"]
    env.close()


def test_escape_episode_stays_in_pocket_without_exit():
    """1 s of AF-local: the robot moves but the cans hold it (readings stay > 0)."""
    env = gymnasium.make("snake/Escape-v0", preset="paper", action_space="dict",
                         feedback_owner="local", randomization=None)
    env.reset(seed=0)
    seen = 0.0
    for _ in range(50):
        _, _, term, _, info = env.step(LOCAL)
        seen = max(seen, float(np.abs(info["contact"]).max()))
        assert not term
    env.close()
    assert seen > 0.5  # sigma of 4 /N x 0.5 N is 0.76: firm contacts throughout


@pytest.mark.parametrize("shape", ["square", "triangle"])
def test_waypoints_advance_on_success(shape):
    """The goal moves to the next corner when the head is within the accepting radius."""
    env = gymnasium.make(
        f"snake/{shape.capitalize()}Waypoints-v0", preset="paper", action_space="dict",
        feedback_owner="local", waypoint_size=0.8
    )
    env.reset(seed=4)
    u = env.unwrapped
    corners = u.waypoints
    assert np.linalg.norm(u.head - corners[0]) < 1e-6
    np.testing.assert_allclose(u.goal, corners[1])
    assert u.rho_g == pytest.approx(0.8, abs=1e-6)  # one side of the figure
    # teleport the goal bookkeeping: put the current goal onto the head -> success
    for k in range(2, len(corners)):
        u.goal = u.head.copy()
        _, _, term, _, info = env.step(LOCAL)
        assert info["success"] and info["waypoint_index"] == k
        np.testing.assert_allclose(u.goal, corners[k])
        assert not term
    u.goal = u.head.copy()
    *_, term, _, info = env.step(LOCAL)
    assert term and info["n_success"] == len(corners) - 1
    env.close()


def test_kernel_kinematics_match_pybullet():
    """The kernel's forward kinematics equal PyBullet's link states in a bent, moving pose."""
    sim = SnakeSimulator()
    sim.reset(
        PhysicsParams(), np.zeros((0, 2)), (0.2, -0.1), 0.7,
        joint_angles=np.linspace(-0.15, 0.2, 16),
    )
    for _ in range(20):
        sim.step(np.array([0.6, -0.4, 0.5, -0.6]))
    kin = (sim.robot.state.pos.copy(), sim.robot.state.vel.copy(), sim.robot.state.fwd.copy())
    truth = sim.robot.read_state()
    assert np.abs(kin[1]).max() > 0.01  # it does move
    np.testing.assert_allclose(kin[0], truth.pos, atol=1e-9)
    np.testing.assert_allclose(kin[1], truth.vel, atol=1e-9)
    np.testing.assert_allclose(kin[2], truth.fwd, atol=1e-9)
    # the env's curvature (sum of sub-joint angles) is the tracker's (body headings)
    headings = np.arctan2(truth.fwd[:, 1], truth.fwd[:, 0])
    np.testing.assert_allclose(sim.robot.curvatures(), link_curvatures(headings), atol=1e-9)
    sim.close()


def test_generalized_forces_equal_external_force():
    """A kernel force at B3's COM moves the chain as PyBullet's applyExternalForce does."""
    runs = []
    for mode in ("kernel", "pybullet"):
        sim = SnakeSimulator()
        sim.reset(PhysicsParams(), np.zeros((0, 2)), (0.0, 0.0), 0.3, joint_angles=np.full(16, 0.1))
        push = np.zeros((5, 2))
        push[2] = [0.4, -0.7]
        if mode == "kernel":
            sim.step(np.zeros(4), push)
        else:
            # same wheels/stiffness from the kernel, the push through PyBullet's own API
            pb, r = sim.client, sim.robot
            k = sim.kernel
            k.set_moment_schedule(np.zeros((8, 4)))
            k.set_external(None)
            for s in range(8):
                r.set_all_torques(forces=k.torques(r.get_all_joint_states(), s))
                pos = k.body_pos[2]
                pb.applyExternalForce(
                    r.body_id,
                    r.body_links[2],
                    [0.4, -0.7, 0.0],
                    [pos[0], pos[1], 0.02],
                    pb.WORLD_FRAME,
                )
                pb.stepSimulation()
            sim._sync()
        runs.append(sim.robot.read_state().vel.copy())
        sim.close()
    # measured agreement 3e-4 relative (Bullet adds a link force inside its spatial
    # recursion, the kernel as J^T F; the state-dependent wheel friction carries the
    # round-off along); a wrong lever arm or sign would differ by O(1)
    np.testing.assert_allclose(runs[0], runs[1], rtol=2e-3, atol=1e-6)
    assert np.abs(runs[0]).max() > 1e-3


def test_escape_pocket_exit_is_detected():
    """AF-local with a steering P-law leaves the pocket on its left (measured: 4.6-4.8 s,
    seeds 0-2); ``info["in_pocket"]`` turns False then and stays a fact of the trial."""
    env = gymnasium.make("snake/Escape-v0", preset="paper", action_space="dict",
                         feedback_owner="local", randomization=None,
                         alpha_scale=0.5, options=(0.5,), feedback_gain=0.1)
    env.reset(seed=0)
    u = env.unwrapped
    exit_time = None
    for _ in range(500):  # 10 s
        a = float(np.clip(-2.0 * u.theta_g, -1.0, 1.0))
        _, _, term, _, info = env.step({"tonic": np.full(4, a, np.float32), "option": 0,
                                        "termination": np.zeros(1, np.float32)})
        if not info["in_pocket"]:
            exit_time = info["time"]
            break
        assert not term
    env.close()
    assert exit_time is not None and 2.0 < exit_time < 10.0
