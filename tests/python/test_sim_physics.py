"""Physical behaviour of the PyBullet snake model, with measured numbers."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")

import snake
from snake.sim import PhysicsParams, RobotParams, SnakeSimulator

DT = 0.02
A_PSI = snake.MatsuokaParams().a_psi


def _sim(obstacles=None) -> SnakeSimulator:
    sim = SnakeSimulator()
    sim.reset(PhysicsParams(), np.zeros((0, 2)) if obstacles is None else obstacles, (0, 0), 0.0)
    return sim


def _network(coupling: str = "head_leading") -> snake.MatsuokaNetwork:
    w = np.asarray(snake.default_coupling(4))
    if coupling == "head_leading":
        w = np.ascontiguousarray(w.T)
    return snake.MatsuokaNetwork(
        n_links=4, params=snake.MatsuokaParams(c=0.5), feedback="af", coupling=w
    )


def _heading(sim) -> float:
    v = sim.robot.state.pos[0] - sim.robot.com()[0]
    return float(np.arctan2(v[1], v[0]))


@pytest.mark.parametrize(
    ("direction", "label"), [((1, 0), "forward"), ((-1, 0), "backward"), ((0, 1), "sideways")]
)
def test_wheels_push(direction, label):
    """0.3 N on each body for 0.5 s: rolling forward, blocked backward and sideways."""
    sim = _sim()
    x0 = sim.robot.com()[0].copy()
    push = np.tile(0.3 * np.asarray(direction, float), (5, 1))
    for _ in range(25):
        sim.step(np.zeros(4), push)
    d = sim.robot.com()[0] - x0
    pr = sim.physics
    m = pr.robot.total_mass
    weight = pr.robot.support_masses.sum() * pr.gravity
    if label == "forward":
        # constant acceleration (F - mu_w N) / M; 5 % covers the 0.14 % slider mass
        # and the zero-order hold of the friction over one physics step
        expected = 0.5 * (1.5 - pr.friction.wheel_mu * weight) / m * 0.5**2
        assert d[0] == pytest.approx(expected, rel=0.05)
        assert abs(d[1]) < 1e-6
    else:
        # 1.5 N < mu_g N = 5.4 N: only the stick regularisation's creep (measured 3.3 mm)
        assert np.hypot(*d) < 0.01
        assert np.dot(d, direction) > -1e-9  # it never moves against the push


def _open_loop(coupling: str, alpha, seconds: float, kf: float = 1.0):
    sim = _sim()
    net = _network(coupling)
    u_e = np.broadcast_to(2.0 / (1.0 + np.exp(-np.asarray(alpha, float))), (4,))
    u_f = 2.0 - u_e
    zero = np.zeros(4)
    x0 = sim.robot.com()[0].copy()
    headings = []
    for _ in range(round(seconds / DT)):
        z = net.step(DT, u_e, u_f, zero, zero, kf)
        sim.step(A_PSI * z)
        headings.append(_heading(sim))
    return sim, sim.robot.com()[0] - x0, np.unwrap(headings)


def test_open_loop_cpg_moves_forward():
    """Constant tonic input u_e = u_f = 1 (u_max = 2, alpha = 0), c = 0.5, K_f = 0.5.

    Measured: 2.78 m in 20 s from rest (0.139 m/s = 0.26 body lengths/s averaged over the
    start-up; 0.155 m/s settled, docs/sim.md), heading 5 deg off the start.
    """
    sim, d, _ = _open_loop("head_leading", 0.0, 20.0, kf=0.5)
    speed = d[0] / 20.0
    body_lengths = speed / sim.physics.robot.total_length
    # 0.1 m/s: 30 % under the measured speed, 7x the core coupling's (test below)
    assert speed > 0.1, f"{speed:.4f} m/s = {body_lengths:.3f} BL/s"
    assert abs(np.arctan2(d[1], d[0])) < np.deg2rad(15)


def test_core_coupling_wave_runs_backwards():
    """With ``default_coupling`` the wave travels tail->head: the one-way wheels block it.

    Measured over 12 s from rest at K_f 1: 0.015 m/s, against 0.06 m/s head-leading.
    """
    _, d_core, _ = _open_loop("core", 0.0, 12.0)
    _, d_head, _ = _open_loop("head_leading", 0.0, 12.0)
    assert np.hypot(*d_core) < 0.4 * np.hypot(*d_head)


@pytest.mark.parametrize("alpha", [0.4, -0.4])
def test_biased_tonic_turns(alpha):
    """alpha > 0 (u_e > u_f): links bent by the left chamber, curving to the right -> the
    robot turns right (heading decreases); alpha < 0 turns left. Measured at K_f 0.5:
    -2.5 / +2.3 rad in 20 s versus 0.23 rad drift without bias."""
    _, _, h = _open_loop("head_leading", alpha, 20.0, kf=0.5)
    turn = h[-1] - h[0]
    assert np.sign(turn) == -np.sign(alpha)
    assert abs(turn) > 1.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_steering_pattern_turns_tighter_than_a_uniform_bias(sign):
    """The same peak bias (1) along the steering pattern and on every link, K_f 0.5, 20 s.

    Measured: -6.9 / +6.7 rad along the pattern, -1.0 / +1.1 rad uniform (its alternating
    link offsets give a zig-zag mean shape, snake.analysis.steering).
    """
    from snake.analysis.steering import steering_pattern

    g = steering_pattern(np.asarray(snake.default_coupling(4)).T, kf=0.5)
    _, _, h_pattern = _open_loop("head_leading", sign * g, 20.0, kf=0.5)
    _, _, h_uniform = _open_loop("head_leading", sign, 20.0, kf=0.5)
    turn_p, turn_u = h_pattern[-1] - h_pattern[0], h_uniform[-1] - h_uniform[0]
    assert np.sign(turn_p) == np.sign(turn_u) == -sign
    assert abs(turn_p) > 3.0 * abs(turn_u)


def _case_i(side: int):
    robot = RobotParams()
    # the can's surface 3 mm inside the head's 6 mm tactile fields
    cylinder = np.array([[0.0, side * (robot.body_width / 2 + 0.003 + 0.05)]])
    sim = _sim(cylinder if side else None)
    net = _network()
    z1, n_max = [], np.zeros(5)
    for _ in range(50):
        left = snake.normalize_force(sim.tactile.left, 4.0)
        right = snake.normalize_force(sim.tactile.right, 4.0)
        n = np.asarray(snake.contact_vector(left, right))
        n_max = np.where(np.abs(n) > np.abs(n_max), n, n_max)
        p_e, p_f = snake.local_reflex(n)
        z = net.step(DT, np.ones(4), np.ones(4), p_e, p_f, 1.0)
        z1.append(z[0])
        sim.step(A_PSI * z)
    return float(np.mean(z1)), float(sim.robot.link_angles()[0]), n_max


def test_case_i_head_bends_away_from_contact():
    """A can touching the head's left sensors: AF-local drives L1's left chamber and the head
    turns right, away from the can (paper Case I); mirrored for the right side.
    Measured after 1 s: L1 angle +0.80 rad (left contact), +0.24 (none), -0.66 (right)."""
    z_l, ang_l, n_l = _case_i(+1)
    z_0, ang_0, _ = _case_i(0)
    z_r, ang_r, n_r = _case_i(-1)
    assert n_l[0] > 0.1 and n_r[0] < -0.1  # the head's sensors did feel the can
    assert z_l > z_0 > z_r
    # 0.3 rad margins: half the measured separation from the no-contact run
    assert ang_l > ang_0 + 0.3
    assert ang_r < ang_0 - 0.3


@pytest.mark.parametrize("round_nose", [True, False])
def test_head_slides_past_an_offset_can(round_nose):
    """A can 3 cm off the robot's axis: the head slides past it and goes on.

    Straight gait (zero tonic bias, K_f 0.35) for 10 s at a can 0.2 m ahead whose centre
    is 0.03 m to the side (inside the 0.025 m half-width + 0.05 m can radius). The head's
    front touches the can at x ~ 0.155 m; "passed" means it got > 0.1 m beyond. Measured
    with the identified model (docs/sim.md): the rounded head 1.7 m, a flat face 1.7 m
    too (with the model before identification the flat face stayed pinned at 0.12 m:
    its head sway was +-3 cm, now +-6 cm, and the scales slide with friction).
    """
    import dataclasses

    from snake.envs.contact_maze import ContactMazeEnv, make_config

    class OneCan(ContactMazeEnv):
        def _build_task(self, rng):
            return np.array([[0.20, 0.03]]), np.zeros(2), 0.0, None, np.array([1.5, 0.0])

    phys = PhysicsParams()
    phys = dataclasses.replace(phys, robot=dataclasses.replace(phys.robot, round_nose=round_nose))
    env = OneCan(make_config(physics=phys, randomization=None, options=(0.35,), jam_grace=1e3),
                 feedback_owner="none")
    env.reset(seed=0)
    act = {"tonic": np.zeros(4, np.float32), "option": 0, "termination": np.zeros(1, np.float32)}
    for _ in range(500):
        env.step(act)
    head_x = float(env.head[0])
    env.close()
    assert head_x > 0.25


def test_link_bend_limit_stops_a_full_stroke():
    """Full left-chamber duty on L1 for 2 s: the link stops at its 80 deg strain limit.

    Measured: 80.7 deg with the limit, 91.4 deg without (0.204 N m against the sub-joints'
    0.125 N m/rad and the ground friction); the link-level spring of 2 N m/rad holds the
    overshoot to ~1 deg.
    """
    angles = []
    for limit in (np.deg2rad(80.0), 1e9):  # 1e9 rad: no limit
        sim = SnakeSimulator()
        sim.reset(PhysicsParams(robot=RobotParams(bend_limit=limit)), np.zeros((0, 2)),
                  (0, 0), 0.0)
        for _ in range(100):
            sim.step(np.array([2.0, 0.0, 0.0, 0.0]))
        angles.append(np.degrees(sim.robot.link_angles()[0]))
        sim.close()
    assert 75.0 < angles[0] < 82.0
    assert angles[1] > 88.0


def test_scales_slide_on_cans_with_friction():
    """The robot pushed forward along a wall of cans while pressed into it (0.5 s).

    The scales' Coulomb friction (scale_friction 0.3) holds it back: measured 0.295 m
    against 0.402 m with friction ~0, i.e. a force 2 M dx / t^2 = 0.6 N, 1.2 x mu times the
    fields' mean normal force (1.7 N; the rigid shapes' contacts add their own friction).
    """
    wall = np.stack([np.arange(-0.8, 0.6, 0.1), np.full(14, 0.025 + 0.003 + 0.05)], axis=1)
    push = np.zeros((5, 2))
    push[:, 0], push[:, 1] = 0.6, 0.5  # forward, and into the wall on the left
    travel, normal = {}, {}
    for mu in (0.3, 1e-9):
        sim = SnakeSimulator()
        sim.reset(PhysicsParams(robot=RobotParams(scale_friction=mu)), wall, (0, 0), 0.0)
        x0 = sim.robot.com()[0].copy()
        fields = 0.0
        for _ in range(25):
            sim.step(np.zeros(4), push)
            fields += sim.tactile.left.sum() / 25
        travel[mu], normal[mu] = float(sim.robot.com()[0][0] - x0[0]), fields
        sim.close()
    mass = PhysicsParams().robot.total_mass
    held = 2.0 * mass * (travel[1e-9] - travel[0.3]) / 0.5**2
    assert normal[0.3] > 1.0  # the fields were pressed throughout
    # between half and twice mu N: the fields' friction plus the rigid contacts'
    assert 0.5 < held / (0.3 * normal[0.3]) < 2.0


@pytest.mark.parametrize("compliant", [True, False])
def test_robot_can_contact_is_compliant(compliant):
    """L1's middle segment pressed on a can: compliant contact acts as a 3000 N/m spring.

    1 N on B1 and B2 towards a can beside L1 holds the 30 g segment against it. With the
    robot's compliant contact every contact point carries force = stiffness x depth; with
    PyBullet's rigid contact the depth stays at the solver's slop (about 10 um).
    """
    from snake.sim import SimConfig
    from snake.sim.world import OBSTACLE_DIAMETER

    robot = RobotParams() if compliant else RobotParams(contact_stiffness=None,
                                                        contact_damping=None)
    sim = SnakeSimulator(SimConfig(control_dt=1 / 30, physics_substeps=13))
    x_l1 = -(robot.head_length + robot.link_length) / 2
    can = np.array([[x_l1, -(robot.link_width + OBSTACLE_DIAMETER) / 2]])
    sim.reset(PhysicsParams(robot=robot), can, (0.0, 0.0), 0.0)
    push = np.zeros((5, 2))
    push[:2, 1] = -1.0
    for _ in range(60):  # 2 s: settled
        sim.step(np.zeros(4), push)
    points = [p for p in sim.client.getContactPoints(bodyA=sim.robot.body_id)
              if p[3] == sim.robot.joint_ids[1]]
    sim.close()
    assert points
    depth = np.array([-p[8] for p in points])
    force = np.array([p[9] for p in points])
    if compliant:
        # PyBullet turns (k, c) into ERP/CFM per point: measured 2883 N/m; 10 % allows the
        # 10-iteration solver's residual
        np.testing.assert_allclose(force / depth, 3000.0, rtol=0.1)
    else:
        assert depth.max() < 5e-5
    assert force.sum() > 0.3  # the segment really carries part of the 2 N push


def test_contact_parameters_go_together():
    with pytest.raises(ValueError, match="go together"):
        RobotParams(contact_stiffness=None)
    with pytest.raises(ValueError, match="contact_damping"):
        RobotParams(contact_damping=-1.0)


@pytest.mark.parametrize("clamp", [100.0, 1.0e4])
def test_velocity_clamp_clips_the_unconstrained_prediction(clamp):
    """One physics step from rest under a zig-zag torque on L1's middle segment.

    The step's velocities are ``M^-1 tau dt`` (no contact, no velocity-product terms at
    rest). tau = +-0.2 N m on the segment's two joints predicts 260 rad/s there (the
    segments' fastest mode, smallest mass-matrix eigenvalue about 1.5e-6 kg m^2): PyBullet's
    default clamp (100) clips it coordinate by coordinate, a clamp out of reach does not.
    """
    from snake.sim import SimConfig

    robot = RobotParams(max_joint_velocity=clamp)
    sim = SnakeSimulator(SimConfig(control_dt=1 / 30, physics_substeps=13))
    sim.reset(PhysicsParams(robot=robot), np.zeros((0, 2)), (0.0, 0.0), 0.0)
    rob, pb = sim.robot, sim.client
    q = [s[0] for s in pb.getJointStates(rob.body_id, rob.all_joints)]
    mass = np.array(pb.calculateMassMatrix(rob.body_id, q))
    tau = np.zeros(len(rob.all_joints))
    tau[4], tau[5] = 0.2, -0.2  # DOFs 4, 5: the joints at both ends of L1's middle segment
    expected = np.linalg.solve(mass, tau) * sim.config.physics_dt
    rob.set_all_torques(forces=tau.tolist())
    pb.stepSimulation()
    qd = np.array([s[1] for s in pb.getJointStates(rob.body_id, rob.all_joints)])
    sim.close()
    assert np.abs(expected).max() > 150.0
    if clamp > np.abs(expected).max():
        # same dynamics: only the order of floating-point operations differs
        np.testing.assert_allclose(qd, expected, rtol=1e-6, atol=1e-9)
    else:
        assert np.abs(qd).max() == pytest.approx(clamp)
        assert np.abs(qd - expected).max() > 50.0
