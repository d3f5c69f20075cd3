"""The five contact-aware controllers (plus plain C1) behind one interface.

==============  ===========================  =======================  =====================
method          tonic inputs + K_f option    sensory feedback p       CPG form
==============  ===========================  =======================  =====================
``c1``          C1                           none                     AF (p = 0)
``af-local``    C1                           :func:`snake.local_reflex` AF
``mpf-local``   C1                           :func:`snake.local_reflex` MPF
``af-learning`` C1 (frozen, inside the env)  R2 where contact fires   AF
``mpf-learning`` C1 (frozen, inside the env) R2 where contact fires   MPF
``c1+``         C1+ (C1 retrained, 19 obs)   none                     none
==============  ===========================  =======================  =====================

Usage::

    ctrl = load_controller("af-local")
    env = ctrl.make_env()                 # snake/ContactMaze-v0 set up for this method
    obs, info = env.reset(seed=0)
    ctrl.reset(seed=0)
    while True:
        obs, r, term, trunc, info = env.step(ctrl.act(obs, info))
        ...

Controllers take the env's raw observations and return the env's own action (a ``Dict``
or, for the learned regulators, the R2 ``Box``); the fixed observation scaling of
training (:mod:`snake.control.adapters`) is applied inside. Every controller carries the
:class:`~snake.control.settings.ControllerSettings` its policy was trained with (read from
the policy's metadata, :func:`snake.control.settings.policy_settings`): its envs, and the
robot host, are built from them (K_f options, tonic map, feedback gain, event trigger,
control period), never from the current training recipe.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path

import gymnasium as gym
import numpy as np

import snake
import snake.envs  # (registers the env ids)
from snake.control.adapters import scale_observation
from snake.control.frozen_c1 import FrozenC1Tonic
from snake.control.option_policy import OptionPolicy
from snake.control.registry import policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.envs.goal_tracking import make_config

log = logging.getLogger(__name__)

__all__ = [
    "MAZE_SETUP",
    "METHODS",
    "Controller",
    "LearnedRegulatorController",
    "TonicController",
    "load_controller",
    "maze_env_kwargs",
]

#: Methods accepted by :func:`load_controller`, in report order.
METHODS = ("c1", "af-local", "mpf-local", "af-learning", "mpf-learning", "c1+")

#: (CPG feedback form, owner of the sensory feedback p) of each method: ``"none"`` (p = 0),
#: ``"local"`` (:func:`snake.local_reflex`) or ``"regulator"`` (R2). The robot host uses it too.
MAZE_SETUP = {
    "c1": ("af", "none"),
    "af-local": ("af", "local"),
    "mpf-local": ("mpf", "local"),
    "af-learning": ("af", "regulator"),
    "mpf-learning": ("mpf", "regulator"),
    "c1+": ("none", "none"),
}


#: EnvConfig fields of the controllers' evaluation envs that are not policy settings:
#: nominal physics (``snake eval --dr`` turns the Table II ranges on).
EVAL_ENV_EXTRAS = {"randomization": None}


def maze_env_kwargs(method: str, settings: ControllerSettings) -> dict:
    """``gym.make("snake/ContactMaze-v0", **kwargs)`` arguments of ``method`` (no tonic policy).

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    settings : ControllerSettings
        The settings of the method's policy (``Controller.settings``).
    """
    feedback, owner = MAZE_SETUP[method]
    return {"feedback": feedback, "feedback_owner": owner, **settings.env_overrides(),
            **EVAL_ENV_EXTRAS}


class Controller:
    """Common interface: ``make_env``, ``reset(seed)``, ``act(obs, info) -> action``.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    """

    #: Settings of the controller's policy (set by the subclasses).
    settings: ControllerSettings

    def __init__(self, method: str) -> None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.method = method

    def make_env(self, task: str = "maze", level: int | None = None, **overrides) -> gym.Env:
        """The env this controller drives, built from its policy's settings.

        Parameters
        ----------
        task : {"maze", "free"}
            ``"maze"``: ``snake/ContactMaze-v0`` with this method's feedback setup;
            ``"free"``: ``snake/GoalTracking-v0`` (only for ``c1``).
        level : int, optional
            Curriculum level of the free task (default: the env's).
        **overrides
            Extra env arguments (:class:`snake.envs.base.EnvConfig` fields,
            ``render_mode``, ``maze``).
        """
        if task == "free":
            if self.method != "c1":
                raise ValueError("the obstacle-free task is for method 'c1' only")
            fields = {**self.settings.env_overrides(), **EVAL_ENV_EXTRAS}
            env_kwargs = {k: overrides.pop(k) for k in ("render_mode", "gui") if k in overrides}
            cfg = make_config(**{**fields, **overrides})
            if level is not None:
                cfg = dataclasses.replace(cfg, reward=dataclasses.replace(cfg.reward,
                                                                          level=int(level)))
            return gym.make("snake/GoalTracking-v0", config=cfg, action_space="dict",
                            **env_kwargs)
        if task != "maze":
            raise ValueError(f"task must be 'maze' or 'free', got {task!r}")
        if level is not None:
            raise ValueError("level is an option of the free task only")
        return gym.make("snake/ContactMaze-v0", action_space="dict",
                        **{**maze_env_kwargs(self.method, self.settings), **overrides})

    def reset(self, seed: int | None = None) -> None:
        """Start of an episode (clears option state; seeds stochastic policies)."""
        raise NotImplementedError

    def act(self, obs: np.ndarray, info: dict | None = None):
        """Env action for the raw observation ``obs``."""
        raise NotImplementedError


class TonicController(Controller):
    """The agent owns the tonic inputs: C1, AF-/MPF-local (C1 + local reflex) and C1+.

    Parameters
    ----------
    method : {"c1", "af-local", "mpf-local", "c1+"}
    model_path : str or os.PathLike, optional
        Policy file (default: the shipped C1, or C1+ for ``"c1+"``).
    deterministic : bool, default True
    trust : bool, default False
        Allow a policy zip outside a run directory (:func:`snake.learning.policy_file.load_policy`).
    """

    def __init__(self, method: str, model_path: str | os.PathLike | None = None,
                 deterministic: bool = True, trust: bool = False) -> None:
        super().__init__(method)
        if method in ("af-learning", "mpf-learning"):
            raise ValueError(f"{method} is a LearnedRegulatorController")
        default = "c1+" if method == "c1+" else "c1"
        self.model_path = Path(model_path) if model_path else policy_path(default)
        self.settings = policy_settings(self.model_path)
        self.policy = OptionPolicy(self.model_path, deterministic, trust)
        self.scale = self.settings.obs_scale(self.policy.obs_dim)
        # C1+ was trained with zeta_14 = 0 (PPOC does not hand beta to the env), C1 never
        # sees it; the local-reflex methods report C1's beta there.
        self.report_beta = method != "c1+"

    def reset(self, seed: int | None = None) -> None:
        """New episode: no active option."""
        self.policy.reset(seed)

    def act(self, obs: np.ndarray, info: dict | None = None) -> dict:
        """``{"tonic", "option"[, "termination"]}`` for GoalTracking or the maze."""
        x = scale_observation(np.asarray(obs)[: self.scale.size], self.scale)
        tonic, option, beta = self.policy(x)
        action = {"tonic": tonic.astype(np.float32), "option": int(option)}
        if np.asarray(obs).size == 19:  # the maze's observation
            action["termination"] = np.array([beta if self.report_beta else 0.0], np.float32)
        return action


class LearnedRegulatorController(Controller):
    """AF-/MPF-learning: frozen C1 on the tonic inputs (inside the env) + R2 on p.

    Parameters
    ----------
    method : {"af-learning", "mpf-learning"}
    model_path : str or os.PathLike, optional
        R2 policy file (default: shipped ``r2_af`` / ``r2_mpf``).
    c1_path : str or os.PathLike, optional
        C1 policy file (default: the shipped C1).
    deterministic : bool, default True
    trust : bool, default False
        Allow policy zips outside a run directory.
    """

    def __init__(self, method: str, model_path: str | os.PathLike | None = None,
                 c1_path: str | os.PathLike | None = None, deterministic: bool = True,
                 trust: bool = False) -> None:
        super().__init__(method)
        if method not in ("af-learning", "mpf-learning"):
            raise ValueError(f"{method} is not a learned-regulator method")
        name = "r2_af" if method == "af-learning" else "r2_mpf"
        self.model_path = Path(model_path) if model_path else policy_path(name)
        self.c1_path = Path(c1_path) if c1_path else policy_path("c1")
        # R2's settings rule the env (its frozen C1 was trained with the same options)
        self.settings = policy_settings(self.model_path)
        c1_settings = policy_settings(self.c1_path)
        if c1_settings.kf_options != self.settings.kf_options:
            raise ValueError(f"C1 {self.c1_path.name} has K_f options {c1_settings.kf_options}, "
                             f"R2 {self.model_path.name} was trained with "
                             f"{self.settings.kf_options}")
        if c1_settings.control_dt != self.settings.control_dt:
            log.warning("C1 %s was trained at a control period of %.4f s, R2 %s at %.4f s",
                        self.c1_path.name, c1_settings.control_dt, self.model_path.name,
                        self.settings.control_dt)
        self.policy = OptionPolicy(self.model_path, deterministic, trust)
        n_actions = snake.regulator_action_size(self.settings.regulator_action)
        if self.policy.net.primitive_dim != n_actions:
            raise ValueError(f"R2 {self.model_path.name} acts with {self.policy.net.primitive_dim} "
                             f"values, its settings' regulator_action "
                             f"{self.settings.regulator_action!r} decodes {n_actions}")
        self.tonic = FrozenC1Tonic(self.c1_path, deterministic,
                                   scale=c1_settings.obs_scale(13), trust=trust)
        self.scale = self.settings.obs_scale(19)

    @property
    def trigger(self) -> str:
        """The event trigger R2 was trained with (``settings.trigger``)."""
        return self.settings.trigger

    def make_env(self, task: str = "maze", level: int | None = None, **overrides) -> gym.Env:
        """The maze with this controller's frozen C1 as ``tonic_policy``, from R2's settings."""
        if task != "maze":
            raise ValueError("learned regulators run in the maze only")
        return super().make_env("maze", level, tonic_policy=self.tonic, **overrides)

    def reset(self, seed: int | None = None) -> None:
        """New episode for R2 and the frozen C1."""
        self.policy.reset(seed)
        self.tonic.reset(seed)

    def act(self, obs: np.ndarray, info: dict | None = None) -> np.ndarray:
        """R2's actions in [-1, 1] (4 or 8, ``settings.regulator_action``; used by the env only
        while contact fires)."""
        action, _, _ = self.policy(scale_observation(obs, self.scale))
        return action.astype(np.float32)


def load_controller(method: str, model_path: str | os.PathLike | None = None,
                    c1_path: str | os.PathLike | None = None,
                    deterministic: bool = True, trust: bool = False) -> Controller:
    """Controller of ``method`` from the shipped (or the given) policy files.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    model_path : str or os.PathLike, optional
        Policy file of the learned part (C1, C1+ or R2).
    c1_path : str or os.PathLike, optional
        C1 policy file of the learned-regulator methods.
    deterministic : bool, default True
    trust : bool, default False
        Allow policy zips outside a run directory (they are unpickled).

    Raises
    ------
    FileNotFoundError
        If a needed policy is not shipped.
    """
    if method in ("af-learning", "mpf-learning"):
        return LearnedRegulatorController(method, model_path, c1_path, deterministic, trust)
    return TonicController(method, model_path, deterministic, trust)
