"""Training driver: vectorized envs, logging, atomic checkpoints, resume, progress.

Layout of ``log_dir``::

    log_dir/
      checkpoints/ckpt_<num_timesteps:012d>.zip   atomic (written to a temp file, renamed)
      logs/run_<k>/progress.csv, log.txt, events.*  one folder per (re)start; tensorboard
                                                    events only if tensorboard is installed
      final_model.zip                              written when total_timesteps is reached

Checkpoints are written at rollout boundaries (after the policy update), every
``checkpoint_every`` env steps rounded up to a multiple of the rollout size
``n_steps * n_envs``; an interrupted run that is restarted with ``resume=True`` continues
from the newest readable checkpoint and so loses at most one checkpoint interval.
"""

from __future__ import annotations

import functools
import importlib.util
import logging
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from snake.fileio import atomic_open
from snake.learning.grouped_vec_env import GroupedSubprocVecEnv
from snake.learning.ppoc import PPOC

__all__ = [
    "AtomicCheckpointCallback",
    "LoggingProgressCallback",
    "TotalStepsProgressBar",
    "TrainConfig",
    "available_cpus",
    "checkpoint_path",
    "find_latest_checkpoint",
    "has_progress_bar",
    "has_tensorboard",
    "train",
]

logger = logging.getLogger(__name__)

_CKPT_RE = re.compile(r"^ckpt_(\d+)\.zip$")


def has_tensorboard() -> bool:
    """True if the ``tensorboard`` package is importable (SB3's tensorboard writer needs it)."""
    return importlib.util.find_spec("tensorboard") is not None


def has_progress_bar() -> bool:
    """True if ``tqdm`` and ``rich`` are importable (SB3's ``progress_bar=True`` needs both)."""
    return all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))


@dataclass
class TrainConfig:
    """Factory of a fresh model from an env.

    Parameters
    ----------
    algo_class : type, default PPOC
        SB3 algorithm class (must implement ``save``/``load``).
    policy : str or type, default "MlpPolicy"
    algo_kwargs : dict
        Keyword arguments of ``algo_class`` (e.g. ``n_steps``, ``deliberation_cost``).
    """

    algo_class: type[BaseAlgorithm] = PPOC
    policy: str | type = "MlpPolicy"
    algo_kwargs: dict[str, Any] = field(default_factory=dict)

    def __call__(self, env: VecEnv, seed: int | None = None) -> BaseAlgorithm:
        """Build the model on ``env`` (``seed`` is used unless ``algo_kwargs`` sets one)."""
        kwargs = {"seed": seed, **self.algo_kwargs}
        return self.algo_class(self.policy, env, **kwargs)


def _atomic_save(model: BaseAlgorithm, path: Path) -> None:
    """Save ``model`` to ``path`` in one step (:func:`snake.fileio.atomic_open`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        model.save(f)


def list_checkpoints(checkpoint_dir: str | os.PathLike) -> list[tuple[int, Path]]:
    """Checkpoints in ``checkpoint_dir`` as ``(num_timesteps, path)``, oldest first."""
    d = Path(checkpoint_dir)
    if not d.is_dir():
        return []
    found = []
    for p in d.iterdir():
        m = _CKPT_RE.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def checkpoint_path(checkpoint_dir: str | os.PathLike, num_timesteps: int) -> Path:
    """``<checkpoint_dir>/ckpt_<num_timesteps, 12 digits>.zip``, the name the run lists."""
    return Path(checkpoint_dir) / f"ckpt_{int(num_timesteps):012d}.zip"


def find_latest_checkpoint(checkpoint_dir: str | os.PathLike) -> Path | None:
    """Newest checkpoint file by timestep count, or None."""
    ckpts = list_checkpoints(checkpoint_dir)
    return ckpts[-1][1] if ckpts else None


class AtomicCheckpointCallback(BaseCallback):
    """Save ``ckpt_<num_timesteps>.zip`` atomically every ``save_every`` env steps.

    Saving happens at the start of a rollout, i.e. after the previous policy update, so a
    checkpoint holds the parameters that belong to its step count.

    Parameters
    ----------
    save_every : int
        Interval in env steps (summed over envs), > 0.
    checkpoint_dir : str or os.PathLike
    keep : int or None, default None
        Keep only the newest ``keep`` checkpoints (None keeps all).
    """

    def __init__(
        self, save_every: int, checkpoint_dir: str | os.PathLike, keep: int | None = None
    ) -> None:
        super().__init__()
        if save_every <= 0:
            raise ValueError("save_every must be > 0")
        self.save_every = int(save_every)
        self.checkpoint_dir = Path(checkpoint_dir)
        self.keep = keep
        self._last_saved = 0

    def _init_callback(self) -> None:
        self._last_saved = self.model.num_timesteps

    def save_now(self) -> Path:
        """Write a checkpoint for the current ``num_timesteps`` and prune old ones."""
        n = self.model.num_timesteps
        path = checkpoint_path(self.checkpoint_dir, n)
        _atomic_save(self.model, path)
        self._last_saved = n
        logger.info("checkpoint %s", path)
        if self.keep is not None:
            for _, old in list_checkpoints(self.checkpoint_dir)[: -self.keep]:
                old.unlink(missing_ok=True)
        return path

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps - self._last_saved >= self.save_every:
            self.save_now()

    def _on_step(self) -> bool:
        return True


class TotalStepsProgressBar(BaseCallback):
    """A tqdm bar of the run's total env steps: a resumed run starts at its checkpoint's
    count (SB3's own bar counts only the steps of this call).

    Parameters
    ----------
    total_timesteps : int
        Target ``num_timesteps`` at the end of training.
    """

    def __init__(self, total_timesteps: int) -> None:
        super().__init__()
        self.total_timesteps = int(total_timesteps)
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm.rich import tqdm

        self.bar = tqdm(total=self.total_timesteps, initial=self.model.num_timesteps,
                        unit="steps")

    def _on_step(self) -> bool:
        self.bar.update(self.model.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.refresh()
        self.bar.close()


class LoggingProgressCallback(BaseCallback):
    """Progress via :mod:`logging` (used when tqdm/rich are missing).

    Parameters
    ----------
    total_timesteps : int
        Target ``num_timesteps`` at the end of training.
    n_reports : int, default 10
        Number of evenly spaced progress messages.
    """

    def __init__(self, total_timesteps: int, n_reports: int = 10) -> None:
        super().__init__()
        self.total_timesteps = int(total_timesteps)
        self.n_reports = max(1, int(n_reports))
        self._next = 0

    def _on_training_start(self) -> None:
        self._next = self.model.num_timesteps + self.total_timesteps // self.n_reports

    def _on_step(self) -> bool:
        if self.model.num_timesteps >= self._next:
            logger.info(
                "progress %d / %d env steps (%.0f %%)",
                self.model.num_timesteps,
                self.total_timesteps,
                100.0 * self.model.num_timesteps / max(self.total_timesteps, 1),
            )
            self._next += max(1, self.total_timesteps // self.n_reports)
        return True


def available_cpus() -> int:
    """The CPUs this process may use (its affinity set on Linux, else all of them)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _make_env(
    env: str | Callable[[], gym.Env],
    n_envs: int,
    seed: int,
    vec_env: str,
    env_kwargs: dict[str, Any] | None,
    n_workers: int | None = None,
) -> VecEnv:
    if vec_env not in ("subproc", "dummy"):
        raise ValueError(f"vec_env must be 'subproc' or 'dummy', got {vec_env!r}")
    workers = min(n_envs, n_workers or available_cpus())
    if workers < 1:
        raise ValueError(f"n_workers must be >= 1, got {n_workers}")
    cls: type[VecEnv] = DummyVecEnv
    vec_kwargs: dict[str, Any] = {}
    if vec_env == "subproc" and n_envs > 1 and workers > 1:
        # a group of envs per core, the main process stepping one of them
        cls = GroupedSubprocVecEnv
        vec_kwargs["n_workers"] = workers
    # SB3 passes render_mode="rgb_array" to gym.make for string ids; envs without
    # rendering then warn, so build the factory here instead
    env_fn = functools.partial(gym.make, env) if isinstance(env, str) else env
    return make_vec_env(env_fn, n_envs=n_envs, seed=seed, vec_env_cls=cls, env_kwargs=env_kwargs,
                        vec_env_kwargs=vec_kwargs)


def _stop_workers(venv: VecEnv) -> None:
    """After Ctrl-C: end the worker processes without waiting for their replies.

    An interrupt inside ``step_wait`` leaves some replies read and others not, and
    SB3's ``close`` then waits for a reply from every worker, forever. The envs hold
    no state worth saving, so the workers are terminated instead.
    """
    venv = venv.unwrapped
    if isinstance(venv, GroupedSubprocVecEnv) and not venv.closed:
        for process in venv.processes:
            process.terminate()
        for process in venv.processes:
            process.join(5.0)
        venv.closed = True  # close() is then a no-op


def train(
    config: TrainConfig | Callable[..., BaseAlgorithm],
    env: str | Callable[[], gym.Env],
    total_timesteps: int,
    n_envs: int = 4,
    seed: int = 0,
    log_dir: str | os.PathLike = "runs/ppoc",
    checkpoint_every: int = 50_000,
    resume: bool = True,
    vec_env: str = "subproc",
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
    callbacks: Sequence[BaseCallback] = (),
    keep_checkpoints: int | None = 5,
    verbose: int = 0,
    restart: bool = False,
    vec_wrapper: Callable[[VecEnv], VecEnv] | None = None,
    n_workers: int | None = None,
) -> BaseAlgorithm:
    """Train (or resume training) until ``num_timesteps >= total_timesteps``.

    Parameters
    ----------
    config : TrainConfig or callable
        ``config(vec_env, seed=seed) -> model`` building a fresh model.
    env : str or callable
        gymnasium id (``"module:Name-v0"`` works) or a no-argument env factory
        (picklable: worker processes build their envs with it).
    total_timesteps : int
        Final env-step count (summed over envs), counted across resumes.
    n_envs : int, default 4
    seed : int, default 0
        Seed of the model and of the envs (env seeds are offset by the resumed step
        count so that a resumed run does not replay the same episodes).
    log_dir : str or os.PathLike
        Root of checkpoints and logs (see module docstring).
    checkpoint_every : int, default 50000
        Env steps between checkpoints, rounded up to a multiple of ``n_steps * n_envs``.
    resume : bool, default True
        Continue from the newest readable checkpoint in ``log_dir/checkpoints``.
    vec_env : {"subproc", "dummy"}, default "subproc"
        :class:`~snake.learning.grouped_vec_env.GroupedSubprocVecEnv` (if ``n_envs > 1``
        and more than one worker) or ``DummyVecEnv``.
    env_kwargs : dict, optional
        Passed to the env factory / ``gym.make``.
    progress : bool, default True
        SB3's progress bar if tqdm and rich are installed, else :class:`LoggingProgressCallback`.
    callbacks : sequence of BaseCallback
        Extra callbacks (e.g. evaluation, early stop).
    keep_checkpoints : int or None, default 5
        Newest checkpoints kept on disk.
    verbose : int, default 0
        ``>= 1`` also logs SB3's tables to stdout.
    restart : bool, default False
        Move existing checkpoints aside (``checkpoints.old-<unix time>``) and start
        afresh. Without it, a checkpoint set none of which can be read is an error
        (ValueError): training never silently starts over from random weights.
    vec_wrapper : callable, optional
        ``vec_wrapper(venv) -> VecEnv`` wraps the vector env before the model sees it
        (e.g. :class:`snake.training.batched_c1.BatchedC1VecEnv`).
    n_workers : int, optional
        Processes that step the envs of ``vec_env="subproc"`` (default: the CPUs this
        process may use): the main process steps one group of envs and ``n_workers - 1``
        worker processes one group each
        (:class:`snake.learning.grouped_vec_env.GroupedSubprocVecEnv`).

    Returns
    -------
    BaseAlgorithm
        The trained model (``num_timesteps >= total_timesteps`` unless a callback stopped it).
    """
    root = Path(log_dir)
    ckpt_dir = root / "checkpoints"
    root.mkdir(parents=True, exist_ok=True)

    latest_steps = 0
    latest: Path | None = None
    if restart and list_checkpoints(ckpt_dir):
        aside = root / f"checkpoints.old-{int(time.time())}"
        ckpt_dir.rename(aside)
        logger.warning("--restart: moved the checkpoints to %s; training starts afresh", aside)
    if resume:
        for steps, path in reversed(list_checkpoints(ckpt_dir)):
            latest, latest_steps = path, steps
            break

    venv = _make_env(env, n_envs, seed + latest_steps, vec_env, env_kwargs, n_workers)
    if vec_wrapper is not None:
        venv = vec_wrapper(venv)
    model = config(venv, seed=seed)
    if latest is not None:
        algo_class = type(model)
        for steps, path in reversed(list_checkpoints(ckpt_dir)):
            try:
                model = algo_class.load(path, env=venv, device=model.device)
            except Exception as err:  # a truncated/corrupt file: fall back to an older one
                # one line (the cause's own message), no traceback: it is the file, not a bug
                logger.error("cannot read checkpoint %s (%s: %s), trying an older one", path,
                             type(err).__name__, err)
                continue
            logger.info("resuming from %s at %d env steps", path, model.num_timesteps)
            latest_steps = steps
            break
        else:
            venv.close()
            raise ValueError(
                f"{ckpt_dir}: none of the {len(list_checkpoints(ckpt_dir))} checkpoints can "
                "be read (see the errors above); pass --restart (restart=True) to move them "
                "aside and train afresh")

    formats = ["csv", "log"]
    if has_tensorboard():
        formats.append("tensorboard")
    if verbose >= 1:
        formats.append("stdout")
    remaining = int(total_timesteps) - int(model.num_timesteps)
    if remaining <= 0:
        logger.info("already trained for %d >= %d env steps", model.num_timesteps, total_timesteps)
        venv.close()
        return model
    run_idx = len(list((root / "logs").glob("run_*"))) if (root / "logs").is_dir() else 0
    run_logger = configure(str(root / "logs" / f"run_{run_idx}"), formats)
    model.set_logger(run_logger)

    rollout = int(getattr(model, "n_steps", 1)) * venv.num_envs
    interval = max(rollout, -(-int(checkpoint_every) // rollout) * rollout)
    cb: list[BaseCallback] = [AtomicCheckpointCallback(interval, ckpt_dir, keep_checkpoints)]
    if progress:
        cb.append(TotalStepsProgressBar(int(total_timesteps)) if has_progress_bar()
                  else LoggingProgressCallback(int(total_timesteps)))
    cb.extend(callbacks)

    try:
        model.learn(
            remaining,
            callback=CallbackList(cb),
            reset_num_timesteps=latest is None,
        )
        if model.num_timesteps >= total_timesteps:
            cb[0].save_now()  # type: ignore[attr-defined]
            _atomic_save(model, root / "final_model.zip")
    except KeyboardInterrupt:
        logger.warning("interrupted at %d env steps; re-run the command to resume from the "
                       "newest checkpoint in %s", model.num_timesteps, ckpt_dir)
        _stop_workers(venv)
        raise
    finally:
        venv.close()
        run_logger.close()
        # the returned model logs nowhere until the caller sets a logger
        model.set_logger(Logger(folder=None, output_formats=[]))
    return model
