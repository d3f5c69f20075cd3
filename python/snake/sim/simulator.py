"""One simulated snake world: PyBullet client, robot, chambers, wheels, sensors, obstacles.

:class:`SnakeSimulator` advances the physics by one control step for a given
CPG actuation ``psi`` (n_links,): the chamber pressures are integrated at the
physics rate and, at every physics step, the joints get the pneumatic moment
plus passive stiffness and damping, and the rigid bodies get the wheel friction
and the tactile field forces; the compiled :class:`snake._core.PlanarSnakeKernel`
maps all of them onto the robot's generalized coordinates, so a physics step is
three PyBullet calls. It knows nothing about CPGs or rewards.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import os
import sys
from dataclasses import dataclass

import numpy as np

import snake._core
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


def _flush_c_stdio() -> None:
    """``fflush(NULL)``: write out every C stdio buffer of this process."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def _silenced(*fds: int):
    """Send the C-level output on file descriptors ``fds`` to /dev/null meanwhile.

    PyBullet's C code prints a banner on import ("pybullet build time: ...", stderr) and on
    every connect ("argv[0]=", stdout), past Python's ``sys.stdout``: only the descriptors
    themselves can be redirected. Python's buffers are flushed first so that nothing of ours
    is lost, and C's own before the descriptors are restored: on a pipe C's stdout is fully
    buffered (unless Python runs unbuffered), and a banner still in its buffer would reach
    the restored descriptor at the next flush.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, ValueError, OSError):
            stream.flush()
    saved = []
    try:
        with open(os.devnull, "wb") as null:
            for fd in fds:
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:  # descriptor closed (a daemon): nothing to silence
                    continue
                os.dup2(null.fileno(), fd)
            yield
    finally:
        _flush_c_stdio()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


def connect(gui: bool = False):
    """A new PyBullet client (DIRECT, or GUI for the viewer) with its own world.

    PyBullet's banners are suppressed; the GUI's stderr is kept (it explains a display
    that cannot be opened).

    Raises
    ------
    ValueError
        ``gui`` on Linux without a display: PyBullet would end the process.
    """
    if gui and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ValueError("the PyBullet GUI needs a display (DISPLAY is not set); "
                         "watch headless with --mp4 or --rerun FILE.rrd")
    with _silenced(1, 2):
        import pybullet
        from pybullet_utils import bullet_client

    with _silenced(1):
        return bullet_client.BulletClient(
            connection_mode=pybullet.GUI if gui else pybullet.DIRECT)


class SnakeSimulator:
    """The physics of one robot among fixed cylinders.

    Parameters
    ----------
    config : SimConfig, optional
    tactile : TactileParams, optional
    gui : bool
        Open the PyBullet GUI viewer instead of a headless client.
    """

    def __init__(
        self,
        config: SimConfig | None = None,
        tactile: TactileParams | None = None,
        gui: bool = False,
    ):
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
                with _silenced(1):  # the GUI's shutdown chatter ("Thread TERMINATED", ...)
                    self.client.disconnect()
            except Exception:  # already disconnected (e.g. GUI closed by the user)
                log.debug("client already disconnected")
            self.client = None

    def reset(
        self,
        physics: PhysicsParams,
        obstacles: np.ndarray,
        head_xy,
        heading: float,
        joint_angles: np.ndarray | None = None,
    ) -> None:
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
        pb.setPhysicsEngineParameter(
            fixedTimeStep=cfg.physics_dt,
            numSolverIterations=cfg.solver_iterations,
            deterministicOverlappingPairs=1,
        )
        # planar robot: gravity only enters through the wheels' normal load and the
        # in-plane component of the tilted gravity, both applied explicitly
        pb.setGravity(0.0, 0.0, 0.0)
        if self.gui:
            pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0)
        self.physics = physics
        plane_vis = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=[5, 5, 0.001],
            visualFramePosition=[0, 0, -0.001],
            rgbaColor=[0.93, 0.9, 0.82, 1],
        )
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
        self.friction = WheelFriction(
            physics.friction, physics.robot.support_masses, gz, cfg.physics_dt
        )
        self.tactile = TactileArray(self.tactile_params, physics.robot)
        g = physics.gravity_vector
        gravity_force = np.zeros((5, 2))
        gravity_force[:, 0] = physics.robot.support_masses * g[0]
        gravity_force[:, 1] = physics.robot.support_masses * g[1]
        robot = self.robot
        fr = physics.friction
        tp = self.tactile_params
        self.kernel = snake._core.PlanarSnakeKernel(
            joint_offset=robot.joint_offsets,
            com_offset=robot.com_offsets,
            body_link=robot.body_revolute,
            joints_per_link=robot.joints_per_link,
            joint_stiffness=physics.robot.joint_stiffness,
            joint_damping=physics.robot.joint_damping,
            normal_force=self.friction.normal,
            stick=self.friction.stick,
            wheel_mu=fr.wheel_mu,
            backward_mu=fr.effective_backward_mu,
            ground_mu=fr.ground_mu,
            body_force=gravity_force,
            field_body=self.tactile.field_body,
            field_xy=self.tactile.field_xy,
            field_side=self.tactile.field_side,
            field_sensor=self.tactile.field_sensor,
            field_radius=tp.radius,
            field_stiffness=tp.stiffness,
            obstacle_radius=self.obstacles.radius,
            bend_limit=physics.robot.bend_limit,
            limit_stiffness=physics.robot.limit_stiffness,
            field_mu=physics.robot.scale_friction,
        )
        half = 0.5 * float(physics.robot.body_lengths.max())
        # a cylinder can touch a field only if its axis is this close to a body COM
        # (plus the distance the robot can travel in one control step at < 1 m/s)
        self._reach = (
            np.hypot(half + self.tactile_params.spacing, physics.robot.body_width / 2)
            + self.tactile_params.radius
            + self.obstacles.radius
            + cfg.control_dt * 1.0
        )
        self._sync(find_obstacles=True)
        import pybullet

        self._step_physics = functools.partial(pybullet.stepSimulation, physicsClientId=pb._client)
        self.time = 0.0
        self.last_moments = np.zeros(N_LINKS)

    def _sync(self, find_obstacles: bool = False) -> None:
        """Kinematics and tactile readings of the current PyBullet state.

        ``find_obstacles``: select the candidate cylinders from this pose first (else the
        set chosen at the start of the control step is kept).
        """
        kernel = self.kernel
        kernel.update(self.robot.get_all_joint_states())
        self.robot.set_state(kernel)
        if find_obstacles:
            kernel.set_obstacles(self.obstacles.near(self.robot.state.pos, self._reach))
        kernel.compute_readings()
        self.tactile.readings.reshape(-1)[:] = kernel.readings

    def settle(self, seconds: float) -> None:
        """Let the robot come to rest for ``seconds`` [s] with every chamber vented.

        The physics runs as in :meth:`step` with zero actuation (the valves vent the
        chambers); the clock then restarts at 0, so a task starts from the settled pose.
        """
        if not (np.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"settle time must be finite and >= 0 s, got {seconds}")
        vented = np.zeros(N_LINKS)
        for _ in range(round(seconds / self.config.control_dt)):
            self.step(vented)
        self.time = 0.0

    def touching(self) -> bool:
        """Whether the robot touches a can now: a tactile field or any collision shape."""
        if self.tactile.readings.any():
            return True
        if not self.obstacles.ids:
            return False
        return len(self.client.getContactPoints(bodyA=self.robot.body_id)) > 0

    def step(self, psi: np.ndarray, external: np.ndarray | None = None) -> None:
        """Advance one control step with CPG actuation ``psi`` (n_links,) held constant.

        Per physics step: one ``getJointStates`` of all joints, the compiled kernel
        (forward kinematics, wheels, tactile fields against the cylinders near the
        robot at the start of the control step, pneumatic moment, stiffness and
        damping -> generalized forces), one ``setJointMotorControlArray`` and
        ``stepSimulation``.

        Parameters
        ----------
        psi : ndarray, shape (4,)
            CPG actuation of L1..L4.
        external : ndarray, shape (5, 2), optional
            Extra forces on B1..B5 [N] held over the step (scripted pushes in tests
            and experiments).
        """
        cfg = self.config
        robot = self.robot
        kernel = self.kernel
        moments = self.pneumatics.advance(psi, cfg.physics_dt, cfg.physics_substeps)
        kernel.set_moment_schedule(moments)
        kernel.set_external(external)
        kernel.set_obstacles(self.obstacles.near(robot.state.pos, self._reach))
        get_states = robot.get_all_joint_states
        set_torques = robot.set_all_torques
        torques = kernel.torques
        step_physics = self._step_physics
        for k in range(cfg.physics_substeps):
            set_torques(forces=torques(get_states(), k))
            step_physics()
        self.last_moments = moments[-1]
        self._sync()  # state and readings of the final pose
        self.time += cfg.control_dt
