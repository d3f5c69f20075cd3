"""One simulated snake world: PyBullet client, robot, chambers, wheels, sensors, obstacles.

:class:`SnakeSimulator` advances the physics by one control step for a given
CPG actuation ``psi`` (n_links,): the chamber pressures are integrated at the
physics rate and, at every physics step, the joints get the pneumatic moment
plus passive stiffness and damping, and the rigid bodies get the wheel friction
and the tactile field forces. It knows nothing about CPGs or rewards.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass

import numpy as np

from snake.sim.friction import WheelFriction
from snake.sim.pneumatics import PneumaticLinks
from snake.sim.randomization import PhysicsParams
from snake.sim.robot import N_LINKS, SnakeRobot
from snake.sim.sensors import TactileArray, TactileParams
from snake.sim.world import ObstacleField

log = logging.getLogger(__name__)


@dataclass
class SimConfig:
    """Integration settings.

    Attributes
    ----------
    control_dt : float
        Control step [s] (paper: about 20 ms).
    physics_substeps : int
        Physics steps per control step (dt = control_dt / physics_substeps).
    solver_iterations : int
        PyBullet constraint solver iterations.
    """

    control_dt: float = 0.02
    physics_substeps: int = 8
    solver_iterations: int = 10

    @property
    def physics_dt(self) -> float:
        """Physics step [s]."""
        return self.control_dt / self.physics_substeps


def connect(gui: bool = False):
    """A new PyBullet client (DIRECT, or GUI for the viewer) with its own world."""
    import pybullet
    from pybullet_utils import bullet_client

    return bullet_client.BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)


class SnakeSimulator:
    """The physics of one robot among fixed cylinders.

    Parameters
    ----------
    config : SimConfig, optional
    tactile : TactileParams, optional
    gui : bool
        Open the PyBullet GUI viewer instead of a headless client.
    """

    def __init__(self, config: SimConfig | None = None, tactile: TactileParams | None = None,
                 gui: bool = False):
        self.config = config or SimConfig()
        self.tactile_params = tactile or TactileParams()
        self.client = connect(gui)
        self.gui = gui
        self.time = 0.0
        self.robot: SnakeRobot | None = None

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self.client is not None:
            try:
                self.client.disconnect()
            except Exception:  # already disconnected (e.g. GUI closed by the user)
                log.debug("client already disconnected")
            self.client = None

    def reset(self, physics: PhysicsParams, obstacles: np.ndarray, head_xy, heading: float,
              joint_angles: np.ndarray | None = None) -> None:
        """Rebuild the world from scratch (deterministic: no solver state survives).

        Parameters
        ----------
        physics : PhysicsParams
            Robot, friction, pneumatic constants and gravity of this episode.
        obstacles : ndarray, shape (M, 2)
            Cylinder centres [m].
        head_xy : array_like, shape (2,)
            Head COM [m].
        heading : float
            Head heading [rad].
        joint_angles : ndarray, shape (n_joints,), optional
            Initial sub-joint angles [rad] (default straight).
        """
        pb = self.client
        cfg = self.config
        pb.resetSimulation()
        pb.setPhysicsEngineParameter(fixedTimeStep=cfg.physics_dt,
                                     numSolverIterations=cfg.solver_iterations,
                                     deterministicOverlappingPairs=1)
        # planar robot: gravity only enters through the wheels' normal load and the
        # in-plane component of the tilted gravity, both applied explicitly
        pb.setGravity(0.0, 0.0, 0.0)
        if self.gui:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0)
        self.physics = physics
        plane_vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[5, 5, 0.001],
                                         visualFramePosition=[0, 0, -0.001],
                                         rgbaColor=[0.93, 0.9, 0.82, 1])
        self.plane_id = pb.createMultiBody(0.0, -1, plane_vis)  # visual only
        self.obstacles = ObstacleField(pb, obstacles)
        self.robot = SnakeRobot(pb, physics.robot, head_xy=head_xy, heading=heading)
        if joint_angles is not None:
            for j, q in zip(self.robot.joint_ids, joint_angles, strict=True):
                pb.resetJointState(self.robot.body_id, j, float(q))
            self.robot.read_state()
            self.robot.read_joints()
        self.pneumatics = PneumaticLinks(physics.pneumatics, N_LINKS)
        gz = abs(physics.gravity_vector[2])
        self.friction = WheelFriction(physics.friction, physics.robot.support_masses, gz,
                                      cfg.physics_dt)
        self.tactile = TactileArray(self.tactile_params, physics.robot)
        g = physics.gravity_vector
        self._gravity_force = np.zeros((5, 2))
        self._gravity_force[:, 0] = physics.robot.support_masses * g[0]
        self._gravity_force[:, 1] = physics.robot.support_masses * g[1]
        half = 0.5 * float(physics.robot.body_lengths.max())
        # a cylinder can touch a field only if its axis is this close to a body COM
        # (plus the distance the robot can travel in one control step at < 1 m/s)
        self._reach = (np.hypot(half + self.tactile_params.spacing,
                                physics.robot.body_width / 2) + self.tactile_params.radius
                       + self.obstacles.radius + cfg.control_dt * 1.0)
        import pybullet

        self._step_physics = functools.partial(pybullet.stepSimulation,
                                               physicsClientId=pb._client)
        self.time = 0.0
        self.last_moments = np.zeros(N_LINKS)

    def step(self, psi: np.ndarray, external: np.ndarray | None = None) -> None:
        """Advance one control step with CPG actuation ``psi`` (n_links,) held constant.

        ``external`` (5, 2) [N] are extra forces on B1..B5 held over the step
        (scripted pushes in tests and experiments).
        """
        cfg = self.config
        robot = self.robot
        step_physics = self._step_physics
        moments = self.pneumatics.advance(psi, cfg.physics_dt, cfg.physics_substeps)
        st = robot.state
        near = self.obstacles.near(st.pos, self._reach)
        for k in range(cfg.physics_substeps):
            robot.apply_link_moments(moments[k])
            force = self.friction.forces(st.vel, st.fwd) + self._gravity_force
            if external is not None:
                force = force + external
            if len(near):
                f_field, point = self.tactile.compute(st, near, self.obstacles.radius)
                robot.apply_body_forces(force)
                if f_field.any():
                    robot.apply_body_forces(f_field, point)
            else:
                robot.apply_body_forces(force)
            step_physics()
            robot.read_state()
        self.last_moments = moments[-1]
        # readings of the final pose
        if len(near):
            self.tactile.compute(st, near, self.obstacles.radius)
        else:
            self.tactile.readings[:] = 0.0
        robot.read_joints()
        self.time += cfg.control_dt
