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
import json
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
from snake.control.settings import ControllerSettings, policy_records, policy_settings
from snake.envs.goal_tracking import make_config

log = logging.getLogger(__name__)

__all__ = [
    "MAZE_SETUP",
    "METHODS",
    "Controller",
    "LearnedRegulatorController",
    "TonicController",
    "check_policy_kind",
    "load_controller",
    "maze_env_kwargs",
    "policy_kind",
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


#: Kind of policy file each method's ``model_path`` takes: the training task of its learned
#: part (``snake train c1|c1+|r2``), R2's with the CPG form it was trained in.
METHOD_POLICY_KIND = {"c1": "c1", "af-local": "c1", "mpf-local": "c1", "c1+": "c1+",
                      "af-learning": "r2 af", "mpf-learning": "r2 mpf"}
#: Observations of the policies of each training task (C1: GoalTracking's 13; the maze's 19).
POLICY_OBS_DIM = {"c1": 13, "c1+": 19, "r2": 19}
#: What to pass a policy of each kind to, for the one-line error of a mismatch.
_KIND_USE = {"c1": "--method c1, af-local or mpf-local (or --c1 of the learning methods)",
             "c1+": "--method c1+", "r2": "--method af-learning or mpf-learning",
             "r2 af": "--method af-learning", "r2 mpf": "--method mpf-learning"}


def _kind_label(kind: str) -> str:
    """``"an R2 (AF)"``, ``"a C1"``: the kind with its article."""
    task, _, feedback = kind.partition(" ")
    article = "an" if task == "r2" else "a"
    return f"{article} {task.upper()} ({feedback.upper()})" if feedback else \
        f"{article} {task.upper()}"


def _recorded_kind(model_path: Path) -> str | None:
    """The training task (and R2's feedback form) recorded with a policy file, if any."""
    for meta, _, recipe_key in policy_records(model_path):
        if not meta.is_file():
            continue
        try:
            data = json.loads(meta.read_text())
        except (OSError, json.JSONDecodeError):
            return None  # policy_settings has reported the unreadable record
        recipe = data.get(recipe_key) if recipe_key and isinstance(data, dict) else data
        if isinstance(recipe, dict) and recipe.get("task") in POLICY_OBS_DIM:
            feedback = recipe.get("feedback")
            if recipe["task"] == "r2" and feedback in ("af", "mpf"):
                return f"r2 {feedback}"
            return str(recipe["task"])
    return None


def policy_kind(model_path: str | os.PathLike, policy: OptionPolicy) -> str:
    """The kind of a loaded policy file: ``"c1"``, ``"c1+"``, ``"r2 af"``, ``"r2 mpf"`` (or
    ``"r2"`` without a record of its form).

    The recorded training task (shipped metadata, a run's ``recipe.json``) must agree with
    the network: 13 observations for C1, 19 for C1+ and R2, one option for R2 only.

    Raises
    ------
    ValueError
        If the network fits no kind, or contradicts its record.
    """
    path = Path(model_path)
    if policy.obs_dim == POLICY_OBS_DIM["c1"] and policy.n_options > 1:
        shape_kind = "c1"
    elif policy.obs_dim == POLICY_OBS_DIM["r2"]:
        shape_kind = "r2" if policy.n_options == 1 else "c1+"
    else:
        raise ValueError(f"{path.name} observes {policy.obs_dim} values with "
                         f"{policy.n_options} option(s): not a C1 (13 observations), C1+ or "
                         "R2 (19) policy")
    recorded = _recorded_kind(path)
    if recorded is None:
        return shape_kind
    if recorded.partition(" ")[0] != shape_kind:
        raise ValueError(f"{path.name} is recorded as {_kind_label(recorded)} policy but its "
                         f"network ({policy.obs_dim} observations, {policy.n_options} "
                         f"option(s)) is {_kind_label(shape_kind)} one")
    return recorded


def check_policy_kind(expected: str, model_path: str | os.PathLike, policy: OptionPolicy,
                      flag: str) -> None:
    """Raise a one-line ``ValueError`` unless the policy is of kind ``expected``
    (:data:`METHOD_POLICY_KIND`); ``flag`` names the option that gave the file."""
    kind = policy_kind(model_path, policy)
    if kind == expected or (kind == "r2" and expected.startswith("r2")):
        return
    name = Path(model_path).name
    if flag == "--c1":
        raise ValueError(f"--c1 {name} is {_kind_label(kind)} policy; --c1 takes a C1 policy")
    raise ValueError(f"{flag} {name} is {_kind_label(kind)} policy; use {_KIND_USE[kind]}")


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
        check_policy_kind(METHOD_POLICY_KIND[method], self.model_path, self.policy, "--model")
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
        self.policy = OptionPolicy(self.model_path, deterministic, trust)
        check_policy_kind(METHOD_POLICY_KIND[method], self.model_path, self.policy, "--model")
        c1_settings = policy_settings(self.c1_path)
        self.tonic = FrozenC1Tonic(self.c1_path, deterministic,
                                   scale=c1_settings.obs_scale(13), trust=trust)
        check_policy_kind("c1", self.c1_path, self.tonic.policy, "--c1")
        if c1_settings.kf_options != self.settings.kf_options:
            raise ValueError(f"C1 {self.c1_path.name} has K_f options {c1_settings.kf_options}, "
                             f"R2 {self.model_path.name} was trained with "
                             f"{self.settings.kf_options}")
        if c1_settings.control_dt != self.settings.control_dt:
            log.warning("C1 %s was trained at a control period of %.4f s, R2 %s at %.4f s",
                        self.c1_path.name, c1_settings.control_dt, self.model_path.name,
                        self.settings.control_dt)
        n_actions = snake.regulator_action_size(self.settings.regulator_action)
        if self.policy.net.primitive_dim != n_actions:
            raise ValueError(f"R2 {self.model_path.name} acts with {self.policy.net.primitive_dim} "
                             f"values, its settings' regulator_action "
                             f"{self.settings.regulator_action!r} decodes {n_actions}")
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
