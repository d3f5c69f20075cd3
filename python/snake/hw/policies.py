"""Host-side tonic policies: what sets the tonic action and K_f at each host period.

Built in: :class:`OpenLoopGait` (straight gait) and :class:`HeadingController` (the envs'
steering law, :class:`snake.envs.tonic.HeadingTonicPolicy`). The learned controllers of
:mod:`snake.control` run through :class:`LearnedTonicPolicy` (C1, AF-/MPF-local, C1+) and
:class:`LearnedRegulatorPolicy` (AF-/MPF-learning), which rebuild the env observation the
policy was trained on and carry the policy's :class:`~snake.control.settings.ControllerSettings`
(K_f options, tonic map, feedback gain, trigger, control period) to the host loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import snake
from snake.control.controllers import MAZE_SETUP, load_controller
from snake.control.controllers import METHODS as CONTROL_METHODS
from snake.control.settings import ControllerSettings
from snake.envs.tonic import HeadingTonicPolicy
from snake.hw import protocol as p
from snake.observation import clip_c1

__all__ = [
    "LEARNED_METHODS",
    "METHODS",
    "HeadingController",
    "LearnedRegulatorPolicy",
    "LearnedTonicPolicy",
    "Observation",
    "OpenLoopGait",
    "make_policy",
]

#: Built-in policies of :func:`make_policy`.
METHODS = ("heading", "open_loop")
#: snake.control methods usable on the host -> (CPG feedback form, source of p): the
#: controllers' own table (:data:`snake.control.controllers.MAZE_SETUP`).
LEARNED_METHODS = {m: MAZE_SETUP[m] for m in CONTROL_METHODS}
#: K_f of the fallback gait sent while a learned policy has no valid observation.
FALLBACK_KF = 1.0


@dataclass
class Observation:
    """What a tonic policy sees at one host period.

    Attributes
    ----------
    c1 : ndarray, shape (8,) or None
        ``[rho_g, v_g, theta_g, dtheta_g/dt, kappa_1..4]`` (m, m/s, rad, rad/s, rad/m), None
        when no valid observation is available (camera invalid / stale, no camera).
    contact : ndarray, shape (5,)
        Contact vector N.
    source : str
        ``"camera"``, ``"sim"`` or ``"none"``.
    """

    c1: np.ndarray | None
    contact: np.ndarray
    source: str = "none"


class OpenLoopGait:
    """Straight serpentine gait: ``alpha = 0`` on every link, constant ``K_f``.

    Parameters
    ----------
    kf : float
        CPG frequency ratio.
    """

    settings: ControllerSettings | None = None

    def __init__(self, kf: float = 1.0) -> None:
        self.kf = float(kf)

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)``."""
        return np.zeros(p.NUM_LINKS), self.kf


class HeadingController:
    """Steer towards the goal with the envs' law (:class:`snake.envs.tonic.HeadingTonicPolicy`).

    ``alpha_i = clip(-gain theta_g, -1, 1)`` at constant ``K_f``; without a valid
    observation the straight gait.

    Parameters
    ----------
    gain : float
        Steering gain [1/rad].
    kf : float
        CPG frequency ratio.
    """

    settings: ControllerSettings | None = None

    def __init__(self, gain: float = 2.0, kf: float = 1.0) -> None:
        self.law = HeadingTonicPolicy(gain=float(gain))
        self.kf = float(kf)

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)``."""
        if obs.c1 is None or not np.isfinite(obs.c1[2]):
            return np.zeros(p.NUM_LINKS), self.kf
        action, _, _ = self.law(obs.c1)
        return action, self.kf


class _LearnedPolicy:
    """Previous-action state of the env observation, restarted as the env's ``reset`` does."""

    def __init__(self, controller) -> None:
        self.controller = controller
        self.settings: ControllerSettings = controller.settings
        self.kf_options = self.settings.kf_options
        self._active = False
        self._restart()

    def _restart(self) -> None:
        # the env's reset: zero previous action, the middle option's K_f, no termination
        self.prev_alpha = np.zeros(p.NUM_LINKS)
        self.prev_kf = self.settings.initial_kf
        self.prev_term = 0.0

    def _activate(self, obs: Observation) -> bool:
        if obs.c1 is None:
            self._active = False
            return False
        if not self._active:
            self.controller.reset()
            self._restart()
            self._active = True
        return True


class LearnedTonicPolicy(_LearnedPolicy):
    """A trained tonic controller of :mod:`snake.control` (C1, AF-/MPF-local, C1+).

    Builds the env observation the policy was trained on from the host's observation:
    GoalTracking's 13 values ``[c1 (8), previous tonic action (4), previous K_f]`` or the
    maze's 19 ``[..., termination probability, contact N (5)]`` (C1's 8 clipped to the
    envs' box), and maps the chosen option to the K_f of the policy's settings. Without a
    valid observation it sends the straight gait (``alpha = 0``, ``K_f =``
    :data:`FALLBACK_KF`) and the learned policy restarts, as from an env reset, when the
    observation returns.

    Parameters
    ----------
    controller : snake.control.controllers.TonicController
        From ``snake.control.load_controller(method)``.
    """

    def __init__(self, controller) -> None:
        super().__init__(controller)
        self.obs_dim = int(controller.policy.obs_dim)

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)``."""
        if not self._activate(obs):
            return np.zeros(p.NUM_LINKS), FALLBACK_KF
        x = np.r_[clip_c1(obs.c1), self.prev_alpha, self.prev_kf]
        if self.obs_dim > x.size:
            x = np.r_[x, self.prev_term, obs.contact]
        action = self.controller.act(x)
        alpha = np.clip(np.asarray(action["tonic"], float), -1.0, 1.0)
        kf = self.kf_options[int(action["option"])]
        self.prev_alpha, self.prev_kf = alpha, kf
        self.prev_term = float(np.asarray(action.get("termination", [0.0])).ravel()[0])
        return alpha, kf


class LearnedRegulatorPolicy(_LearnedPolicy):
    """AF-/MPF-learning on the host: frozen C1 on the tonic inputs, R2 on ``p`` while contact fires.

    Mirrors ``snake/ContactMaze-v0`` with ``feedback_owner="regulator"``: C1 sees its 13
    values ``[c1 (8), previous tonic action (4), previous K_f]``, R2 the maze's 19
    ``[..., C1's termination probability, contact N (5)]``; R2's action reaches the CPG
    as ``snake.regulator_feedback(regulator_scale * action, ...)``: decoded, where the
    event trigger of R2's settings fires on the normalized readings.

    Parameters
    ----------
    controller : snake.control.controllers.LearnedRegulatorController
        From ``snake.control.load_controller("af-learning" | "mpf-learning")``.
    """

    def __init__(self, controller) -> None:
        super().__init__(controller)
        self.r2_action: np.ndarray | None = None

    @property
    def trigger(self) -> str:
        """The event trigger R2 was trained with."""
        return self.settings.trigger

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)`` from C1; R2's action is kept for :meth:`feedback`."""
        if not self._activate(obs):
            self.r2_action = None
            return np.zeros(p.NUM_LINKS), FALLBACK_KF
        # the env hands its frozen C1 the raw values and R2 the box-clipped ones
        c1_obs = np.r_[obs.c1, self.prev_alpha, self.prev_kf]
        r2_obs = np.r_[clip_c1(obs.c1), self.prev_alpha, self.prev_kf, self.prev_term,
                       obs.contact]
        # R2 sees the previous step's action and C1's termination, as in the env
        self.r2_action = np.asarray(self.controller.act(r2_obs), float)
        action, option, beta = self.controller.tonic(c1_obs)
        alpha = np.clip(np.asarray(action, float), -1.0, 1.0)
        kf = self.kf_options[int(option)]
        self.prev_alpha, self.prev_kf, self.prev_term = alpha, kf, float(beta)
        return alpha, kf

    def feedback(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p_e, p_f)`` (4,) each: R2's decoded action where contact fires, else zero.

        ``sigma``: the 12 normalized readings ``[left (6), right (6)]``.
        """
        if self.r2_action is None:
            return np.zeros(p.NUM_LINKS), np.zeros(p.NUM_LINKS)
        sigma = np.asarray(sigma, float)
        s = self.settings
        a = s.regulator_scale * np.clip(self.r2_action, -1.0, 1.0)
        p_e, p_f = snake.regulator_feedback(a, sigma[: p.SENSORS_PER_SIDE],
                                            sigma[p.SENSORS_PER_SIDE:], s.contact_eps,
                                            s.trigger, s.regulator_action)
        return np.asarray(p_e, float), np.asarray(p_f, float)


def make_policy(method: str, kf: float = 1.0, **controller_kwargs
                ) -> Callable[[Observation], tuple[np.ndarray, float]]:
    """Tonic policy by name.

    ``heading`` (:class:`HeadingController`) and ``open_loop`` (:class:`OpenLoopGait`) are
    built in; the keys of :data:`LEARNED_METHODS` load the policies through
    ``snake.control.load_controller`` (``controller_kwargs``: its ``model_path``,
    ``c1_path``): :class:`LearnedTonicPolicy`, or for the learned-regulator methods
    :class:`LearnedRegulatorPolicy`. Learned policies carry the settings they were trained
    with (``policy.settings``).
    """
    if method == "heading":
        return HeadingController(kf=kf)
    if method == "open_loop":
        return OpenLoopGait(kf=kf)
    if method not in LEARNED_METHODS:
        raise ValueError(f"unknown method {method!r}: use one of "
                         f"{', '.join((*METHODS, *LEARNED_METHODS))}")
    controller = load_controller(method, **controller_kwargs)
    if LEARNED_METHODS[method][1] == "regulator":
        return LearnedRegulatorPolicy(controller)
    return LearnedTonicPolicy(controller)
