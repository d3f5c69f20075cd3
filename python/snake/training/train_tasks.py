"""Training recipes of the controllers: C1, R2 (AF-/MPF-learning) and C1+.

Each recipe is an env factory (module-level, so worker processes can unpickle it),
a :class:`~snake.learning.train.TrainConfig` and a call of
:func:`snake.learning.train.train` (the recipe's parallel envs, seeds, checkpoints, resume,
tensorboard, progress bar).

* **C1** -- ``snake/GoalTracking-v0`` with the goal curriculum of
  :mod:`snake.envs.curriculum`, advanced by :class:`CurriculumCallback` when the recent
  goal success rate is high. Actions: 4 tonic values and the K_f option.
* **R2** -- ``snake/ContactMaze-v0`` with ``feedback_owner="regulator"``; the tonic
  inputs come from the frozen C1 (:class:`snake.control.frozen_c1.FrozenC1Tonic`), R2's
  actions (8 with the training settings' independent mapping: ``p_e, p_f`` per link; 4
  with the paper's) act only where the contact event fires (per link, ``regulator_trigger``).
  One option (PPOC = PPO here: R2 has no frequency to choose). A fresh run starts from a
  behaviour clone of the local reflex (:class:`snake.training.warm_start.ReflexWarmStart`).
* **C1+** -- ``snake/ContactMaze-v0`` with ``feedback_owner="none"`` and
  ``feedback="none"``: C1 sees the 19 maze observations (its first layer is widened with
  zero weights for the 6 new inputs, so training starts from C1's behaviour) and is
  trained further.

R2 and C1+ train on one-goal episodes in a fresh obstacle field (``episode: goal``; the
obstacle curriculum of :data:`snake.envs.curriculum.OBSTACLE_CURRICULUM` through
:class:`MazeLevel`) with the task reward (``reward: task``, :mod:`snake.envs.reward`); the
paper's episodes and reward stay available (``paper``). Every run logs its training goals
(:class:`snake.training.goal_stats.GoalStatsCallback`) and, with ``eval_every``, its
validation success (:class:`snake.training.validation.ValidationCallback`).

Every recipe trains with :func:`task_settings` (C1: :data:`TRAINING_SETTINGS`, R2 and C1+:
the settings of their C1 with R2's own from :data:`TRAINING_SETTINGS`) and records them in
the run's ``recipe.json``; the measurements behind the values are in docs/controllers.md
("Controller settings").
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import json
import logging
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

import snake.envs  # noqa: F401  (registers the env ids)
from snake._core import MatsuokaParams
from snake.actuation import coupling_matrix
from snake.analysis.steering import steering_pattern
from snake.control.adapters import C1_OBS_SCALE, MAZE_OBS_SCALE, FlatOptionAction, ScaledObservation
from snake.control.frozen_c1 import FrozenC1Tonic
from snake.control.registry import policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.envs.contact_maze import ContactMazeEnv
from snake.envs.curriculum import OBSTACLE_CURRICULUM
from snake.envs.goal_tracking import GoalTrackingEnv, make_config
from snake.envs.tonic import GivenTonic, HeadingTonicPolicy
from snake.fileio import atomic_write_text
from snake.learning.interface import option_action_space
from snake.learning.policy_file import load_policy
from snake.learning.ppoc import PPOC
from snake.learning.train import (
    TrainConfig,
    _atomic_save,
    checkpoint_path,
    find_latest_checkpoint,
    train,
)
from snake.sim.world import MazeSpec
from snake.training.batched_c1 import BatchedC1VecEnv, ExternalTonicChannel
from snake.training.configs import CONFIG_FILES, load_recipe, record_run
from snake.training.goal_stats import GoalStatsCallback
from snake.training.validation import VALIDATION_SEED, ValidationCallback
from snake.training.warm_start import ReflexWarmStart, SteeringWarmStart

log = logging.getLogger(__name__)

__all__ = [
    "C1_ALPHA_SCALE",
    "C1_CLONE_NOISE",
    "C1_ENV_OVERRIDES",
    "C1_OPTIONS",
    "C1_TEACHER_GAIN",
    "C1_TEACHER_KF",
    "FEEDBACK_GAIN",
    "JAM_GRACE_S",
    "OBSTACLE_THRESHOLD",
    "R2_CLONE_NOISE",
    "R2_CLONE_STEPS",
    "R2_SETTING_FIELDS",
    "RECIPES",
    "TRAINING_ENV_EXTRAS",
    "TRAINING_SETTINGS",
    "WARM_STARTS",
    "CurriculumCallback",
    "MazeLevel",
    "SingleOptionAction",
    "TaskLevel",
    "TonicPolicyReset",
    "c1_teacher",
    "make_c1_env",
    "make_maze_agent_env",
    "make_r2_env",
    "obstacle_level_kwargs",
    "run_recipe",
    "task_env_overrides",
    "task_settings",
]

#: The settings new policies are trained with (:class:`snake.control.settings.ControllerSettings`
#: defaults; recorded in each run's ``recipe.json`` and shipped with the policy). The
#: measurements behind each value are in docs/controllers.md, "Training settings".
TRAINING_SETTINGS = ControllerSettings()
#: alpha = C1_ALPHA_SCALE * a: the FOC bound |u_e - u_f| <= u_max tanh(0.25) = 0.49.
C1_ALPHA_SCALE = TRAINING_SETTINGS.alpha_scale
#: K_f values of C1's options.
C1_OPTIONS = TRAINING_SETTINGS.kf_options
#: No jam failure in the first seconds after reset [s].
JAM_GRACE_S = TRAINING_SETTINGS.jam_grace
#: p = FEEDBACK_GAIN * (reflex or decoded R2 action) into the CPG.
FEEDBACK_GAIN = TRAINING_SETTINGS.feedback_gain
#: Teacher of C1's behaviour-cloning warm start (:mod:`snake.training.warm_start`): the
#: steering law ``clip(-C1_TEACHER_GAIN * theta_g, -1, 1)`` along the CPG's steering pattern
#: (:func:`snake.analysis.steering.steering_pattern`) at this K_f (the c1 recipe's
#: ``teacher_kf``): the fastest of C1's options, all of which lie in the robot's speed band.
C1_TEACHER_KF = 0.5
#: Steering gain of the teacher [1/rad].
C1_TEACHER_GAIN = 2.0
#: EnvConfig fields of the training envs that are not controller settings: nominal
#: physics (``randomization=None``; ``snake eval --dr`` evaluates with the ranges on).
TRAINING_ENV_EXTRAS: dict[str, Any] = {"randomization": None}
#: EnvConfig fields every env of the learned controllers is trained with.
C1_ENV_OVERRIDES: dict[str, Any] = {**TRAINING_SETTINGS.env_overrides(), **TRAINING_ENV_EXTRAS}
#: Executed-action noise of C1's steering demonstrations (DART-style): the labels stay the
#: clean teacher's, so the clone sees the states its own errors lead to and copies its
#: previous-action input less, which PPOC's exploration noise would feed back (the
#: measurement: docs/history/measurements-in-docstrings.md).
C1_CLONE_NOISE = 0.3
#: Executed-action noise of R2's reflex demonstrations (DART-style), the std of R2's
#: PPOC exploration at the recipe's log std -1.5, so the clone has seen those states.
R2_CLONE_NOISE = 0.22
#: R2 demonstration steps (one maze env; contact fires on a part of them).
R2_CLONE_STEPS = 24_000
#: Settings of R2 alone (C1 does not read them): R2 and C1+ runs take these from
#: :data:`TRAINING_SETTINGS`, the rest from their C1 (:func:`task_settings`).
R2_SETTING_FIELDS = ("trigger", "regulator_action", "regulator_scale")


def _recorded_path(path) -> str | None:
    """A path as the run records it: the shipped policies package-relative, not machine paths."""
    if path is None:
        return None
    p = Path(path).resolve()
    shipped = policy_path("c1").resolve().parent
    return f"snake/policies/{p.name}" if p.parent == shipped else str(path)


def c1_teacher(kf: float = C1_TEACHER_KF) -> HeadingTonicPolicy:
    """C1's teacher: the steering law along the CPG's steering pattern at one K_f.

    Parameters
    ----------
    kf : float, default :data:`C1_TEACHER_KF`
        The teacher's K_f, one of :data:`C1_OPTIONS` (its option index is the teacher's).

    Raises
    ------
    ValueError
        If ``kf`` is not one of C1's options.
    """
    if kf not in C1_OPTIONS:
        raise ValueError(f"teacher K_f {kf} is not one of C1's options {list(C1_OPTIONS)}")
    pattern = steering_pattern(
        coupling_matrix(TRAINING_SETTINGS.coupling, MatsuokaParams(c=TRAINING_SETTINGS.c)),
        c=TRAINING_SETTINGS.c, u_max=TRAINING_SETTINGS.u_max, kf=kf)
    return HeadingTonicPolicy(gain=C1_TEACHER_GAIN, option=C1_OPTIONS.index(kf),
                              pattern=tuple(float(v) for v in pattern))


def _single_thread_torch() -> None:
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency of the learning stack
        return
    torch.set_num_threads(1)


class TaskLevel(gym.Wrapper):
    """Lets a training callback change the curriculum level of the inner env.

    ``set_level(k)`` replaces ``config.reward.level`` of the unwrapped env (the accepting
    radius and the goal sampling range both read it); it takes effect at the next goal.
    """

    def set_level(self, level: int) -> None:
        """Use curriculum level ``level`` from the next goal on."""
        base = self.env.unwrapped
        cfg = base.config
        base.config = dataclasses.replace(cfg, reward=dataclasses.replace(cfg.reward,
                                                                          level=int(level)))

    def get_level(self) -> int:
        """Current curriculum level."""
        return int(self.env.unwrapped.config.reward.level)


class MazeLevel(gym.Wrapper):
    """Lets a training callback change the obstacle level of the inner maze env.

    ``set_level(k)`` gives the unwrapped :class:`~snake.envs.contact_maze.ContactMazeEnv`
    the maze clearances and pocket share of :data:`snake.envs.curriculum.OBSTACLE_CURRICULUM`
    level ``k``; it takes effect at the next reset (every goal of a one-goal episode).
    """

    def set_level(self, level: int) -> None:
        """Use obstacle level ``level`` from the next reset on."""
        base = self.env.unwrapped
        spec = OBSTACLE_CURRICULUM[int(level)]
        base.maze = dataclasses.replace(base.maze, gap=tuple(spec.gap))
        base.pocket_share = float(spec.pocket_share)
        self._level = int(level)

    def get_level(self) -> int:
        """Current obstacle level."""
        return getattr(self, "_level", 0)


def obstacle_level_kwargs(level: int) -> dict[str, Any]:
    """``ContactMazeEnv`` arguments (``maze``, ``pocket_share``) of an obstacle level."""
    spec = OBSTACLE_CURRICULUM[int(level)]
    return {"maze": dataclasses.replace(MazeSpec(), gap=tuple(spec.gap)),
            "pocket_share": float(spec.pocket_share)}


class SingleOptionAction(gym.ActionWrapper):
    """Give a Box-action env the PPOC interface with one option: ``[a..., 0]``."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        inner = env.action_space
        self.action_space = option_action_space(inner.low, inner.high, 1)

    def action(self, action: np.ndarray) -> np.ndarray:
        """Drop the option index."""
        inner = self.env.action_space
        return np.clip(np.asarray(action)[:-1], inner.low, inner.high).astype(inner.dtype)


class TonicPolicyReset(gym.Wrapper):
    """Reset the maze's (stateful) tonic policy, e.g. a frozen C1's option, on ``reset``."""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        policy = self.env.unwrapped.tonic_policy
        if hasattr(policy, "reset"):
            policy.reset(seed)
        return self.env.reset(seed=seed, options=options)


def make_c1_env(level: int = 0, **overrides: Any) -> gym.Env:
    """C1's training env: GoalTracking, flat option action, scaled obs, settable level.

    Parameters
    ----------
    level : int
        Initial curriculum level.
    **overrides
        :class:`snake.envs.base.EnvConfig` fields (defaults: :data:`C1_ENV_OVERRIDES`).
    """
    _single_thread_torch()
    overrides = {**C1_ENV_OVERRIDES, **overrides}
    cfg = make_config(**overrides)
    cfg = dataclasses.replace(cfg, reward=dataclasses.replace(cfg.reward, level=int(level)))
    env = gym.make("snake/GoalTracking-v0", config=cfg, action_space="dict")
    return TaskLevel(ScaledObservation(FlatOptionAction(env), C1_OBS_SCALE))


def task_settings(task: str, c1_path: str | os.PathLike | None = None) -> ControllerSettings:
    """The settings a recipe trains with.

    C1 trains with :data:`TRAINING_SETTINGS`. R2 and C1+ keep C1 acting in their envs (R2's
    frozen C1, C1+'s initial weights), so they inherit the settings of that C1 (its K_f
    options, tonic map, period, ...). R2's own settings, which C1 never used, are the
    training defaults (:data:`R2_SETTING_FIELDS`: the event trigger, the action mapping and
    its scale), not whatever the C1's record carries: the shipped C1 records the paper's
    mapping, new R2 policies train with the independent one.
    """
    if task == "c1":
        return TRAINING_SETTINGS
    if c1_path is None:
        raise ValueError(f"task {task!r} needs the C1 it starts from (c1_path)")
    own = {name: getattr(TRAINING_SETTINGS, name) for name in R2_SETTING_FIELDS}
    return dataclasses.replace(policy_settings(c1_path), **own)


def task_env_overrides(settings: ControllerSettings) -> dict[str, Any]:
    """EnvConfig fields of a training env with ``settings`` (nominal physics)."""
    return {**settings.env_overrides(), **TRAINING_ENV_EXTRAS}


def make_r2_env(c1_path: str, feedback: str = "af", batched_c1: bool = False,
                trust: bool = False, obstacle_levels: bool = False,
                **overrides: Any) -> gym.Env:
    """R2's training env: the maze with a frozen C1 on the tonic inputs.

    Parameters
    ----------
    c1_path : str
        C1 policy file.
    feedback : {"af", "mpf"}
        CPG form.
    batched_c1 : bool
        False: the env runs C1 itself (:class:`FrozenC1Tonic`). True: C1's input and
        answer travel through :class:`snake.training.batched_c1.ExternalTonicChannel`;
        wrap the vector env in :class:`~snake.training.batched_c1.BatchedC1VecEnv`.
    trust : bool
        Allow a C1 zip outside a run directory.
    obstacle_levels : bool
        Wrap in :class:`MazeLevel` (the obstacle curriculum's ``set_level``).
    **overrides
        :class:`snake.envs.base.EnvConfig` fields (defaults: :func:`task_settings` of R2)
        and ``ContactMazeEnv`` arguments (``one_goal``, ``maze``, ...).
    """
    _single_thread_torch()
    settings = task_settings("r2", c1_path)
    overrides = {**task_env_overrides(settings), **overrides}
    tonic = (GivenTonic() if batched_c1
             else FrozenC1Tonic(c1_path, scale=settings.obs_scale(13), trust=trust))
    env = gym.make("snake/ContactMaze-v0", feedback=feedback, feedback_owner="regulator",
                   tonic_policy=tonic, **overrides)
    env = SingleOptionAction(ScaledObservation(TonicPolicyReset(env), MAZE_OBS_SCALE))
    env = MazeLevel(env) if obstacle_levels else env
    return ExternalTonicChannel(env) if batched_c1 else env


def make_maze_agent_env(feedback: str = "none", feedback_owner: str = "none",
                        obstacle_levels: bool = False, **overrides: Any) -> gym.Env:
    """Maze env where the agent owns the tonic inputs (C1+ training; local-reflex eval).

    ``obstacle_levels`` wraps it in :class:`MazeLevel`; ``overrides`` are EnvConfig fields
    and ``ContactMazeEnv`` arguments.
    """
    _single_thread_torch()
    overrides = {**C1_ENV_OVERRIDES, **overrides}
    env = gym.make("snake/ContactMaze-v0", feedback=feedback, feedback_owner=feedback_owner,
                   action_space="dict", **overrides)
    env = ScaledObservation(FlatOptionAction(env), MAZE_OBS_SCALE)
    return MazeLevel(env) if obstacle_levels else env


class CurriculumCallback(BaseCallback):
    """Advance a curriculum (C1's goals, the maze's obstacles) when recent success is high.

    Every goal ends in a success (head in the accepting circle) or a failure (jammed,
    moving away for 7.2 s, a timeout); the last ``window`` outcomes over all envs are kept.
    When the success fraction reaches ``threshold`` the level goes up by one (up to
    ``max_level``) in every env and the window is cleared. The level is stored in
    ``state_file`` so a resumed run continues at its level. Logged:
    ``<prefix>/level`` and ``<prefix>/success_rate``.

    Parameters
    ----------
    state_file : str or os.PathLike
    max_level : int
    threshold : float
    window : int
    prefix : str
        Logger key prefix (``"curriculum"``: C1's goals, ``"obstacles"``: the maze's).
    """

    def __init__(self, state_file: str | os.PathLike, max_level: int, threshold: float = 0.75,
                 window: int = 200, prefix: str = "curriculum") -> None:
        super().__init__()
        self.prefix = prefix
        self.state_file = Path(state_file)
        self.max_level = int(max_level)
        self.threshold = float(threshold)
        self.outcomes: collections.deque = collections.deque(maxlen=int(window))
        self.level = 0

    def _on_training_start(self) -> None:
        if self.state_file.exists():
            self.level = int(json.loads(self.state_file.read_text())["level"])
        self.training_env.env_method("set_level", self.level)
        log.info("%s level %d", self.prefix, self.level)

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if info.get("success"):
                self.outcomes.append(1.0)
            elif info.get("failure") is not None:
                self.outcomes.append(0.0)
        if len(self.outcomes) == self.outcomes.maxlen:
            rate = float(np.mean(self.outcomes))
            if rate >= self.threshold and self.level < self.max_level:
                self.level += 1
                self.training_env.env_method("set_level", self.level)
                self.outcomes.clear()
                log.info("%s -> level %d at %d steps (success %.2f)", self.prefix,
                         self.level, self.num_timesteps, rate)
                self._save()
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record(f"{self.prefix}/level", self.level)
        if self.outcomes:
            self.logger.record(f"{self.prefix}/success_rate", float(np.mean(self.outcomes)))
        self._save()

    def _save(self) -> None:
        atomic_write_text(self.state_file, json.dumps({"level": self.level,
                                                       "num_timesteps": self.num_timesteps}))


#: Success rate of the last 200 goals at which the obstacle curriculum goes one level denser.
OBSTACLE_THRESHOLD = 0.7


def _validation(task: str, root: Path, every: int, goals: int, feedback: str,
                c1_path: str | None, last_level: int | None,
                workers: int = 1) -> ValidationCallback:
    """The run's :class:`ValidationCallback`: C1 on free goals, R2 and C1+ in the maze."""
    if task == "c1":
        return ValidationCallback(root, every, goals, "c1", task="free",
                                  env_kwargs={"level": int(last_level or 0)}, workers=workers)
    method = f"{feedback}-learning" if task == "r2" else "c1+"
    return ValidationCallback(root, every, goals, method, c1_path=c1_path, workers=workers)


#: Recipe defaults from the shipped YAML configs (:mod:`snake.configs`, read by
#: :func:`snake.training.configs.load_recipe`): env id, robots, total env steps, checkpoint
#: interval, curriculum levels, warm start and the PPOC settings.
RECIPES: dict[str, dict[str, Any]] = {task: load_recipe(task) for task in CONFIG_FILES}


#: Warm starts each task accepts (C1+ always starts from C1's weights).
WARM_STARTS: dict[str, tuple[str, ...]] = {"c1": ("steering", "none"), "r2": ("reflex", "none"),
                                           "c1+": ()}


class _WarmStartFromC1:
    """Model factory for C1+: a fresh PPOC on the maze whose weights start from C1.

    The first layer of each trunk gets C1's weights for the 13 shared inputs and zeros
    for the 6 new ones (termination probability, contact vector N), so C1+ starts out
    acting as C1. The exploration noise is the recipe's: ``log_std`` starts at its
    ``policy_kwargs.log_std_init`` (the value the run records), not at C1's. A fresh run
    saves that start as ``ckpt_000000000000.zip`` in ``checkpoint_dir``, as the R2 and C1
    warm starts do.
    """

    def __init__(self, c1_path: str, kwargs: dict[str, Any], trust: bool = False,
                 checkpoint_dir: str | os.PathLike | None = None) -> None:
        self.c1_path = c1_path
        self.kwargs = kwargs
        self.trust = trust
        self.checkpoint_dir = Path(checkpoint_dir) if checkpoint_dir else None

    def __call__(self, venv, seed: int | None = None):
        import torch as th

        model = PPOC("MlpPolicy", venv, seed=seed, **self.kwargs)
        ckpt = self.checkpoint_dir
        fresh = ckpt is not None and find_latest_checkpoint(ckpt) is None
        src = load_policy(self.c1_path, trust=self.trust).state_dict()
        dst = model.policy.state_dict()
        for name, value in src.items():
            target = dst[name]
            if target.shape == value.shape:
                dst[name] = value.clone()
            elif target.ndim == 2 and target.shape[0] == value.shape[0]:
                widened = th.zeros_like(target)
                widened[:, : value.shape[1]] = value
                dst[name] = widened
            else:
                raise ValueError(f"cannot warm-start {name}: {tuple(value.shape)} -> "
                                 f"{tuple(target.shape)}")
        log_std_init = self.kwargs.get("policy_kwargs", {}).get("log_std_init")
        if log_std_init is not None:  # the recipe's exploration, not C1's
            dst["log_std"] = th.full_like(dst["log_std"], float(log_std_init))
        model.policy.load_state_dict(dst)
        if fresh:
            _atomic_save(model, checkpoint_path(ckpt, 0))
        return model


def run_recipe(task: str, run_dir: str | os.PathLike, total_timesteps: int | None = None,
               seed: int = 0, n_envs: int | None = None, c1_path: str | None = None,
               feedback: str = "af", checkpoint_every: int | None = None,
               vec_env: str = "subproc", progress: bool = True, level: int | None = None,
               max_level: int | None = None, warm_start: str | None = None,
               learning_rate: float | None = None, restart: bool = False,
               recipe: dict[str, Any] | None = None, trust: bool = False,
               eval_every: int | None = None, eval_goals: int | None = None,
               eval_workers: int = 1):
    """Train (or resume) one controller.

    Parameters
    ----------
    task : {"c1", "r2", "c1+"}
    run_dir : str or os.PathLike
        Checkpoints, logs and ``recipe.json`` (the settings of the run) go here.
    total_timesteps : int, optional
        Final env-step count (recipe default if None).
    seed : int
    n_envs : int, optional
        Parallel robots (default: the recipe's).
    c1_path : str, optional
        Frozen C1 policy file for "r2" and the warm start of "c1+" (default: the shipped C1).
    feedback : {"af", "mpf"}
        CPG form for "r2".
    checkpoint_every : int, optional
    vec_env : {"subproc", "dummy"}
    progress : bool
    level, max_level : int, optional
        C1 curriculum: start level of a fresh run and the last level.
    warm_start : {"steering", "reflex", "none"}, optional
        Start of a fresh run (default: the recipe's). C1: ``"steering"``, a behaviour clone
        of the steering teacher at the recipe's ``teacher_kf`` (default
        :data:`C1_TEACHER_KF`; :class:`snake.training.warm_start.SteeringWarmStart`);
        R2: ``"reflex"``, a clone of the local reflex
        (:class:`~snake.training.warm_start.ReflexWarmStart`); ``"none"``: random weights.
        Not an option of C1+ (it starts from C1).
    learning_rate : float, optional
        PPOC's learning rate (default: the recipe's), > 0.
    restart : bool
        Move the run's checkpoints aside and start afresh (see :func:`train`).
    recipe : dict, optional
        Effective recipe (:func:`snake.training.configs.load_recipe`, i.e. ``--config`` /
        ``--set``); default :data:`RECIPES` ``[task]``. The arguments above override it.
    trust : bool
        Allow a ``c1_path`` zip outside a run directory (it is unpickled).
    eval_every, eval_goals : int, optional
        Validation during training (:class:`snake.training.validation.ValidationCallback`):
        env steps between evaluations (0: none) and goals per evaluation (default: the
        recipe's). C1 is validated on free goals of its last curriculum level, R2 and C1+
        on the paper's maze.
    eval_workers : int
        Processes running the validation trials (same scores, less wall time).

    Returns
    -------
    PPOC
        The trained model.
    """
    _single_thread_torch()
    if task not in RECIPES:
        raise ValueError(f"task must be one of {sorted(RECIPES)}, got {task!r}")
    allowed = WARM_STARTS[task]
    if warm_start is not None and not allowed:
        raise ValueError(f"warm_start is not an option of task {task!r}")
    recipe = RECIPES[task] if recipe is None else recipe
    ppoc_kwargs = dict(recipe["ppoc"])
    n_envs = int(recipe.get("n_envs", 4) if n_envs is None else n_envs)
    if learning_rate is not None:
        if not (np.isfinite(learning_rate) and learning_rate > 0):
            raise ValueError(f"learning_rate must be > 0, got {learning_rate}")
        ppoc_kwargs["learning_rate"] = float(learning_rate)
    warm_start = warm_start or recipe.get("warm_start")
    if allowed and warm_start not in allowed:
        raise ValueError(f"warm_start of {task!r} must be one of {allowed}, got {warm_start!r}")
    last_level = recipe.get("max_level") if max_level is None else max_level
    # the failure rule of the PPOC env only: R2's reflex demonstrations keep the default
    failure_rule = recipe.get("failure")
    failure = {"failure": failure_rule} if failure_rule else {}
    # C1+'s weight w2 of the shaping term R_att (the maze env's reward otherwise)
    attract_weight = recipe.get("attract_weight") if task == "c1+" else None
    episode = recipe.get("episode", "paper") if task != "c1" else None
    reward_kind = recipe.get("reward", "paper")
    goal_timeout = recipe.get("goal_timeout") if episode == "goal" or task == "c1" else None
    last_obstacles = int(recipe.get("max_obstacle_level", 0)) if episode == "goal" else None
    # the env of the PPOC run: reward, goal timeout and (maze) one goal per episode in a
    # fresh obstacle field
    task_env: dict[str, Any] = {}
    default_reward = (GoalTrackingEnv if task == "c1" else ContactMazeEnv).default_config().reward
    reward_cfg = dataclasses.replace(default_reward, kind=reward_kind,
                                     gamma=float(ppoc_kwargs.get("gamma", 0.99)))
    if attract_weight is not None:
        reward_cfg = dataclasses.replace(reward_cfg, w_att=float(attract_weight))
    task_env["reward"] = reward_cfg
    if goal_timeout is not None:
        task_env["goal_timeout"] = float(goal_timeout)
    if episode == "goal":
        task_env.update(one_goal=True, obstacle_levels=True)
    eval_every = int(recipe.get("eval_every", 0) if eval_every is None else eval_every)
    eval_goals = int(recipe.get("eval_goals", 50) if eval_goals is None else eval_goals)
    if task != "c1" and c1_path is None:
        c1_path = str(policy_path("c1"))
    if task != "c1":  # refuse an untrusted zip before anything is written or spawned
        load_policy(c1_path, trust=trust)
    root = Path(run_dir)
    root.mkdir(parents=True, exist_ok=True)
    total = int(recipe["total_timesteps"] if total_timesteps is None else total_timesteps)
    every = int(checkpoint_every or recipe["checkpoint_every"])
    callbacks: list[BaseCallback] = []
    vec_wrapper = None
    if task == "c1":
        state = root / "curriculum.json"
        if level is not None and not state.exists():
            state.write_text(json.dumps({"level": int(level), "num_timesteps": 0}))
        env_fn = functools.partial(make_c1_env, 0, **task_env)
        if warm_start == "steering":
            teacher = c1_teacher(recipe.get("teacher_kf", C1_TEACHER_KF))
            config = SteeringWarmStart(env_fn, C1_OBS_SCALE, ppoc_kwargs,
                                       option=teacher.option, gain=teacher.gain,
                                       max_level=last_level,
                                       checkpoint_dir=root / "checkpoints",
                                       pattern=teacher.pattern, action_noise=C1_CLONE_NOISE)
        else:
            config = TrainConfig(PPOC, "MlpPolicy", ppoc_kwargs)
        callbacks.append(CurriculumCallback(state, last_level))
    elif task == "r2":
        if feedback not in ("af", "mpf"):
            raise ValueError(f"feedback must be 'af' or 'mpf', got {feedback!r}")
        # the frozen C1 runs once per step for all envs in this process (batched_c1)
        env_fn = functools.partial(make_r2_env, str(c1_path), feedback, True, trust,
                                   **failure, **task_env)
        vec_wrapper = functools.partial(BatchedC1VecEnv, c1_path=str(c1_path),
                                        scale=task_settings(task, c1_path).obs_scale(13),
                                        trust=trust)
        if warm_start == "reflex":
            settings = task_settings(task, c1_path)
            # demonstrations in one env that runs its own C1, with the run's reward and
            # episodes (the clone's critic is fitted to their returns)
            demo_env_fn = functools.partial(make_r2_env, str(c1_path), feedback, trust=trust,
                                            **task_env)
            config = ReflexWarmStart(demo_env_fn, MAZE_OBS_SCALE, ppoc_kwargs,
                                     regulator_scale=settings.regulator_scale,
                                     regulator_action=settings.regulator_action,
                                     steps=R2_CLONE_STEPS,
                                     action_noise=R2_CLONE_NOISE,
                                     checkpoint_dir=root / "checkpoints")
        else:
            config = TrainConfig(PPOC, "MlpPolicy", ppoc_kwargs)
    else:
        env_fn = functools.partial(make_maze_agent_env, "none", "none",
                                   **task_env_overrides(task_settings(task, c1_path)), **failure,
                                   **task_env)
        config = _WarmStartFromC1(str(c1_path), ppoc_kwargs, trust,
                                  checkpoint_dir=root / "checkpoints")
    # the controller settings travel with the run's checkpoints (snake.control.settings)
    record = {"task": task, "total_timesteps": total, "seed": seed, "n_envs": n_envs,
              "c1_path": _recorded_path(c1_path),
              "feedback": feedback if task == "r2" else None,
              "checkpoint_every": every, "settings": task_settings(task, c1_path).to_dict(),
              "env_overrides": TRAINING_ENV_EXTRAS, "ppoc": ppoc_kwargs,
              "warm_start": warm_start, "max_level": last_level, "failure": failure_rule,
              "teacher_kf": recipe.get("teacher_kf") if task == "c1" else None,
              "attract_weight": attract_weight, "episode": episode, "reward": reward_kind,
              "gamma_shaping": reward_cfg.gamma,
              "goal_timeout": goal_timeout, "max_obstacle_level": last_obstacles,
              "eval": {"every": eval_every, "goals": eval_goals, "seed": VALIDATION_SEED}
              if eval_every else None}
    record_run(root, record, restart=restart)  # once per run; resumes go to history.jsonl
    if episode == "goal":
        callbacks.append(CurriculumCallback(root / "obstacles.json", last_obstacles,
                                            threshold=OBSTACLE_THRESHOLD, prefix="obstacles"))
    callbacks.append(GoalStatsCallback(root))
    if eval_every:
        callbacks.append(_validation(task, root, eval_every, eval_goals, feedback, c1_path,
                                     last_level, eval_workers))
    log.info("training %s for %d env steps in %s", task, total, root)
    return train(config, env_fn, total, n_envs=n_envs, seed=seed, log_dir=root,
                 checkpoint_every=every, resume=True, vec_env=vec_env, progress=progress,
                 callbacks=callbacks, keep_checkpoints=None, restart=restart,
                 vec_wrapper=vec_wrapper)
