"""Base class of the snake Gymnasium environments.

One environment = one PyBullet client (DIRECT; GUI, PyBullet's interactive viewer, with
``gui=True`` -- there is no ``render_mode="human"``, the only render mode is
``"rgb_array"``), one :class:`snake.sim.SnakeSimulator` and one CPG network of the
compiled core. A control step (``config.sim.control_dt``) is: decode the action into a
tonic action, frequency ratio ``K_f`` and sensory feedback ``p_e, p_f`` ->
:class:`snake.actuation.Actuator` (tonic map, feedback gain, one CPG step,
``psi = a_psi z``; the robot host runs the same code) -> chambers and physics -> task
bookkeeping.

Subclasses fill the hooks, in the style of gym-pybullet-drones:
``_action_space``, ``_observation_space``, ``_build_task``, ``_sample_goal``,
``_preprocess_action``, ``_compute_obs``, ``_compute_reward``,
``_compute_terminated``, ``_compute_truncated``, ``_compute_info``.

Task rules (paper Sec. "Simulated Training and Evaluation"): the goal is
resampled when the head enters the accepting circle; the task fails and the
goal is resampled (or, with ``failure="terminate"``, the episode ends) when the
robot is jammed among the cans for 900 ms (moved < 1 cm while touching one) or when
its velocity towards the goal stays negative for 7.2 s (the paper's 360 control steps of
20 ms; both rules are times, whatever the control rate).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
from dataclasses import dataclass, field

import gymnasium
import numpy as np

import snake
from snake.actuation import COUPLINGS, ActuationConfig, Actuator
from snake.envs.reward import RewardConfig, potential, shaping, total_reward
from snake.observation import C1_HIGH, C1_LOW, HeadingErrorRate, c1_vector, chain_goal_state
from snake.sim.randomization import DomainRandomization, PhysicsParams
from snake.sim.sensors import TactileParams
from snake.sim.simulator import SimConfig, SnakeSimulator
from snake.tactile.contact_signals import CONTACT_OFF_FORCE, CONTACT_ON_FORCE, ContactSignals

log = logging.getLogger(__name__)

#: Values of ``EnvConfig.regulator_trigger`` (see :func:`snake.regulator_feedback`).
REGULATOR_TRIGGERS = ("global", "link")
#: Values of ``EnvConfig.regulator_action`` (``mapping`` of :func:`snake.regulator_feedback`).
REGULATOR_ACTIONS = ("paper", "independent")
#: What a jam or moving-away failure does: a new goal, or the end of the episode.
FAILURE_RULES = ("resample", "terminate")


@dataclass
class EnvConfig:
    """Settings shared by the snake environments.

    Attributes
    ----------
    feedback : {"af", "mpf", "none"}
        Form of the sensory feedback in the Matsuoka oscillator.
    coupling : {"head_leading", "core"}
        Inter-oscillator coupling. ``"core"`` is :func:`snake.default_coupling`
        (W[i, i-1] = w_desc = 8.8669): its wave travels from the tail to the head,
        and the one-way wheels then block the robot (measured in
        ``tests/python/test_sim_physics.py``). ``"head_leading"`` is
        :func:`snake.head_leading_coupling` (its transpose: the strong weight from the
        tail-side neighbour), which gives the head-to-tail wave of forward serpentine
        locomotion.
    c : float
        Free-response tonic input of the CPG (paper: 0.2 or 0.5).
    u_max : float
        Tonic input scale: u_e = u_max sigmoid(alpha), u_f = u_max sigmoid(-alpha).
    alpha_scale : float
        alpha = alpha_scale * action (actions in [-1, 1]).
    options : tuple of float
        The K_f values selectable as options.
    force_gain : float
        Gain ``a`` of :func:`snake.normalize_force` [1/N].
    contact_on_force, contact_off_force : float
        Thresholds of the tactile contact gate [N] (:class:`snake.ContactGate`): a sensor
        touches from ``contact_on_force`` until its force falls below
        ``contact_off_force``, else it reads 0 before the normalization.
    contact_eps : float
        Event-trigger threshold on the norm of the 12 normalized readings.
    regulator_scale : float
        R2 action a = regulator_scale * action before :func:`snake.decode_regulator_action`.
    regulator_action : {"paper", "independent"}
        How R2's action becomes p (``mapping`` of :func:`snake.decode_regulator_action`):
        ``"paper"``, 4 values, ``p_e = sigmoid(a)``, ``p_f = 1 - p_e`` (every triggered link
        bends); ``"independent"``, 8 values ``[a_e (4), a_f (4)]``, ``p = clip(a, 0, 1)`` per
        side (no feedback, the reflex and graded bends all in range).
    regulator_trigger : {"global", "link"}
        Where R2's decoded action reaches the CPG (:func:`snake.regulator_feedback`):
        ``"global"`` (the paper) on every link while the 12 readings' norm exceeds
        ``contact_eps``; ``"link"`` on link i only while the readings of the bodies in its
        reflex set D_i do, else p_i = 0 (the local reflex's locality).
    feedback_gain : float
        The CPG receives ``feedback_gain * p`` (p from the reflex or R2's decoder, in
        [0, 1]); 1 is the paper's equations.
    jam_time, jam_distance : float
        Jammed = COM moved less than ``jam_distance`` [m] during ``jam_time`` [s] while
        the robot touched a can at some time in that window
        (:meth:`snake.sim.SnakeSimulator.touching`). Without the contact condition a
        robot starting from rest or oscillating in place in free space counted as jammed;
        the paper's rule is about being stuck among obstacles.
    jam_grace : float
        No jam failure before this simulated time after ``reset`` [s] (the robot starting
        from rest moves < 1 cm per 0.9 s for ~2-3 s); 0 = checked from the start.
    backward_time : float
        Failure after this long [s] with negative velocity towards the goal in every
        control step (7.2 s: the paper's 360 steps of 20 ms); counted as
        ``round(backward_time / sim.control_dt)`` consecutive steps.
    backward_steps : int, optional
        Records written before the rule was a time (old ``env_overrides``): the same rule in
        control steps of ``sim.control_dt``, converted to ``backward_time`` on construction
        (then None). Give either, not both.
    goal_timeout : float
        Failure ``"timeout"`` when a goal is still open after this long [s]; ``inf``
        (default): no such rule (the episode's step limit ends it instead).
    failure : {"resample", "terminate"}
    """

    feedback: str = "af"
    coupling: str = "head_leading"
    c: float = 0.5
    u_max: float = 2.0
    alpha_scale: float = 4.0
    options: tuple[float, ...] = (0.5, 0.75, 1.0, 1.25, 1.5)
    force_gain: float = 4.0
    contact_on_force: float = CONTACT_ON_FORCE
    contact_off_force: float = CONTACT_OFF_FORCE
    contact_eps: float = 0.05
    regulator_scale: float = 6.0
    regulator_trigger: str = "global"
    regulator_action: str = "paper"
    feedback_gain: float = 1.0
    jam_time: float = 0.9
    jam_distance: float = 0.01
    jam_grace: float = 0.0  # hook for snake.learning (controllers issue)
    backward_time: float = 7.2
    backward_steps: int | None = None
    goal_timeout: float = math.inf
    failure: str = "resample"
    reward: RewardConfig = field(default_factory=RewardConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    tactile: TactileParams = field(default_factory=TactileParams)
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    randomization: DomainRandomization | None = field(default_factory=DomainRandomization)
    render_size: tuple[int, int] = (320, 240)

    def __post_init__(self) -> None:
        if self.coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {self.coupling!r}")
        if self.failure not in FAILURE_RULES:
            raise ValueError(f"failure must be 'resample' or 'terminate', got {self.failure!r}")
        if not self.options:
            raise ValueError("at least one K_f option is needed")
        if self.regulator_trigger not in REGULATOR_TRIGGERS:
            raise ValueError(f"regulator_trigger must be one of {REGULATOR_TRIGGERS}, "
                             f"got {self.regulator_trigger!r}")
        if self.regulator_action not in REGULATOR_ACTIONS:
            raise ValueError(f"regulator_action must be one of {REGULATOR_ACTIONS}, "
                             f"got {self.regulator_action!r}")
        if not (np.isfinite(self.contact_off_force)
                and 0 <= self.contact_off_force <= self.contact_on_force < np.inf):
            raise ValueError("need 0 <= contact_off_force <= contact_on_force (finite), got "
                             f"{self.contact_off_force}, {self.contact_on_force}")
        if not (np.isfinite(self.feedback_gain) and self.feedback_gain >= 0):
            raise ValueError(f"feedback_gain must be finite and >= 0, got {self.feedback_gain}")
        if self.backward_steps is not None:
            if self.backward_time != EnvConfig.backward_time:
                raise ValueError("give backward_time [s] or the old backward_steps, not both")
            if not self.backward_steps >= 1:
                raise ValueError(f"backward_steps must be >= 1, got {self.backward_steps}")
            self.backward_time = float(self.backward_steps) * self.sim.control_dt
            self.backward_steps = None
        if not self.backward_time > 0:
            raise ValueError(f"backward_time must be > 0 s, got {self.backward_time}")
        if not self.goal_timeout > 0:
            raise ValueError(f"goal_timeout must be > 0 s (inf: none), got {self.goal_timeout}")


def observation_box(extra_low, extra_high) -> gymnasium.spaces.Box:
    """Box of [dynamic state (4), curvatures (4), *extra], float32.

    C1's 8 bounds are :data:`snake.observation.C1_LOW` and ``C1_HIGH``.
    """
    low = np.concatenate([C1_LOW, extra_low])
    high = np.concatenate([C1_HIGH, extra_high])
    return gymnasium.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


class SnakeEnv(gymnasium.Env):
    """Common machinery; see the module docstring for the hooks.

    Parameters
    ----------
    config : EnvConfig, optional
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns a top-down image.
    gui : bool
        Open PyBullet's interactive viewer (needs a display). Not a Gymnasium
        render mode, so that ``check_env`` never opens windows.
    **overrides
        Replace fields of ``config`` (e.g. ``feedback="mpf"``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012 (gymnasium API)

    def __init__(
        self,
        config: EnvConfig | None = None,
        render_mode: str | None = None,
        gui: bool = False,
        **overrides,
    ):
        config = config or self.default_config()
        if overrides:
            config = dataclasses.replace(config, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}")
        self.config = config
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / config.sim.control_dt)}
        self.gui = gui
        self.sim = SnakeSimulator(config.sim, config.tactile, gui=gui)
        self.actuator = Actuator(ActuationConfig(
            feedback=config.feedback, coupling=config.coupling, c=config.c, u_max=config.u_max,
            alpha_scale=config.alpha_scale, feedback_gain=config.feedback_gain,
            psi_full=config.physics.pneumatics.psi_full))
        self.cpg = self.actuator.cpg
        self._theta_rate = HeadingErrorRate()
        self.contact_signals = ContactSignals(config.force_gain, config.contact_on_force,
                                              config.contact_off_force)
        self.action_space = self._action_space()
        self.observation_space = self._observation_space()
        self.goal = np.zeros(2)

    # ---------------------------------------------------------------- hooks
    @classmethod
    def default_config(cls) -> EnvConfig:
        """Configuration used when none is given."""
        return EnvConfig()

    def _action_space(self) -> gymnasium.Space:
        raise NotImplementedError

    def _observation_space(self) -> gymnasium.Space:
        raise NotImplementedError

    def _build_task(self, rng: np.random.Generator):
        """Return ``(obstacles (M, 2), head_xy (2,), heading, joint_angles | None, goal (2,))``."""
        raise NotImplementedError

    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        """Next goal after a success or failure, shape (2,)."""
        raise NotImplementedError

    def _preprocess_action(self, action):
        """Return ``(tonic (4,) in [-1, 1], kf, p_e (4,) | None, p_f (4,) | None)``."""
        raise NotImplementedError

    def _compute_obs(self) -> np.ndarray:
        raise NotImplementedError

    def _compute_reward(self) -> float:
        """The step's reward before the task rules run (the goal is still this step's).

        ``"paper"``: ``w1 R_goal + w2 R_att``. ``"task"``: the shaping term
        ``gamma Phi(s') - Phi(s)``; :meth:`_terminal_reward` adds the rest once the rules ran.
        """
        cfg = self.config.reward
        if cfg.kind == "task":
            phi_next = potential(self.rho_g, self._rho_start)
            self._r_att = shaping(self._phi, phi_next, cfg.gamma)
            self._r_goal = 0.0
            self._phi = phi_next
            return self._r_att
        r, self._r_goal, self._r_att = total_reward(
            self.theta_g, self.rho_g, self.com_vel, self.head, self.goal, cfg
        )
        return r

    def _terminal_reward(self, goal_ended: bool) -> float:
        """Task reward of a goal that ended this step (success, failure or divergence).

        The goal's end is the shaping's absorbing state (Phi = 0): the step's shaping
        ``gamma Phi(s')`` is taken back, so the step pays ``-Phi(s) + terminal``.
        """
        cfg = self.config.reward
        if cfg.kind != "task" or not goal_ended:
            return 0.0
        terminal = cfg.success_reward if self._success else cfg.failure_reward
        self._r_goal = terminal
        self._r_att -= cfg.gamma * self._phi_end
        return terminal - cfg.gamma * self._phi_end

    def _compute_terminated(self) -> bool:
        return self._diverged or (self.config.failure == "terminate" and self._failure is not None)

    def _compute_truncated(self) -> bool:
        return False

    def _compute_info(self) -> dict:
        return {
            "time": self.sim.time,
            "goal": self.goal.copy(),
            "distance": self.rho_g,
            "heading_error": self.theta_g,
            "goal_speed": self.v_g,
            "com": self.com_pos.copy(),
            "success": self._success,
            "failure": self._failure,
            "n_success": self.n_success,
            "n_failure": self.n_failure,
            "r_goal": self._r_goal,
            "r_att": self._r_att,
            "contact": self.contact.copy(),
            "sensor_forces": self.sim.tactile.readings.reshape(-1).copy(),
            "pressure": self.sim.pneumatics.pressure.copy(),
            "cpg_output": self.z.copy(),
            "kf": self.kf,
        }

    # ------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        cfg = self.config
        physics = cfg.randomization.sample(rng, cfg.physics) if cfg.randomization else cfg.physics
        obstacles, head_xy, heading, joints, goal = self._build_task(rng)
        self.sim.reset(physics, obstacles, head_xy, heading, joints)
        self.actuator.reset()
        self.contact_signals.reset()
        self.goal = np.asarray(goal, float)
        self.z = np.zeros(snake.NUM_LINKS)
        self.prev_alpha = np.zeros(snake.NUM_LINKS)
        self.prev_option = float(cfg.options[len(cfg.options) // 2])
        self.kf = self.prev_option
        self.prev_termination = 0.0
        self.n_success = 0
        self.n_failure = 0
        self._r_goal = 0.0
        self._r_att = 0.0
        self._success = False
        self._failure = None
        self._diverged = False
        self._goal_marker = None
        self._update_kinematics(first=True)
        self._start_goal()
        if self.gui:
            self._draw_goal()
        return self._compute_obs(), self._compute_info()

    def step(self, action):
        tonic, kf, p_e, p_f = self._preprocess_action(action)
        self.kf = float(kf)
        psi = self.actuator.step(self.config.sim.control_dt, tonic, kf, p_e, p_f)
        self.z = self.actuator.z
        self.sim.step(psi)
        self._update_kinematics()
        reward = self._compute_reward()
        self._phi_end = self._phi
        self._update_task()
        terminated = self._compute_terminated()
        reward += self._terminal_reward(self._success or self._failure is not None
                                        or self._diverged)
        truncated = self._compute_truncated()
        obs = self._compute_obs()
        info = self._compute_info()
        if self.gui:
            self._draw_goal()
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.render_frame()

    def render_frame(self, goal: np.ndarray | None = None) -> np.ndarray:
        """Top-down RGB image (``config.render_size``) with the goal marker at ``goal``.

        ``goal`` defaults to the current goal; a viewer passes the goal of a trial that has
        just ended (the env has already drawn the next one). Any render mode.
        """
        from snake.envs.rendering import render_top_down

        current = self.goal
        if goal is not None:
            self.goal = np.asarray(goal, float)
        try:
            self._draw_goal()
            return render_top_down(self.sim, self.goal, *self.config.render_size)
        finally:
            self.goal = current
            if self.gui:
                self._draw_goal()

    def close(self) -> None:
        if getattr(self, "sim", None) is not None:
            self.sim.close()
            self.sim = None

    # -------------------------------------------------------------- helpers
    def _update_kinematics(self, first: bool = False) -> None:
        st = self.sim.robot.state
        self.head = st.pos[0].copy()
        self.com_pos, self.com_vel = self.sim.robot.com()
        self.heading, dyn = chain_goal_state(self.head, st.vel[0], self.com_pos, self.com_vel,
                                             self.goal)
        self.rho_g, self.v_g, self.theta_g = float(dyn[0]), float(dyn[1]), float(dyn[2])
        if first:
            self._theta_rate.reset()
        self.theta_rate = self._theta_rate.update(self.theta_g, self.config.sim.control_dt)
        self.sigma_left, self.sigma_right, self.contact = self.contact_signals(
            self.sim.tactile.left, self.sim.tactile.right)
        if not (np.isfinite(st.pos).all() and (np.abs(st.vel) < 5.0).all()):
            log.warning("simulation diverged at t=%.2f s", self.sim.time)
            self._diverged = True

    def _start_goal(self) -> None:
        n_jam = max(1, round(self.config.jam_time / self.config.sim.control_dt))
        self._com_history = collections.deque([self.com_pos.copy()], maxlen=n_jam + 1)
        # control steps since the robot last touched a can (inf: not in this goal's window)
        self._since_touch = 0 if self.sim.touching() else math.inf
        self._backward = 0
        self._goal_start = self.sim.time
        # the task reward's potential: 0 at the goal's start (Phi = covered fraction)
        self._rho_start = self.rho_g
        self._phi = 0.0

    def _update_task(self) -> None:
        cfg = self.config
        self._success = self.rho_g < cfg.reward.accept_radius
        self._failure = None
        hist = self._com_history
        hist.append(self.com_pos.copy())
        self._since_touch = 0 if self.sim.touching() else self._since_touch + 1
        if (len(hist) == hist.maxlen and np.hypot(*(hist[-1] - hist[0])) < cfg.jam_distance
                and self.sim.time >= cfg.jam_grace and self._since_touch < hist.maxlen):
            self._failure = "jammed"
        self._backward = self._backward + 1 if self.v_g < 0 else 0
        if self._backward >= max(1, round(cfg.backward_time / cfg.sim.control_dt)):
            self._failure = "backward"
        if not self._success and self.sim.time - self._goal_start >= cfg.goal_timeout - 1e-9:
            self._failure = self._failure or "timeout"
        if self._success:
            self.n_success += 1
        elif self._failure is not None:
            self.n_failure += 1
        if self._success or (self._failure is not None and cfg.failure == "resample"):
            self.goal = np.asarray(self._sample_goal(self.np_random), float)
            self._update_kinematics(first=True)
            self._start_goal()

    def c1_observation(self) -> np.ndarray:
        """C1's 8 states (:func:`snake.observation.c1_vector`), float64 (8,)."""
        return c1_vector(
            [self.rho_g, self.v_g, self.theta_g, self.theta_rate], self.sim.robot.curvatures()
        )

    def _draw_goal(self) -> None:
        pb = self.sim.client
        pos = [float(self.goal[0]), float(self.goal[1]), 0.01]
        if self._goal_marker is None:
            vis = pb.createVisualShape(
                pb.GEOM_CYLINDER,
                radius=self.config.reward.accept_radius,
                length=0.002,
                rgbaColor=[0.1, 0.8, 0.2, 0.5],
            )
            self._goal_marker = pb.createMultiBody(0.0, -1, vis, pos)
        else:
            pb.resetBasePositionAndOrientation(self._goal_marker, pos, [0, 0, 0, 1])
