"""Rigid-body model of the 4-link pneumatic soft snake robot in PyBullet.

The robot is one PyBullet multibody moving in the ground plane: a static
anchor, an x and a y slider and the head's yaw joint carry the head B1, followed
by the chain L1, B2, L2, B3, L3, B4, L4, B5 towards the tail. Each soft link
L_i is a chain of ``n_segments`` box sub-segments joined by ``n_segments + 1``
revolute joints about the vertical axis (first joint at the rear face of
B_i, last at the front face of B_{i+1}). Passive stiffness, damping and the
pneumatic bending moment act on these joints as joint torques, assembled with
all other forces into one generalized-force vector by
:class:`snake._core.PlanarSnakeKernel` (see :mod:`snake.sim.simulator`).

Sign convention (shared with the CPG core and the tactile sensors): left and
right are taken along the heading of the robot. A positive joint angle rotates
the tail-side body counter-clockwise (about +z) relative to the head-side one,
which is what inflating the LEFT chamber does: the left side of the link
elongates, the link curves with its centre of curvature on the right, so the
head turns to the RIGHT of the following body. Hence psi > 0 (z > 0, extensor)
inflates the left chamber and bends the link towards the right; the link
curvature ``kappa_i = sum(sub-joint angles) / link_length`` [rad/m] is positive
then.

All constants are documented in ``docs/sim.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from dataclasses import dataclass, field

import numpy as np

log = logging.getLogger(__name__)

#: Number of rigid bodies (B1 head .. B5 tail) and soft links (L1 .. L4).
N_BODIES = 5
N_LINKS = 4
#: Mass of each of the two planar slider links [kg] (0.14 % of the robot; not zero,
#: as Featherstone's algorithm needs positive link masses).
SLIDER_MASS = 1.0e-3


@dataclass
class RobotParams:
    """Geometry, masses and passive joint properties of the robot.

    Lengths in m, masses in kg, stiffness in N m/rad, damping in N m s/rad.
    The default total length is 0.53 m (head 0.07 + 3 x 0.05 + tail 0.06 +
    4 soft links of 0.0625) and the total mass 0.70 kg, as the real robot.
    """

    head_length: float = 0.07
    body_length: float = 0.05
    tail_length: float = 0.06
    link_length: float = 0.0625
    body_width: float = 0.05
    body_height: float = 0.04
    link_width: float = 0.04
    link_height: float = 0.03
    head_mass: float = 0.100
    body_mass: float = 0.055
    tail_mass: float = 0.075
    link_mass: float = 0.090
    n_segments: int = 3
    joint_stiffness: float = 0.5
    joint_damping: float = 3.0e-4
    #: Largest bend of a soft link [rad] (the strain limit of its chamber walls); past it
    #: a link-level spring of ``limit_stiffness`` [N m/rad] acts (docs/sim.md).
    bend_limit: float = float(np.deg2rad(80.0))
    limit_stiffness: float = 2.0
    #: Friction coefficient of the acrylic scales against obstacles (paper: ~0.3).
    scale_friction: float = 0.3
    #: Collision shape of the head's front: a half-cylinder of the body's width (the
    #: real head is rounded, paper Fig. 2b) instead of a flat box face. A flat face meets
    #: a can with a normal along the robot's axis and pins the head there; the rounded
    #: nose turns the same push into a sideways slide (see docs/sim.md).
    round_nose: bool = True
    #: Contact stiffness [N/m] and damping [N s/m] of every robot collision shape against
    #: the cans (PyBullet's compliant contact; ``None`` keeps PyBullet's rigid contact).
    #: The skin is Ecoflex-type silicone over the sensors' 5 mm hemispheres: its stiffness
    #: is the hemisphere pad's ``E (1 + 2 S^2) pi a^2 / L`` (3.13 N/mm, the tactile
    #: model's); the damping gives the lightest collision body (a 30 g link segment) a
    #: contact damping ratio of 0.5 (docs/sim.md, "Contact").
    contact_stiffness: float | None = 3000.0
    contact_damping: float | None = 10.0
    #: PyBullet's clamp on every generalized velocity [rad/s; m/s for the two sliders],
    #: applied after each velocity update of a physics step, the unconstrained prediction
    #: ``qd + M^-1 tau dt`` included. The model keeps PyBullet's default, 100; clipping one
    #: sub-joint's prediction injects energy into the chain behind it, the cause of the
    #: randomized blow-ups, and a clamp out of reach (1e4) removes them but changes some
    #: nominal trajectories (docs/sim.md, "Contact").
    max_joint_velocity: float = 100.0

    def __post_init__(self) -> None:
        if self.n_segments < 3:
            raise ValueError(f"n_segments must be >= 3, got {self.n_segments}")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in ("n_segments", "round_nose"):
                continue
            if f.name in ("contact_stiffness", "contact_damping") and v is None:
                continue
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{f.name} must be finite and > 0, got {v}")
        if (self.contact_stiffness is None) != (self.contact_damping is None):
            raise ValueError("contact_stiffness and contact_damping go together (both or None)")
        if self.link_height >= self.body_height:
            raise ValueError("soft links must be lower than the rigid bodies (no ground contact)")

    @property
    def body_lengths(self) -> np.ndarray:
        """Lengths of B1..B5 [m], shape (5,)."""
        return np.array(
            [
                self.head_length,
                self.body_length,
                self.body_length,
                self.body_length,
                self.tail_length,
            ]
        )

    @property
    def body_masses(self) -> np.ndarray:
        """Masses of B1..B5 [kg], shape (5,)."""
        return np.array(
            [self.head_mass, self.body_mass, self.body_mass, self.body_mass, self.tail_mass]
        )

    @property
    def total_length(self) -> float:
        """Head-to-tail length of the straight robot [m]."""
        return float(self.body_lengths.sum() + N_LINKS * self.link_length)

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        return float(self.body_masses.sum() + N_LINKS * self.link_mass)

    @property
    def support_masses(self) -> np.ndarray:
        """Mass carried by each rigid body's wheels [kg], shape (5,).

        The soft links do not touch the ground; half of each link's weight is
        carried by each neighbouring rigid body.
        """
        m = self.body_masses.copy()
        m[:-1] += 0.5 * self.link_mass
        m[1:] += 0.5 * self.link_mass
        return m


#: Robot-can contact models: the model's compliant contact, or PyBullet's rigid contact.
CONTACT_MODELS = ("compliant", "rigid")


def robot_with_contact(contact: str) -> RobotParams:
    """The nominal robot with the given contact model (one of :data:`CONTACT_MODELS`)."""
    if contact not in CONTACT_MODELS:
        raise ValueError(f"contact must be one of {CONTACT_MODELS}, got {contact!r}")
    if contact == "rigid":
        return RobotParams(contact_stiffness=None, contact_damping=None)
    return RobotParams()


@dataclass
class RobotState:
    """Planar state of the rigid bodies, read once per physics step.

    Attributes
    ----------
    pos : ndarray, shape (5, 2)
        COM positions of B1..B5 [m].
    vel : ndarray, shape (5, 2)
        COM velocities [m/s].
    fwd : ndarray, shape (5, 2)
        Unit heading (body x) axes in the ground plane.
    """

    pos: np.ndarray = field(default_factory=lambda: np.zeros((N_BODIES, 2)))
    vel: np.ndarray = field(default_factory=lambda: np.zeros((N_BODIES, 2)))
    fwd: np.ndarray = field(default_factory=lambda: np.tile([1.0, 0.0], (N_BODIES, 1)))

    @property
    def left(self) -> np.ndarray:
        """Unit left axes (fwd rotated by +90 deg), shape (5, 2)."""
        return np.stack([-self.fwd[:, 1], self.fwd[:, 0]], axis=1)


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2)))


class SnakeRobot:
    """The snake multibody inside one PyBullet client.

    Parameters
    ----------
    client : pybullet_utils.bullet_client.BulletClient
        The physics client that owns the robot.
    params : RobotParams
        Geometry and masses (possibly domain-randomized).
    head_xy : array_like, shape (2,)
        Initial head COM position [m].
    heading : float
        Initial heading of the straight robot [rad] (0 = +x).
    """

    def __init__(self, client, params: RobotParams, head_xy=(0.0, 0.0), heading: float = 0.0):
        self.p = client
        self.params = params
        pr = params
        pb = client
        z0 = 0.5 * pr.body_height
        bl = pr.body_lengths
        seg_len = pr.link_length / pr.n_segments
        colors = {
            "head": [0.85, 0.25, 0.2, 1],
            "body": [0.2, 0.4, 0.8, 1],
            "link": [0.95, 0.95, 0.95, 1],
        }

        def box(length, width, height, offset_x, rgba):
            half = [length / 2, width / 2, height / 2]
            col = pb.createCollisionShape(
                pb.GEOM_BOX, halfExtents=half, collisionFramePosition=[offset_x, 0, 0]
            )
            vis = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, visualFramePosition=[offset_x, 0, 0]
            )
            return col, vis

        # Planar mechanism: a static anchor, two massless-like sliders (x, y) and the head's
        # yaw joint, then the chain. Motion is exactly planar, so no ground contact and no
        # gravity are needed in PyBullet (the wheels' friction and normal load are analytic).
        masses, cols, viss, poss, parents, inertial, types, axes = [], [], [], [], [], [], [], []

        def add(mass, col, vis, pos, inert, jtype, axis):
            masses.append(float(mass))
            cols.append(col)
            viss.append(vis)
            poss.append(pos)
            inertial.append(inert)
            parents.append(len(masses) - 1)  # createMultiBody parents are 1-based (0 = base)
            types.append(jtype)
            axes.append(axis)
            return len(masses) - 1

        add(SLIDER_MASS, -1, -1, [0, 0, 0], [0, 0, 0], pb.JOINT_PRISMATIC, [1, 0, 0])
        add(SLIDER_MASS, -1, -1, [0, 0, 0], [0, 0, 0], pb.JOINT_PRISMATIC, [0, 1, 0])
        c, v = box(bl[0], pr.body_width, pr.body_height, 0.0, colors["head"])
        if pr.round_nose:
            c = self._round_nose_shape(pb, bl[0], pr.body_width, pr.body_height)
        head = add(pr.head_mass, c, v, [0, 0, 0], [0, 0, 0], pb.JOINT_REVOLUTE, [0, 0, 1])
        self.planar_joints = [0, 1, head]
        self.body_links: list[int] = [head]  # PyBullet link index of B1..B5
        self.joint_ids: list[int] = []  # all soft-link sub-joints, head to tail
        # offset from the parent link frame to the next joint [m]
        next_joint_x = -bl[0] / 2
        for i in range(N_LINKS):
            for _ in range(pr.n_segments):
                c, v = box(seg_len, pr.link_width, pr.link_height, -seg_len / 2, colors["link"])
                j = add(
                    pr.link_mass / pr.n_segments,
                    c,
                    v,
                    [next_joint_x, 0, 0],
                    [-seg_len / 2, 0, 0],
                    pb.JOINT_REVOLUTE,
                    [0, 0, 1],
                )
                self.joint_ids.append(j)
                next_joint_x = -seg_len
            c, v = box(bl[i + 1], pr.body_width, pr.body_height, -bl[i + 1] / 2, colors["body"])
            j = add(
                pr.body_masses[i + 1],
                c,
                v,
                [next_joint_x, 0, 0],
                [-bl[i + 1] / 2, 0, 0],
                pb.JOINT_REVOLUTE,
                [0, 0, 1],
            )
            self.joint_ids.append(j)
            self.body_links.append(j)
            next_joint_x = -bl[i + 1]
        n = len(masses)
        #: Revolute chain for :class:`snake._core.PlanarSnakeKernel`: offset of each joint
        #: along the parent link's x axis and of each link's COM along its own x axis [m],
        #: head yaw first (PyBullet joints 2..n-1), and the revolute index of B1..B5.
        self.joint_offsets = np.array([p[0] for p in poss[2:]])
        self.com_offsets = np.array([c[0] for c in inertial[2:]])
        self.body_revolute = [link - 2 for link in self.body_links]
        #: Every PyBullet joint (x slider, y slider, head yaw, sub-joints) in kernel order.
        self.all_joints = list(range(n))
        self.body_id = pb.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=-1,
            basePosition=[0.0, 0.0, z0],
            baseOrientation=[0, 0, 0, 1],
            linkMasses=masses,
            linkCollisionShapeIndices=cols,
            linkVisualShapeIndices=viss,
            linkPositions=poss,
            linkOrientations=[[0, 0, 0, 1]] * n,
            linkInertialFramePositions=inertial,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=parents,
            linkJointTypes=types,
            linkJointAxis=axes,
            useMaximalCoordinates=False,
        )
        all_joints = list(range(n))
        pb.setJointMotorControlArray(
            self.body_id, all_joints, pb.VELOCITY_CONTROL, forces=[0.0] * n
        )
        pb.resetJointState(self.body_id, 0, float(head_xy[0]))
        pb.resetJointState(self.body_id, 1, float(head_xy[1]))
        pb.resetJointState(self.body_id, head, float(heading))
        self.n_joints = len(self.joint_ids)
        self.joints_per_link = pr.n_segments + 1
        # body-wide in PyBullet (btMultiBody::setMaxCoordinateVelocity)
        pb.changeDynamics(self.body_id, -1, maxJointVelocity=pr.max_joint_velocity)
        for link in range(2, n):
            pb.changeDynamics(
                self.body_id,
                link,
                lateralFriction=pr.scale_friction,
                rollingFriction=0.0,
                spinningFriction=0.0,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
            )
            if pr.contact_stiffness is not None:
                pb.changeDynamics(self.body_id, link, contactStiffness=pr.contact_stiffness,
                                  contactDamping=pr.contact_damping)
        # direct pybullet functions bound to this client: BulletClient's __getattr__
        # costs more than the calls themselves in the per-physics-step loop
        cid = pb._client
        import pybullet

        self._get_link_states = functools.partial(pybullet.getLinkStates, physicsClientId=cid)
        self._get_joint_states = functools.partial(pybullet.getJointStates, physicsClientId=cid)
        #: ``get_all_joint_states()``: getJointStates of :attr:`all_joints`.
        self.get_all_joint_states = functools.partial(
            pybullet.getJointStates, self.body_id, self.all_joints, physicsClientId=cid
        )
        #: ``set_all_torques(forces=list)``: generalized forces of :attr:`all_joints`.
        self.set_all_torques = functools.partial(
            pybullet.setJointMotorControlArray,
            self.body_id,
            self.all_joints,
            pybullet.TORQUE_CONTROL,
            physicsClientId=cid,
        )
        self.state = RobotState()
        m = params.support_masses
        self._com_weights = m / m.sum()
        self._q = np.zeros(self.n_joints)
        self._qd = np.zeros(self.n_joints)
        self.read_state()

    # ------------------------------------------------------------------ state
    @staticmethod
    def _round_nose_shape(pb, length: float, width: float, height: float) -> int:
        """Head collision shape: box behind a vertical cylinder of radius ``width / 2``.

        The front of the cylinder is at ``+length / 2`` (the box head's front face), so
        the head keeps its length; the rear box covers the rest.
        """
        r = width / 2
        box_len = length - r
        return pb.createCollisionShapeArray(
            shapeTypes=[pb.GEOM_BOX, pb.GEOM_CYLINDER],
            halfExtents=[[box_len / 2, r, height / 2], [0, 0, 0]],
            radii=[0.0, r],
            lengths=[0.0, height],
            collisionFramePositions=[[-length / 2 + box_len / 2, 0, 0], [length / 2 - r, 0, 0]],
        )

    def read_state(self) -> RobotState:
        """Read positions, velocities and headings of B1..B5 from PyBullet into :attr:`state`.

        The simulator's loop uses the kernel's forward kinematics instead
        (:meth:`set_state`); this is PyBullet's own answer, for setup and tests.
        """
        st = self.state
        quats = []
        states = self._get_link_states(
            self.body_id, self.body_links, computeLinkVelocity=1, computeForwardKinematics=1
        )
        for k, ls in enumerate(states):
            st.pos[k] = ls[0][:2]
            st.vel[k] = ls[6][:2]
            quats.append(ls[1])
        q = np.asarray(quats)
        x, y, zq, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        fx = 1.0 - 2.0 * (y * y + zq * zq)
        fy = 2.0 * (x * y + zq * w)
        norm = np.hypot(fx, fy)
        st.fwd[:, 0] = fx / norm
        st.fwd[:, 1] = fy / norm
        return st

    def read_joints(self) -> tuple[np.ndarray, np.ndarray]:
        """Sub-joint angles [rad] and rates [rad/s], each shape (n_joints,)."""
        js = self._get_joint_states(self.body_id, self.joint_ids)
        for k, s in enumerate(js):
            self._q[k] = s[0]
            self._qd[k] = s[1]
        return self._q, self._qd

    def set_state(self, kernel) -> None:
        """Copy the state of a :class:`snake._core.PlanarSnakeKernel` after its ``update``."""
        st = self.state
        st.pos[:] = kernel.body_pos
        st.vel[:] = kernel.body_vel
        st.fwd[:] = kernel.body_fwd
        self._q[:] = kernel.q[3:]
        self._qd[:] = kernel.qd[3:]

    @property
    def joint_rates(self) -> np.ndarray:
        """Sub-joint rates [rad/s], shape (n_joints,), from the last state read."""
        return self._qd

    def link_angles(self) -> np.ndarray:
        """Total bending angle of L1..L4 [rad], shape (4,), from the last :meth:`read_joints`."""
        return self._q.reshape(N_LINKS, self.joints_per_link).sum(axis=1)

    def curvatures(self) -> np.ndarray:
        """Mean curvature of L1..L4 [rad/m], shape (4,); > 0 when bent by the left chamber."""
        return self.link_angles() / self.params.link_length

    def com(self) -> tuple[np.ndarray, np.ndarray]:
        """Mass-weighted planar COM position [m] and velocity [m/s] of the rigid bodies."""
        w = self._com_weights
        return w @ self.state.pos, w @ self.state.vel
