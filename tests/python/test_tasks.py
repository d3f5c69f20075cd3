"""Escape and waypoint tasks, the simulator's kinematics kernel and the shared observation math."""

from __future__ import annotations

import collections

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
    # the right side is closed: the outer row leaves edge gaps of at most wall_gap, less
    # than the 40 mm links, and its ends meet the pocket's end cans within it
    outer = cans[8:]
    row_gaps = np.linalg.norm(np.diff(outer, axis=0), axis=1) - OBSTACLE_DIAMETER
    assert ((0.0 <= row_gaps) & (row_gaps <= spec.wall_gap + 1e-9)).all()
    link = u.config.physics.robot.link_width
    assert spec.wall_gap < link
    ends = np.linalg.norm(outer[[0, -1]] - cans[[7, 6]], axis=1) - OBSTACLE_DIAMETER
    assert (ends <= spec.wall_gap + 0.0022).all()  # the end cans' noise <= 2.1 mm
    # so the shortest way of a link-wide disc from the head to the goal goes out on the left
    # and round the front wall: measured 1.47-1.68 m on a 4-neighbour grid for seeds 0-7,
    # against 0.58-0.64 m through the right side of the pocket without the outer row (the
    # grid's detour factor is at most sqrt(2) on a straight 0.46 m)
    straight = np.linalg.norm(u.goal - st.pos[0])
    assert 2.5 * straight < _shortest_way(cans, st.pos[0], u.goal, link / 2) < 2.0
    assert _shortest_way(cans[:8], st.pos[0], u.goal, link / 2) < 1.5 * straight
    env.close()


def _shortest_way(cans, start, goal, radius, cell=0.005):
    """Length [m] of the shortest 4-neighbour grid path of a disc of ``radius`` from
    ``start`` to ``goal`` between the cans (inf if there is none)."""
    lo = np.minimum(cans.min(axis=0), goal) - 0.5
    hi = np.maximum(cans.max(axis=0), goal) + 0.5
    xs, ys = np.arange(lo[0], hi[0], cell), np.arange(lo[1], hi[1], cell)
    pts = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)
    free = (np.linalg.norm(pts[:, :, None] - cans[None, None], axis=-1)
            > OBSTACLE_DIAMETER / 2 + radius).all(axis=-1)
    steps = np.full(free.shape, -1)
    first = tuple(np.round((np.asarray(start) - lo) / cell).astype(int))
    steps[first] = 0
    queue = collections.deque([first])
    while queue:
        i, j = queue.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if (0 <= a < free.shape[0] and 0 <= b < free.shape[1] and free[a, b]
                    and steps[a, b] < 0):
                steps[a, b] = steps[i, j] + 1
                queue.append((a, b))
    n = steps[tuple(np.round((np.asarray(goal) - lo) / cell).astype(int))]
    return n * cell if n >= 0 else np.inf


@pytest.mark.parametrize("task", ["escape", "maze", "square", "triangle"])
def test_every_task_starts_at_rest(task):
    """50 seeds per task: at t = 0 nothing moves and no sensor reads more than 1 N.

    In the escape pocket the four touching sensors (B2, B4 right; B3, B5 left) read the
    placement force drawn from ``EscapeSpec.touch_force`` exactly (the pose is the settled
    one, unchanged), so they count as touching (gate 0.03 N) without a push at the start.
    """
    from snake.envs.contact_maze import ContactMazeEnv
    from snake.tactile.contact_signals import CONTACT_ON_FORCE

    env = ContactMazeEnv(task=task, feedback_owner="local")
    lo, hi = EscapeSpec().touch_force
    largest = 0.0
    for seed in range(50):
        _, info = env.reset(seed=seed)
        forces = info["sensor_forces"]
        assert forces.shape == (12,)
        np.testing.assert_array_equal(forces, env.sim.tactile.readings.reshape(-1))
        assert np.abs(env.sim.robot.state.vel).max() == 0.0
        largest = max(largest, float(forces.max()))
        if task == "escape":
            touching = forces[[8, 10, 3, 5]]  # right B2, right B4, left B3, left B5
            assert (touching >= lo - 1e-9).all() and (touching <= hi + 1e-9).all()
            assert lo > CONTACT_ON_FORCE
    env.close()
    assert largest <= 1.0


def test_escape_gaps_as_built():
    """The pocket's clearances as docs/sim.md states them, over 200 seeds.

    Front wall (the can beside the head and two ahead): U(85, 150) mm, each can moved by
    at most 1.5 mm per coordinate (4.3 mm on a distance). Every pocket can's nearest
    neighbour: 15-90 mm (touching cans sit against the body on alternating sides, and the
    outer row closes the right side); the outer row's gaps: at most 30 mm.
    """
    from snake.envs.contact_maze import ContactMazeEnv
    from snake.sim.world import ESCAPE_POCKET_CANS

    env = ContactMazeEnv(task="escape", feedback_owner="local")
    front, nearest, outer = [], [], []
    for seed in range(200):
        env.reset(seed=seed)
        c = env.sim.obstacles.centers
        d = np.linalg.norm(c[:, None] - c[None], axis=2) - OBSTACLE_DIAMETER
        np.fill_diagonal(d, np.inf)
        front += list(np.linalg.norm(np.diff(c[4:7], axis=0), axis=1) - OBSTACLE_DIAMETER)
        nearest += list(d[:ESCAPE_POCKET_CANS].min(axis=1))
        outer += list(np.linalg.norm(np.diff(c[ESCAPE_POCKET_CANS:], axis=0), axis=1)
                      - OBSTACLE_DIAMETER)
    env.close()
    assert 0.085 - 0.0043 <= min(front) and max(front) <= 0.150 + 0.0043
    assert 0.015 <= min(nearest) and max(nearest) <= 0.090
    assert max(outer) <= 0.030 + 1e-9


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


def _steered_escape(seed: int, toward_exit: bool, seconds: float):
    """AF-local steered by a P-law on the bearing of the goal, or of a point 0.4 m beyond
    the pocket's exit; the time the head left the pocket (None: it did not)."""
    env = gymnasium.make("snake/Escape-v0", preset="paper", action_space="dict",
                         feedback_owner="local", randomization=None,
                         alpha_scale=0.5, options=(0.5,), feedback_gain=0.1)
    env.reset(seed=seed)
    u = env.unwrapped
    out = u.escape_exit - u.head
    target = u.escape_exit + 0.4 * out / np.linalg.norm(out) if toward_exit else u.goal
    try:
        for _ in range(round(seconds / u.config.sim.control_dt)):
            d = target - u.head
            bearing = np.angle(np.exp(1j * (np.arctan2(d[1], d[0]) - u.heading)))
            a = float(np.clip(-2.0 * bearing, -1.0, 1.0))
            _, _, term, _, info = env.step({"tonic": np.full(4, a, np.float32), "option": 0,
                                            "termination": np.zeros(1, np.float32)})
            if not info["in_pocket"]:
                return info["time"]
            assert not term
        return None
    finally:
        env.close()


def test_escape_pocket_exit_is_detected():
    """Steered out through the exit, the head leaves the pocket (measured 7.9-10.7 s, seeds
    0-2) and ``info["in_pocket"]`` turns False; steered straight at the goal, the robot
    presses on the closed right side and stays in (seeds 0-2: all 30 s)."""
    exit_time = _steered_escape(0, toward_exit=True, seconds=15.0)
    assert exit_time is not None and 4.0 < exit_time < 15.0
    assert _steered_escape(0, toward_exit=False, seconds=15.0) is None
