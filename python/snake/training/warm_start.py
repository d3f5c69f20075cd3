"""Behaviour-cloning warm starts (C1 from a steering law, R2 from the local reflex).

PPOC starts from a policy that imitates a teacher, then fine-tunes on the recipe's reward
(noisy behaviour cloning: M. Laskey et al., "DART: Noise Injection for Robust Imitation
Learning", CoRL 2017):

* C1's teacher is the steering law along the CPG's steering pattern at one K_f option
  (:func:`snake.training.train_tasks.c1_teacher`), so the clone starts in the teacher's
  basin: a steering bias at the teacher's K_f.
* R2's teacher, :class:`ReflexTeacher`, is the paper's local reflex written as an R2 action
  of the env's mapping (:func:`snake.encode_regulator_action`, exact with the independent
  mapping), so PPO starts at the reflex's behaviour on the triggered links (see
  :func:`snake.regulator_feedback`) instead of the decoder's neutral output.

Why these two starts (what PPOC from random weights reached): docs/controllers.md,
"Training"; the measurements: docs/history/measurements-in-docstrings.md.

What is fitted (:func:`behaviour_clone`), on states the teacher visits in the learner's own
training env (:func:`collect_demonstrations`, optionally with noise on the executed action,
DART-style, so the data covers the states near the teacher's path that the learner's
exploration visits):

* the teacher option's Gaussian mean -> the teacher's action (MSE),
* the policy over options -> the teacher's option (cross-entropy),
* that option's termination probability -> ``beta_target`` (binary cross-entropy; low, so
  the option is kept),
* every option value ``Q(s, o)`` -> the teacher's discounted return from ``s`` (MSE), so
  PPOC's first advantages come from a critic of the behaviour it starts from.

The other options' mean heads are not fitted (their outputs move only through the shared
policy trunk).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import snake
from snake.control.settings import REGULATOR_ACTIONS, ControllerSettings
from snake.envs.tonic import HeadingTonicPolicy
from snake.learning.ppoc import PPOC
from snake.learning.train import _atomic_save, checkpoint_path, find_latest_checkpoint

log = logging.getLogger(__name__)
#: The settings new policies train with: the R2 teacher's default mapping and scale.
_TRAINING_SETTINGS = ControllerSettings()

__all__ = [
    "CloneWarmStart",
    "Demonstrations",
    "ReflexTeacher",
    "ReflexWarmStart",
    "SteeringWarmStart",
    "behaviour_clone",
    "collect_demonstrations",
]


@dataclass
class Demonstrations:
    """Teacher data in the learner's (scaled) observation space.

    Attributes
    ----------
    obs : numpy.ndarray, shape (N, obs_dim), float32
        Scaled observations the learner sees.
    actions : numpy.ndarray, shape (N, A), float32
        Teacher's actions in [-1, 1] (C1: 4 tonic inputs; R2: its mapping's regulator
        actions, 8 or 4).
    option : int
        Teacher's (constant) option index.
    returns : numpy.ndarray, shape (N,), float32
        Discounted return of the teacher from each state, summed to the end of its segment
        (episode end, time limit or the end of a level's steps). Cuts by the time limit or
        the level end are treated as episode ends, so the targets are biased low within
        ~``1/(1 - gamma)`` steps of a cut (PPOC bootstraps there); the critic is only a
        starting point for fine-tuning.
    """

    obs: np.ndarray
    actions: np.ndarray
    option: int
    returns: np.ndarray

    def __len__(self) -> int:
        return int(self.obs.shape[0])


def collect_demonstrations(env_fn: Callable[[], gym.Env], teacher: Callable,
                           obs_scale: np.ndarray, steps_per_level: int,
                           levels: range | None, seed: int = 0, gamma: float = 0.99,
                           action_noise: float = 0.0) -> Demonstrations:
    """Roll the teacher out in the learner's training env.

    Parameters
    ----------
    env_fn : callable
        Makes the learner's env: scaled observations, flat ``[a_1..a_A, option]`` actions
        and, if ``levels`` is given, ``set_level`` (:func:`snake.training.train_tasks.make_c1_env`,
        :func:`~snake.training.train_tasks.make_r2_env`).
    teacher : callable
        ``teacher(raw_obs) -> (action (A,) in [-1, 1], option index, termination)``, on the
        raw observation (``obs * obs_scale``), with an ``option`` attribute.
    obs_scale : numpy.ndarray, shape (obs_dim,)
        Divisors the env applied to its raw observation.
    steps_per_level : int
        Env steps recorded at each level (or in all, when ``levels`` is None).
    levels : range or None
        Curriculum levels visited; None: the env as it is, one block of steps.
    seed : int
        Seeds the env resets and the action noise.
    gamma : float
        Discount of the returns.
    action_noise : float
        Std of the Gaussian noise added to the executed action (clipped to [-1, 1]); the
        recorded label is the teacher's clean action.

    Returns
    -------
    Demonstrations
    """
    if steps_per_level <= 0:
        raise ValueError(f"steps_per_level must be > 0, got {steps_per_level}")
    if not action_noise >= 0.0:
        raise ValueError(f"action_noise must be >= 0, got {action_noise}")
    rng = np.random.default_rng(seed)
    env = env_fn()
    obs_rows, act_rows, returns = [], [], []
    try:
        for k, level in enumerate([None] if levels is None else levels):
            if level is not None:
                env.set_level(level)
            obs, _ = env.reset(seed=seed + k)
            rewards: list[float] = []
            for t in range(steps_per_level):
                action, option, _ = teacher(obs * obs_scale)
                obs_rows.append(obs)
                act_rows.append(action)
                executed = np.asarray(action, float)
                if action_noise > 0.0:
                    executed = np.clip(executed + action_noise * rng.standard_normal(
                        executed.shape), -1.0, 1.0)
                obs, r, terminated, truncated, _ = env.step(
                    np.append(executed, option).astype(np.float32))
                rewards.append(float(r))
                last = t == steps_per_level - 1
                if terminated or truncated or last:
                    returns.extend(_discounted(rewards, gamma))
                    rewards = []
                    if not last:  # the next level starts with its own seeded reset
                        obs, _ = env.reset()
    finally:
        env.close()
    return Demonstrations(np.asarray(obs_rows, np.float32), np.asarray(act_rows, np.float32),
                          int(teacher.option), np.asarray(returns, np.float32))


def _discounted(rewards: list[float], gamma: float) -> list[float]:
    out, g = [0.0] * len(rewards), 0.0
    for i in range(len(rewards) - 1, -1, -1):
        g = rewards[i] + gamma * g
        out[i] = g
    return out


def behaviour_clone(model, demos: Demonstrations, epochs: int = 30, batch_size: int = 256,
                    learning_rate: float = 1e-3, beta_target: float = 0.05,
                    seed: int = 0, history: list | None = None) -> dict[str, float]:
    """Fit the heads of a PPOC policy to the teacher (see the module docstring).

    Parameters
    ----------
    model : snake.learning.ppoc.PPOC
        Its policy is updated in place (its own optimizer is left untouched).
    demos : Demonstrations
    epochs, batch_size, learning_rate
        Adam on the sum of the four losses.
    beta_target : float
        Termination probability the teacher's option is fitted to, in (0, 1).
    seed : int
    history : list, optional
        Gets one dict of mean losses per epoch appended.

    Returns
    -------
    dict
        Final-epoch mean losses: ``mean_mse``, ``option_ce``, ``beta_bce``, ``q_mse``.
    """
    import torch as th
    import torch.nn.functional as nnf

    if not 0.0 < beta_target < 1.0:
        raise ValueError(f"beta_target must be in (0, 1), got {beta_target}")
    if epochs < 1:
        raise ValueError(f"epochs must be >= 1, got {epochs}")
    policy = model.policy
    if not 0 <= demos.option < policy.n_options:
        raise ValueError(f"teacher option {demos.option} is not one of the "
                         f"{policy.n_options} options")
    policy.set_training_mode(True)
    obs = th.as_tensor(demos.obs)
    act = th.as_tensor(demos.actions)
    ret = th.as_tensor(demos.returns)
    o = demos.option
    target_option = th.full((len(demos),), o, dtype=th.long)
    with th.no_grad():  # start the critic at the mean return: Adam's small steps would
        policy.q_head.bias.fill_(float(ret.mean()))  # take thousands of updates to get there
    optimizer = th.optim.Adam(policy.parameters(), lr=learning_rate)
    gen = th.Generator().manual_seed(int(seed))
    sums: dict[str, float] = {}
    for epoch in range(int(epochs)):
        sums = dict.fromkeys(("mean_mse", "option_ce", "beta_bce", "q_mse"), 0.0)
        batches = 0
        for idx in th.randperm(len(demos), generator=gen).split(batch_size):
            h = policy.heads(obs[idx])
            losses = {
                "mean_mse": nnf.mse_loss(h.mean[:, o], act[idx]),
                "option_ce": nnf.cross_entropy(h.option_logits, target_option[idx]),
                "beta_bce": nnf.binary_cross_entropy(h.beta[:, o],
                                                   th.full_like(h.beta[:, o], beta_target)),
                "q_mse": nnf.mse_loss(h.q, ret[idx, None].expand_as(h.q)),
            }
            optimizer.zero_grad()
            sum(losses.values()).backward()
            optimizer.step()
            for key, value in losses.items():
                sums[key] += float(value.detach())
            batches += 1
        sums = {k: v / batches for k, v in sums.items()}
        if history is not None:
            history.append(dict(sums))
        if epoch == 0 or epoch == epochs - 1:
            log.info("behaviour cloning epoch %d/%d: %s", epoch + 1, epochs,
                     ", ".join(f"{k} {v:.4f}" for k, v in sums.items()))
    policy.set_training_mode(False)
    return sums


class ReflexTeacher:
    """The local reflex as an R2 action of the env's mapping (:func:`snake.local_reflex`).

    For link i the reflex gives ``(p_e, p_f)`` with ``p_e + p_f`` about 1 where a sensor of
    its set D_i touches (the paper's rule) and 0 elsewhere. The action is its encoding
    :func:`snake.encode_regulator_action` over the env's action scale,
    ``a = encode(p_e, p_f, regulator_action, q_min) / regulator_scale``:

    * ``"independent"`` (8 actions): ``[p_e, p_f] / regulator_scale``, which the decoder
      maps back to the reflex's p exactly, zero on links no sensor of D_i touches;
    * ``"paper"`` (4 actions, ``p_e + p_f = 1``): the reflex's share
      ``q = p_e / (p_e + p_f)``, clipped to ``[q_min, 1 - q_min]``, as ``logit(q)`` (a
      one-sided reflex becomes ``p_e`` = 0.98 at the default ``q_min``); 0 on links without
      contact, which the decoder makes ``p_e = p_f = 0.5`` where the trigger fires (a body
      pressed equally on both sides: N = 0, the trigger's readings' norm > 0).

    Parameters
    ----------
    regulator_scale : float, optional
        The env's ``EnvConfig.regulator_scale`` (default: the training settings').
    q_min : float
        Share clip of the paper's mapping, in (0, 0.5).
    contact_slice : slice
        Where N (5,) sits in the raw maze observation (``zeta_15:19``).
    regulator_action : {"paper", "independent"}, optional
        The env's ``EnvConfig.regulator_action`` (default: the training settings').
    """

    option = 0  #: R2 has one option

    def __init__(self, regulator_scale: float = _TRAINING_SETTINGS.regulator_scale,
                 q_min: float = 0.02, contact_slice: slice = slice(14, 19),
                 regulator_action: str = _TRAINING_SETTINGS.regulator_action) -> None:
        if not regulator_scale > 0:
            raise ValueError(f"regulator_scale must be > 0, got {regulator_scale}")
        if not 0.0 < q_min < 0.5:
            raise ValueError(f"q_min must be in (0, 0.5), got {q_min}")
        if regulator_action not in REGULATOR_ACTIONS:
            raise ValueError(f"regulator_action must be one of {REGULATOR_ACTIONS}, "
                             f"got {regulator_action!r}")
        self.regulator_scale = float(regulator_scale)
        self.q_min = float(q_min)
        self.contact_slice = contact_slice
        self.regulator_action = regulator_action

    def __call__(self, maze_obs: np.ndarray) -> tuple[np.ndarray, int, float]:
        """``(action (A,) in [-1, 1], 0, 0.0)`` for the raw maze observation (19,).

        A = ``snake.regulator_action_size(regulator_action)`` (8 or 4).
        """
        p_e, p_f = snake.local_reflex(np.asarray(maze_obs, float)[self.contact_slice])
        a = snake.encode_regulator_action(p_e, p_f, self.regulator_action, self.q_min)
        return np.clip(a / self.regulator_scale, -1.0, 1.0), self.option, 0.0

    def describe(self) -> dict[str, Any]:
        """Settings for the warm-start log."""
        return {"teacher": "local_reflex", "regulator_action": self.regulator_action,
                "regulator_scale": self.regulator_scale, "q_min": self.q_min}


class CloneWarmStart:
    """Model factory of :func:`snake.learning.train.train`: PPOC cloned from a teacher.

    Parameters
    ----------
    env_fn : callable
        The learner's env factory.
    obs_scale : numpy.ndarray
        Observation divisors of that env.
    kwargs : dict
        PPOC keyword arguments.
    teacher : callable
        See :func:`collect_demonstrations`; ``teacher.describe()`` (if present) goes to the log.
    levels : range or None
        Curriculum levels of the demonstrations (None: the env as it is).
    steps_per_level : int
    epochs : int
    action_noise : float
        Executed-action noise of the demonstrations (:func:`collect_demonstrations`).
    checkpoint_dir : str or os.PathLike, optional
        The run's checkpoint folder. If it holds checkpoints (a run being resumed), the
        cloning is skipped: :func:`train` with ``resume=True`` (as ``run_recipe`` calls it)
        loads the newest checkpoint into the fresh model anyway. Otherwise the clone is
        saved there as ``ckpt_000000000000.zip`` (the policy before any PPOC update) and
        its log as ``../warm_start.json`` (data size, losses per epoch, wall time).
    """

    def __init__(self, env_fn: Callable[[], gym.Env], obs_scale: np.ndarray,
                 kwargs: dict[str, Any], teacher: Callable, levels: range | None,
                 steps_per_level: int = 3000, epochs: int = 30, action_noise: float = 0.0,
                 checkpoint_dir: str | Path | None = None) -> None:
        self.env_fn = env_fn
        self.obs_scale = np.asarray(obs_scale, np.float32)
        self.kwargs = kwargs
        self.teacher = teacher
        self.levels = levels
        self.steps_per_level = int(steps_per_level)
        self.epochs = int(epochs)
        self.action_noise = float(action_noise)
        self.checkpoint_dir = Path(checkpoint_dir) if checkpoint_dir else None

    def describe_teacher(self) -> dict[str, Any]:
        """The teacher's settings for the log."""
        describe = getattr(self.teacher, "describe", None)
        return describe() if callable(describe) else {"teacher": type(self.teacher).__name__}

    def __call__(self, venv, seed: int | None = None):
        model = PPOC("MlpPolicy", venv, seed=seed, **self.kwargs)
        ckpt = self.checkpoint_dir
        if ckpt is not None and find_latest_checkpoint(ckpt) is not None:
            log.info("warm start skipped: resuming from the checkpoints in %s", ckpt)
            return model  # train() resumes from it, or fails if none can be read
        levels = "-" if self.levels is None else f"{self.levels[0]}-{self.levels[-1]}"
        log.info("warm start: %d teacher steps per level, levels %s, action noise %g (%s)",
                 self.steps_per_level, levels, self.action_noise, self.describe_teacher())
        start = time.perf_counter()
        demos = collect_demonstrations(self.env_fn, self.teacher, self.obs_scale,
                                       self.steps_per_level, self.levels,
                                       seed=int(seed or 0), gamma=float(model.gamma),
                                       action_noise=self.action_noise)
        history: list[dict[str, float]] = []
        behaviour_clone(model, demos, epochs=self.epochs, seed=int(seed or 0),
                        history=history)
        wall = time.perf_counter() - start
        if ckpt is not None:
            _atomic_save(model, checkpoint_path(ckpt, 0))
            log_file = ckpt.parent / "warm_start.json"
            log_file.write_text(json.dumps({
                "teacher": self.describe_teacher(),
                "levels": None if self.levels is None else [self.levels[0], self.levels[-1]],
                "action_noise": self.action_noise, "samples": len(demos),
                "epochs": self.epochs, "wall_time_s": round(wall, 1), "losses": history},
                indent=1))
        log.info("warm start done in %.0f s", wall)
        return model


class SteeringWarmStart(CloneWarmStart):
    """C1 cloned from the steering teacher (:class:`snake.envs.tonic.HeadingTonicPolicy`).

    Parameters
    ----------
    env_fn, obs_scale, kwargs, steps_per_level, epochs, checkpoint_dir
        See :class:`CloneWarmStart`.
    option : int
        Teacher's option index (its K_f).
    gain : float
        Teacher's steering gain [1/rad].
    max_level : int
        Demonstrations at curriculum levels ``0..max_level``.
    pattern : tuple of float, optional
        Teacher's per-link steering direction (:class:`HeadingTonicPolicy`).
    action_noise : float
        Executed-action noise of the demonstrations (:func:`collect_demonstrations`).
    """

    def __init__(self, env_fn: Callable[[], gym.Env], obs_scale: np.ndarray,
                 kwargs: dict[str, Any], option: int, gain: float = 2.0, max_level: int = 6,
                 steps_per_level: int = 3000, epochs: int = 30,
                 checkpoint_dir: str | Path | None = None,
                 pattern: tuple[float, ...] | None = None, action_noise: float = 0.0) -> None:
        teacher = HeadingTonicPolicy(gain=gain, option=option, pattern=pattern)
        super().__init__(env_fn, obs_scale, kwargs, teacher, range(int(max_level) + 1),
                         steps_per_level, epochs, action_noise, checkpoint_dir)

    def describe_teacher(self) -> dict[str, Any]:
        return {"gain": self.teacher.gain, "option": self.teacher.option,
                "pattern": None if self.teacher.pattern is None else list(self.teacher.pattern)}


class ReflexWarmStart(CloneWarmStart):
    """R2 cloned from the local reflex (:class:`ReflexTeacher`) in the maze.

    Parameters
    ----------
    env_fn, obs_scale, kwargs, epochs, action_noise, checkpoint_dir
        See :class:`CloneWarmStart`.
    regulator_scale : float, optional
        The env's ``EnvConfig.regulator_scale`` (default: the training settings').
    steps : int
        Demonstration steps (one env, goals resampled as in training).
    regulator_action : {"paper", "independent"}, optional
        The env's ``EnvConfig.regulator_action`` (default: the training settings').
    """

    def __init__(self, env_fn: Callable[[], gym.Env], obs_scale: np.ndarray,
                 kwargs: dict[str, Any],
                 regulator_scale: float = _TRAINING_SETTINGS.regulator_scale,
                 steps: int = 24_000, epochs: int = 30, action_noise: float = 0.0,
                 checkpoint_dir: str | Path | None = None,
                 regulator_action: str = _TRAINING_SETTINGS.regulator_action) -> None:
        teacher = ReflexTeacher(regulator_scale, regulator_action=regulator_action)
        super().__init__(env_fn, obs_scale, kwargs, teacher, None, steps, epochs,
                         action_noise, checkpoint_dir)
