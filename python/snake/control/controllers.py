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
training (:mod:`snake.control.adapters`) is applied inside. The learned regulators use
the event trigger their R2 was trained with (``EnvConfig.regulator_trigger``, read from the
policy's metadata, :func:`snake.control.registry.training_env_overrides`).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import gymnasium as gym
import numpy as np

from snake.control.adapters import C1_OBS_SCALE, MAZE_OBS_SCALE, scale_observation
from snake.control.registry import policy_path, training_env_overrides

log = logging.getLogger(__name__)

__all__ = [
    "METHODS",
    "Controller",
    "LearnedRegulatorController",
    "TonicController",
    "load_controller",
    "maze_env_kwargs",
    "regulator_trigger_of",
]

#: Methods accepted by :func:`load_controller`, in report order.
METHODS = ("c1", "af-local", "mpf-local", "af-learning", "mpf-learning", "c1+")

#: (feedback form, feedback owner) of the maze env for each method.
_MAZE_SETUP = {
    "c1": ("af", "none"),
    "af-local": ("af", "local"),
    "mpf-local": ("mpf", "local"),
    "af-learning": ("af", "regulator"),
    "mpf-learning": ("mpf", "regulator"),
    "c1+": ("none", "none"),
}


def maze_env_kwargs(method: str) -> dict:
    """``gym.make("snake/ContactMaze-v0", **kwargs)`` arguments of ``method`` (no tonic policy)."""
    from snake.learning.train_tasks import C1_ENV_OVERRIDES

    feedback, owner = _MAZE_SETUP[method]
    return {"feedback": feedback, "feedback_owner": owner, **C1_ENV_OVERRIDES}


class Controller:
    """Common interface: ``make_env``, ``reset(seed)``, ``act(obs, info) -> action``.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    """

    def __init__(self, method: str) -> None:
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.method = method

    def make_env(self, task: str = "maze", **overrides) -> gym.Env:
        """The env this controller drives.

        Parameters
        ----------
        task : {"maze", "free"}
            ``"maze"``: ``snake/ContactMaze-v0`` with this method's feedback setup;
            ``"free"``: ``snake/GoalTracking-v0`` (only for ``c1``).
        **overrides
            Extra env arguments (:class:`snake.envs.base.EnvConfig` fields, ``config``,
            ``render_mode``, ``maze``).
        """
        import snake.envs  # noqa: F401

        if task == "free":
            if self.method != "c1":
                raise ValueError("the obstacle-free task is for method 'c1' only")
            from snake.learning.train_tasks import C1_ENV_OVERRIDES

            if "config" not in overrides:
                overrides = {**C1_ENV_OVERRIDES, **overrides}
            return gym.make("snake/GoalTracking-v0", **overrides)
        if task != "maze":
            raise ValueError(f"task must be 'maze' or 'free', got {task!r}")
        return gym.make("snake/ContactMaze-v0", **{**maze_env_kwargs(self.method), **overrides})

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
        PPOC zip (default: the shipped C1, or C1+ for ``"c1+"``).
    deterministic : bool, default True
    """

    def __init__(self, method: str, model_path: str | os.PathLike | None = None,
                 deterministic: bool = True) -> None:
        super().__init__(method)
        from snake.control.option_policy import OptionPolicy

        if method in ("af-learning", "mpf-learning"):
            raise ValueError(f"{method} is a LearnedRegulatorController")
        default = "c1+" if method == "c1+" else "c1"
        self.model_path = Path(model_path) if model_path else policy_path(default)
        self.policy = OptionPolicy(self.model_path, deterministic)
        self.scale = MAZE_OBS_SCALE if self.policy.obs_dim == MAZE_OBS_SCALE.size else C1_OBS_SCALE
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
        if np.asarray(obs).size == MAZE_OBS_SCALE.size:
            action["termination"] = np.array([beta if self.report_beta else 0.0], np.float32)
        return action


class LearnedRegulatorController(Controller):
    """AF-/MPF-learning: frozen C1 on the tonic inputs (inside the env) + R2 on p.

    Parameters
    ----------
    method : {"af-learning", "mpf-learning"}
    model_path : str or os.PathLike, optional
        R2 zip (default: shipped ``r2_af`` / ``r2_mpf``).
    c1_path : str or os.PathLike, optional
        C1 zip (default: the shipped C1).
    deterministic : bool, default True
    """

    def __init__(self, method: str, model_path: str | os.PathLike | None = None,
                 c1_path: str | os.PathLike | None = None, deterministic: bool = True) -> None:
        super().__init__(method)
        from snake.control.frozen_c1 import FrozenC1Tonic
        from snake.control.option_policy import OptionPolicy

        if method not in ("af-learning", "mpf-learning"):
            raise ValueError(f"{method} is not a learned-regulator method")
        name = "r2_af" if method == "af-learning" else "r2_mpf"
        self.model_path = Path(model_path) if model_path else policy_path(name)
        self.c1_path = Path(c1_path) if c1_path else policy_path("c1")
        self.policy = OptionPolicy(self.model_path, deterministic)
        self.tonic = FrozenC1Tonic(self.c1_path, deterministic)
        self.trigger = regulator_trigger_of(self.model_path)

    def make_env(self, task: str = "maze", **overrides) -> gym.Env:
        """The maze with this controller's frozen C1 as ``tonic_policy`` and R2's trigger."""
        if task != "maze":
            raise ValueError("learned regulators run in the maze only")
        overrides = {"regulator_trigger": self.trigger, **overrides}
        return super().make_env("maze", tonic_policy=self.tonic, **overrides)

    def reset(self, seed: int | None = None) -> None:
        """New episode for R2 and the frozen C1."""
        self.policy.reset(seed)
        self.tonic.reset(seed)

    def act(self, obs: np.ndarray, info: dict | None = None) -> np.ndarray:
        """R2's 4 actions in [-1, 1] (used by the env only while contact fires)."""
        action, _, _ = self.policy(scale_observation(obs, MAZE_OBS_SCALE))
        return action.astype(np.float32)


def regulator_trigger_of(model_path: str | os.PathLike) -> str:
    """The event trigger an R2 zip was trained with.

    From its recorded env overrides (:func:`snake.control.registry.training_env_overrides`);
    a record without the field predates it, i.e. the paper's ``"global"`` trigger; with no
    record at all, the current training setting (``C1_ENV_OVERRIDES``).
    """
    from snake.learning.train_tasks import C1_ENV_OVERRIDES

    recorded = training_env_overrides(model_path)
    if recorded is None:
        return str(C1_ENV_OVERRIDES["regulator_trigger"])
    return str(recorded.get("regulator_trigger", "global"))


def load_controller(method: str, model_path: str | os.PathLike | None = None,
                    c1_path: str | os.PathLike | None = None,
                    deterministic: bool = True) -> Controller:
    """Controller of ``method`` from the shipped (or the given) policy files.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    model_path : str or os.PathLike, optional
        Policy zip of the learned part (C1, C1+ or R2).
    c1_path : str or os.PathLike, optional
        C1 zip of the learned-regulator methods.
    deterministic : bool, default True

    Raises
    ------
    FileNotFoundError
        If a needed policy is not shipped.
    """
    if method in ("af-learning", "mpf-learning"):
        return LearnedRegulatorController(method, model_path, c1_path, deterministic)
    return TonicController(method, model_path, deterministic)
