"""The rewards of the snake tasks: the paper's shared reward and a task reward.

``kind="paper"`` is the paper's (Sec. "Design of the shared reward function"),
``R = w1 R_goal + w2 R_att`` with

* ``R_goal = cos(theta_g) * sum_{k=0..i} (1 / l_k) 1(rho_g < l_k)``, the terminal
  reward of reaching the accepting circle; ``l_k`` are the accepting radii of the
  task levels 0..i (the curriculum), ``theta_g`` the deviation between the
  locomotion direction and the goal direction, ``rho_g`` the head-goal distance;
* ``R_att = v . F_att(p)`` with ``F_att(p) = -k_att (p - p_g)``, the power of the
  attracting potential field along the robot's velocity.

``R_goal`` is paid only at the step that reaches the current level's accepting
circle (``rho_g < l_i``), as the paper calls it a termination reward.

``kind="task"`` measures the task: a terminal reward when a goal ends (``success_reward``
on success, ``failure_reward`` on a jam, moving away, a goal timeout or a divergence) plus
the potential-based shaping ``F = gamma Phi(s') - Phi(s)`` of Ng, Harada and Russell
(ICML 1999, "Policy invariance under reward transformations") in place of ``R_att``, with
the potential

``Phi(s) = (rho_0 - rho_g(s)) / rho_0``

the fraction of the goal's start distance ``rho_0`` covered, and ``Phi = 0`` in the state
where a goal ends (the theorem's absorbing state). Over a goal the shaping then sums, with
discount ``gamma``, to ``-Phi(s_0) = 0``: it changes no policy's value, it only tells the
learner early which way is progress. ``gamma`` must be the learner's discount (the training
recipes set it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake.envs.curriculum import CURRICULUM

#: Accepting radii [m] of the curriculum levels (:data:`snake.envs.curriculum.CURRICULUM`).
CURRICULUM_RADII = tuple(level.radius for level in CURRICULUM)
#: Values of ``RewardConfig.kind``.
REWARD_KINDS = ("paper", "task")


@dataclass
class RewardConfig:
    """Weights and constants of the reward.

    Attributes
    ----------
    kind : {"paper", "task"}
        The paper's reward or the task reward (module docstring).
    w_goal, w_att : float
        Weights w1, w2 [-] of the paper's reward.
    k_att : float
        Strength of the attracting field [1/s] (F_att in m/s^2 per m, so that
        ``R_att`` has units m^2/s^3 scaled by 1).
    radii : tuple of float
        Accepting radii l_0..l_n of the task levels [m].
    level : int
        Current task level i; the accepting radius of the task is ``radii[level]``.
    success_reward, failure_reward : float
        Task reward when a goal is reached / fails [-].
    gamma : float
        Discount of the shaping term ``gamma Phi(s') - Phi(s)``: the learner's.
    """

    kind: str = "paper"
    w_goal: float = 1.0
    w_att: float = 5.0
    k_att: float = 1.0
    radii: tuple[float, ...] = CURRICULUM_RADII
    level: int = 0
    success_reward: float = 1.0
    failure_reward: float = -1.0
    gamma: float = 0.99

    def __post_init__(self) -> None:
        if self.kind not in REWARD_KINDS:
            raise ValueError(f"reward kind must be one of {REWARD_KINDS}, got {self.kind!r}")
        if not 0 < self.gamma <= 1:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma}")
        if not 0 <= self.level < len(self.radii):
            raise ValueError(f"level must be in [0, {len(self.radii)}), got {self.level}")
        if any(r <= 0 for r in self.radii):
            raise ValueError("accepting radii must be > 0")

    @property
    def accept_radius(self) -> float:
        """Accepting radius l_i of the current level [m]."""
        return float(self.radii[self.level])


def attracting_force(p: np.ndarray, goal: np.ndarray, k_att: float) -> np.ndarray:
    """``F_att(p) = -k_att (p - p_g)``, shape (2,)."""
    return -k_att * (np.asarray(p, float) - np.asarray(goal, float))


def goal_reward(theta_g: float, rho_g: float, cfg: RewardConfig) -> float:
    """``R_goal = cos(theta_g) sum_{k<=i} 1(rho_g < l_k) / l_k``; 0 unless the task is reached."""
    if rho_g >= cfg.accept_radius:
        return 0.0
    radii = np.asarray(cfg.radii[: cfg.level + 1])
    return float(np.cos(theta_g) * np.sum((rho_g < radii) / radii))


def attracting_reward(v: np.ndarray, p: np.ndarray, goal: np.ndarray, k_att: float) -> float:
    """``R_att = v . F_att(p)``."""
    return float(np.dot(v, attracting_force(p, goal, k_att)))


def total_reward(
    theta_g: float, rho_g: float, v: np.ndarray, p: np.ndarray, goal: np.ndarray, cfg: RewardConfig
) -> tuple[float, float, float]:
    """``(R, R_goal, R_att)`` with ``R = w1 R_goal + w2 R_att``."""
    r_goal = goal_reward(theta_g, rho_g, cfg)
    r_att = attracting_reward(v, p, goal, cfg.k_att)
    return cfg.w_goal * r_goal + cfg.w_att * r_att, r_goal, r_att


def potential(rho_g: float, rho_0: float) -> float:
    """``Phi = (rho_0 - rho_g) / rho_0``: the fraction of the start distance covered [-]."""
    return (rho_0 - rho_g) / max(rho_0, 1e-9)


def shaping(phi: float, phi_next: float, gamma: float) -> float:
    """Potential-based shaping ``F = gamma Phi(s') - Phi(s)`` (Ng, Harada, Russell 1999)."""
    return gamma * phi_next - phi
