"""``snake/ContactMaze-v0``: goal reaching through the random 6 x 5 maze (R2's task).

The goal is 1.5 m from the head, the initial heading deviates U(0, 60) deg
(random side) from the goal direction, and the maze lies between start and goal
(:func:`snake.sim.world.maze_layout`). New goals after a success or failure use
the same rule from the current pose, in the same maze.

Observation (19, float32), the paper's zeta:
``zeta_1:4 = [rho_g, v_g, theta_g, d theta_g/dt]``, ``zeta_5:8`` link curvatures
[rad/m], ``zeta_9:14`` = previous tonic action (4), previous K_f and the option
termination probability, ``zeta_15:19`` = contact vector N (normalized, N > 0 =
left contact).

``feedback_owner`` selects who sets the CPG's sensory feedback p:

* ``"regulator"`` (AF-/MPF-learning): the agent is R2, action ``Box(-1, 1, (n,))`` with
  n = 4 (``regulator_action="paper"``) or 8 (``"independent"``: ``[e (4), f (4)]``),
  ``a = regulator_scale * action`` is decoded by :func:`snake.regulator_feedback` and
  applied only where the event trigger fires (``regulator_trigger``: every link while any
  sensor touches, the paper's rule, or per link; else p = 0); the tonic inputs come from
  ``tonic_policy`` (a frozen C1; default :class:`HeadingTonicPolicy`). ``info["action_used"]``
  (n, bool) says which of the step's actions the trigger applied (:func:`snake.regulator_gate`;
  both sides of a triggered link for ``"independent"``, p = 0 included).
* ``"local"`` (AF-/MPF-local): p from :func:`snake.local_reflex` of N; the agent owns
  the tonic inputs (action as GoalTracking plus ``"termination"``).
* ``"none"`` (C1+): p = 0; the agent owns the tonic inputs.

``feedback`` ("af" / "mpf" / "none") is the form of the oscillator.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import gymnasium
import numpy as np
from gymnasium import spaces

import snake
from snake.envs.base import EnvConfig, SnakeEnv, observation_box
from snake.envs.reward import RewardConfig
from snake.envs.tonic import HeadingTonicPolicy
from snake.observation import r2_vector
from snake.sim.robot import N_LINKS
from snake.sim.world import (
    ESCAPE_POCKET_CANS,
    EscapeSpec,
    MazeSpec,
    escape_layout,
    maze_layout,
    waypoints,
)

FEEDBACK_OWNERS = ("regulator", "local", "none")
#: Fixed feedback behaviours of ``feedback_owner="local"`` (``feedback_rule``).
FEEDBACK_RULES = ("reflex", "mirrored", "hold")
WAYPOINT_TASKS = ("square", "triangle")
TASKS = ("maze", "escape", *WAYPOINT_TASKS)


class ContactMazeEnv(SnakeEnv):
    """Contact-aware goal reaching in the random maze.

    Parameters
    ----------
    config : EnvConfig, optional
    render_mode : str, optional
    gui : bool
        Open PyBullet's viewer.
    feedback_owner : {"regulator", "local", "none"}
    tonic_policy : callable, optional
        ``f(c1_obs (13,)) -> (action (4,), option index, termination prob)``; used
        with ``feedback_owner="regulator"``.
    maze : MazeSpec, optional
    task : {"maze", "escape", "square", "triangle"}
        ``"maze"``: the random 6 x 5 maze (training). ``"escape"``: the escape pocket of
        :func:`snake.sim.world.escape_layout`, the robot starting bent inside it; the
        episode ends when the goal is reached. ``"square"`` / ``"triangle"``: obstacle-free
        waypoint sequences of :func:`snake.sim.world.waypoints` (side ``waypoint_size``);
        the robot starts on the first corner and the goal advances to the next corner on
        every success; the episode ends after the last one.
    escape : EscapeSpec, optional
    waypoint_size : float
        Side of the waypoint figure [m].
    one_goal : bool
        An episode is one goal (the evaluation's trial): it ends at the goal's success or
        failure, and every reset draws a fresh obstacle field (R2's and C1+'s training
        episodes). False: goals are resampled from the current pose in the same maze.
    pocket_share : float
        Task ``"maze"``: the probability that a reset builds the escape pocket of
        :func:`snake.sim.world.escape_layout` (robot bent inside it, goal beyond its exit)
        instead of the maze; 0 draws no extra random number, so the mazes of a seed stay.
    feedback_rule : {"reflex", "mirrored", "hold"}
        ``feedback_owner="local"``: p of :func:`snake.local_reflex`; the same with p_e and
        p_f swapped (bending towards the touch); or the reflex's p of each link latched
        when its touch begins and held until it ends.
    **overrides
        Fields of :class:`EnvConfig`.
    """

    def __init__(
        self,
        config: EnvConfig | None = None,
        render_mode: str | None = None,
        gui: bool = False,
        feedback_owner: str = "regulator",
        tonic_policy: Callable | None = None,
        maze: MazeSpec | None = None,
        task: str = "maze",
        escape: EscapeSpec | None = None,
        waypoint_size: float = 1.0,
        one_goal: bool = False,
        pocket_share: float = 0.0,
        feedback_rule: str = "reflex",
        **overrides,
    ):
        if feedback_owner not in FEEDBACK_OWNERS:
            raise ValueError(f"feedback_owner must be one of {FEEDBACK_OWNERS}")
        if task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {task!r}")
        if not waypoint_size > 0:
            raise ValueError(f"waypoint_size must be > 0 m, got {waypoint_size}")
        if not 0.0 <= pocket_share <= 1.0:
            raise ValueError(f"pocket_share must be in [0, 1], got {pocket_share}")
        if feedback_rule not in FEEDBACK_RULES:
            raise ValueError(f"feedback_rule must be one of {FEEDBACK_RULES}, "
                             f"got {feedback_rule!r}")
        self.one_goal = bool(one_goal)
        self.pocket_share = float(pocket_share)
        self.feedback_rule = feedback_rule
        self._held_p = (np.zeros(4), np.zeros(4))
        self.task = task
        self.escape = escape or EscapeSpec()
        self.waypoint_size = float(waypoint_size)
        self.waypoints = np.zeros((0, 2))
        self.waypoint_index = 0
        self.escape_exit = np.zeros(2)
        self.pocket_center = np.zeros(2)
        self.pocket_radius = 0.0
        self.feedback_owner = feedback_owner
        self.tonic_policy = tonic_policy or HeadingTonicPolicy()
        self.maze = maze or MazeSpec()
        super().__init__(config, render_mode, gui, **overrides)
        self.feedback_p = (np.zeros(4), np.zeros(4))
        self.action_used = np.zeros(self.action_space.shape if feedback_owner == "regulator"
                                    else 0, dtype=bool)

    @classmethod
    def default_config(cls) -> EnvConfig:
        # accepting radius 0.15 m: the curriculum level at which C1 handles +-45 deg turns
        return EnvConfig(reward=RewardConfig(level=6))

    def _action_space(self) -> gymnasium.Space:
        if self.feedback_owner == "regulator":
            n = snake.regulator_action_size(self.config.regulator_action)
            return spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        return spaces.Dict(
            {
                "tonic": spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32),
                "option": spaces.Discrete(len(self.config.options)),
                "termination": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
            }
        )

    def _observation_space(self) -> gymnasium.Space:
        # N_1 sums two pairs (|N_1| < 2), N_2..5 are differences of two sigmas (< 1)
        k_max = max(self.config.options)
        return observation_box(
            np.r_[np.full(4, -1.0), 0.0, 0.0, -2.0, np.full(4, -1.0)],
            np.r_[np.full(4, 1.0), k_max, 1.0, 2.0, np.full(4, 1.0)],
        )

    def _goal_from(self, rng, head, heading) -> np.ndarray:
        lo, hi = self.maze.heading_deviation
        dev = rng.uniform(lo, hi) * (1.0 if rng.uniform() < 0.5 else -1.0)
        ang = heading + dev
        return head + self.maze.goal_distance * np.array([np.cos(ang), np.sin(ang)])

    def _build_task(self, rng):
        if self.task == "escape":
            return self._build_escape(rng)
        if self.task in WAYPOINT_TASKS:
            heading = rng.uniform(-np.pi, np.pi)
            self.waypoints = waypoints(
                self.task, center=np.zeros(2), size=self.waypoint_size, heading=heading
            )
            self.waypoint_index = 1
            # start on the first corner, facing the second one
            start, nxt = self.waypoints[0], self.waypoints[1]
            head_heading = float(np.arctan2(*(nxt - start)[::-1]))
            return np.zeros((0, 2)), start, head_heading, None, nxt
        if self.pocket_share > 0 and rng.uniform() < self.pocket_share:
            return self._build_escape(rng)
        heading = rng.uniform(-np.pi, np.pi)
        head = np.zeros(2)
        goal = self._goal_from(rng, head, heading)
        obstacles = maze_layout(rng, head, goal, self.maze)
        return obstacles, head, heading, None, goal

    def _build_escape(self, rng):
        """The robot bent to its left inside the escape pocket (:func:`escape_layout`).

        The bent robot first settles in free space with its valves vented
        (``escape.settle_s``), then the pocket is built around the settled pose, where the
        robot starts at rest with each touching sensor pressed by ``escape.touch_force``.
        """
        heading = rng.uniform(-np.pi, np.pi)
        robot = self.config.physics.robot
        joints = np.full(
            N_LINKS * (robot.n_segments + 1), self.escape.bend / (robot.n_segments + 1)
        )
        self.sim.reset(self.config.physics, np.zeros((0, 2)), np.zeros(2), heading, joints)
        self.sim.settle(self.escape.settle_s)
        q = np.array([s[0] for s in self.sim.robot.get_all_joint_states()])
        head, heading, joints = q[:2], float(q[2]), q[3:]
        st = self.sim.robot.state
        obstacles, self.escape_exit, goal = escape_layout(
            rng, st.pos.copy(), st.fwd.copy(), robot.body_width, self.escape,
            self.config.tactile)
        pocket = obstacles[:ESCAPE_POCKET_CANS]  # not the outer row that closes its right side
        self.pocket_center = pocket.mean(axis=0)
        self.pocket_radius = float(np.linalg.norm(pocket - self.pocket_center, axis=1).max())
        return obstacles, head, heading, joints, goal

    def _sample_goal(self, rng) -> np.ndarray:
        if self.task == "escape" or self.one_goal:
            return self.goal  # one goal: success ends the episode, a failure retries
        if self.task in WAYPOINT_TASKS:
            if self._success:
                self.waypoint_index += 1
            return self.waypoints[min(self.waypoint_index, len(self.waypoints) - 1)]
        return self._goal_from(rng, self.head, self.heading)

    def _compute_terminated(self) -> bool:
        done = super()._compute_terminated()
        if self.one_goal:
            return done or self._success or self._failure is not None
        if self.task == "escape":
            return done or self.n_success > 0
        if self.task in WAYPOINT_TASKS:
            return done or self.waypoint_index >= len(self.waypoints)
        return done

    def c1_observation(self) -> np.ndarray:
        """What a frozen C1 sees (13,): its 8 states, previous action and K_f."""
        return np.concatenate([super().c1_observation(), self.prev_alpha, [self.prev_option]])

    def _preprocess_action(self, action):
        cfg = self.config
        if self.feedback_owner == "regulator":
            tonic, option, term = self.tonic_policy(self.c1_observation())
            tonic = np.clip(np.asarray(tonic, dtype=float), -1.0, 1.0)
            a = cfg.regulator_scale * np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
            p_e, p_f = snake.regulator_feedback(a, self.sigma_left, self.sigma_right,
                                                cfg.contact_eps, cfg.regulator_trigger,
                                                cfg.regulator_action)
            gate = snake.regulator_gate(self.sigma_left, self.sigma_right, cfg.contact_eps,
                                        cfg.regulator_trigger)
            # each side's action of a triggered link acts, its p = 0 as much as any other
            self.action_used = np.tile(gate, a.size // gate.size)
        else:
            tonic = np.clip(np.asarray(action["tonic"], dtype=float), -1.0, 1.0)
            option = action["option"]
            term = float(np.asarray(action["termination"]).reshape(-1)[0])
            if self.feedback_owner == "local":
                p_e, p_f = self._local_feedback()
            else:
                p_e, p_f = np.zeros(4), np.zeros(4)
        self.prev_alpha = tonic
        self.prev_option = float(cfg.options[_option_index(option, len(cfg.options))])
        self.prev_termination = _termination(term)
        self.feedback_p = (np.asarray(p_e), np.asarray(p_f))
        return tonic, self.prev_option, self.feedback_p[0], self.feedback_p[1]

    def _local_feedback(self) -> tuple[np.ndarray, np.ndarray]:
        """p of ``feedback_rule`` from the contact vector N (``feedback_owner="local"``)."""
        p_e, p_f = (np.asarray(p, float) for p in snake.local_reflex(self.contact))
        if self.feedback_rule == "mirrored":
            return p_f, p_e
        if self.feedback_rule == "hold":
            touching = (p_e + p_f) > 0
            held_e, held_f = self._held_p
            start = touching & ((held_e + held_f) == 0)  # a link's touch begins: latch
            held_e = np.where(touching, np.where(start, p_e, held_e), 0.0)
            held_f = np.where(touching, np.where(start, p_f, held_f), 0.0)
            self._held_p = (held_e, held_f)
            return held_e.copy(), held_f.copy()
        return p_e, p_f

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._held_p = (np.zeros(4), np.zeros(4))
        return super().reset(seed=seed, options=options)

    def _compute_obs(self) -> np.ndarray:
        prev = np.concatenate([self.prev_alpha, [self.prev_option, self.prev_termination]])
        obs = r2_vector(SnakeEnv.c1_observation(self), prev, self.contact)
        sp = self.observation_space
        return np.clip(obs, sp.low, sp.high).astype(np.float32)

    def _compute_info(self) -> dict:
        info = super()._compute_info()
        info["task"] = self.task
        if self.task == "escape":
            # out of the pocket: the head beyond the farthest can centre from its middle
            info["in_pocket"] = bool(
                np.linalg.norm(self.head - self.pocket_center) < self.pocket_radius)
        if self.task in WAYPOINT_TASKS:
            info["waypoint_index"] = self.waypoint_index
        info["feedback_p_e"] = self.feedback_p[0].copy()
        info["feedback_p_f"] = self.feedback_p[1].copy()
        if self.feedback_owner == "regulator":
            info["action_used"] = self.action_used.copy()
        return info


def make_config(**overrides) -> EnvConfig:
    """:meth:`ContactMazeEnv.default_config` with fields replaced."""
    return dataclasses.replace(ContactMazeEnv.default_config(), **overrides)


def _option_index(option, n: int) -> int:
    """The option as an index in [0, n): ValueError otherwise (no wrap-around of -1)."""
    value = float(np.asarray(option).reshape(-1)[0]) if np.size(option) == 1 else np.nan
    if not (np.isfinite(value) and value == int(value) and 0 <= value < n):
        raise ValueError(f"option must be an integer index in [0, {n - 1}], got {option!r}")
    return int(value)


def _termination(term) -> float:
    """A finite termination probability, clipped to its Box [0, 1]."""
    value = float(term)
    if not np.isfinite(value):
        raise ValueError(f"termination must be finite, got {term!r}")
    return min(max(value, 0.0), 1.0)
