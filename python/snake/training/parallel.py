"""Evaluation trials in parallel processes: what ``snake eval`` and ``snake sweep eval`` run.

Each trial is :func:`snake.training.evaluate.run_trial` (the serial evaluation's own trial),
seeded ``seed + i`` as there; a trial rebuilds the world and the controller's state from
its seed, so the trials of a method give the same :class:`EvalResult` whether they run one
after another in this process or spread over worker processes in any order (tested).

A worker process loads each method's controller and env once (the first time it gets one
of its trials) and keeps them for the method's other trials. Workers are started with
``spawn`` (no fork of a process that already holds PyTorch's thread pools) and run PyTorch
single-threaded, so ``workers`` processes use about ``workers`` cores. That pool is
:func:`run_in_processes`, which the experiments use for their own runs too.
"""

from __future__ import annotations

import atexit
import concurrent.futures as cf
import logging
import multiprocessing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from snake.control.controllers import METHODS, Controller, load_controller
from snake.learning.train import available_cpus
from snake.training.evaluate import EvalResult, Trial, evaluate, evaluate_controller, run_trial

log = logging.getLogger(__name__)

__all__ = ["EvalJob", "default_workers", "evaluate_jobs", "run_in_processes", "worker_env"]

T = TypeVar("T")


@dataclass(frozen=True)
class EvalJob:
    """The trials of one method: the arguments of :func:`snake.training.evaluate.evaluate`.

    Attributes
    ----------
    method : str
        One of :data:`snake.control.controllers.METHODS`.
    episodes : int
        Trials, seeded ``seed`` .. ``seed + episodes - 1``.
    seed : int
    task : {"maze", "free"}
    max_steps : int, optional
        Step limit of a trial (default: the env's).
    env_kwargs : dict
        Extra arguments of ``Controller.make_env``.
    controller_kwargs : dict
        Arguments of :func:`snake.control.load_controller` (``model_path``, ``c1_path``).
    """

    method: str
    episodes: int
    seed: int = 0
    task: str = "maze"
    max_steps: int | None = None
    env_kwargs: dict = field(default_factory=dict)
    controller_kwargs: dict = field(default_factory=dict)


def default_workers() -> int:
    """Worker processes of ``snake eval`` by default: the CPUs this process may use."""
    return available_cpus()


def evaluate_jobs(jobs: Sequence[EvalJob], workers: int = 1,
                  on_trial: Callable[[str, Trial], None] | None = None,
                  controllers: Sequence[Controller | None] | None = None) -> list[EvalResult]:
    """The :class:`EvalResult` of each job, its trials in seed order.

    Parameters
    ----------
    jobs : sequence of EvalJob
    workers : int
        Processes; 1 runs :func:`snake.training.evaluate.evaluate` here, one trial after
        another. More are capped at the number of trials.
    on_trial : callable, optional
        ``on_trial(method, trial)`` as each trial ends (in completion order).
    controllers : sequence of Controller or None, optional
        Per job, its controller if the caller has already loaded it (from the job's
        ``controller_kwargs``), else None: the serial run uses it instead of loading the
        policy again, and the pool's check before it starts skips it (each worker still
        loads its own copy).

    Returns
    -------
    list of EvalResult
        One per job, in the order of ``jobs``.

    Raises
    ------
    FileNotFoundError
        A job's policy file is missing (checked before any worker starts).
    """
    for job in jobs:
        if job.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {job.method!r}")
    loaded = list(controllers) if controllers is not None else [None] * len(jobs)
    if len(loaded) != len(jobs):
        raise ValueError(f"{len(loaded)} controllers for {len(jobs)} jobs")
    n_trials = sum(job.episodes for job in jobs)
    workers = max(1, min(int(workers), n_trials))
    if workers == 1:
        results = []
        for job, ctrl in zip(jobs, loaded, strict=True):
            done = (None if on_trial is None
                    else lambda trial, m=job.method: on_trial(m, trial))
            if ctrl is None:
                results.append(evaluate(job.method, job.episodes, job.seed, job.task,
                                        job.max_steps, job.env_kwargs, done,
                                        **job.controller_kwargs))
            else:
                results.append(evaluate_controller(ctrl, job.episodes, job.seed, job.task,
                                                   job.max_steps, job.env_kwargs, done))
        return results
    for job, ctrl in zip(jobs, loaded, strict=True):
        if ctrl is None:  # a missing or unreadable policy: one clear error, before the pool
            load_controller(job.method, **job.controller_kwargs)
    calls = [(k, job, job.seed + i) for k, job in enumerate(jobs) for i in range(job.episodes)]

    def done(i: int, trial: Trial) -> None:
        if on_trial is not None:
            on_trial(jobs[calls[i][0]].method, trial)

    by_job: list[list[Trial]] = [[] for _ in jobs]
    for (k, _, _), trial in zip(calls, run_in_processes(_worker_trial, calls, workers, done),
                                strict=True):
        by_job[k].append(trial)  # calls are in seed order
    return [EvalResult(job.method, job.task, trials)
            for job, trials in zip(jobs, by_job, strict=True)]


def run_in_processes(function: Callable[..., T], calls: Sequence[tuple], workers: int,
                     on_result: Callable[[int, T], None] | None = None) -> list[T]:
    """``[function(*args) for args in calls]``, spread over ``workers`` spawned processes.

    Parameters
    ----------
    function : callable
        A module-level function (pickled by name into the workers); each worker runs
        PyTorch single-threaded and may keep state between calls in module globals.
    calls : sequence of tuple
        Its positional arguments, one tuple per call (picklable).
    workers : int
        Processes (at least 1; a pool is started even for 1).
    on_result : callable, optional
        ``on_result(i, result)`` as call ``i`` ends (in completion order).

    Returns
    -------
    list
        The results, in the order of ``calls``. On an error or Ctrl-C the queued calls are
        dropped and the running ones finish before it propagates.
    """
    results: list = [None] * len(calls)
    pool = cf.ProcessPoolExecutor(max_workers=max(1, int(workers)),
                                  mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_init_worker)
    try:
        futures = {pool.submit(function, *args): i for i, args in enumerate(calls)}
        for fut in cf.as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if on_result is not None:
                on_result(i, results[i])
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return results


#: Per process: key -> (controller, env), built on first use and closed at exit.
_WORKER_STATE: dict[object, tuple] = {}


def _init_worker() -> None:
    import torch

    # one core per worker: the pool's size is the parallelism
    torch.set_num_threads(1)


def _close_worker_envs() -> None:
    for _, env in _WORKER_STATE.values():
        env.close()
    _WORKER_STATE.clear()


def worker_env(key: object, build: Callable[[], tuple]) -> tuple:
    """The ``(controller, env)`` of ``key`` in this process, from ``build()`` the first time.

    A worker of :func:`run_in_processes` (or the main process) keeps them for the key's
    later calls; their PyBullet clients are closed when the process exits.
    """
    if key not in _WORKER_STATE:
        if not _WORKER_STATE:
            atexit.register(_close_worker_envs)
        _WORKER_STATE[key] = build()
    return _WORKER_STATE[key]


def _worker_trial(k: int, job: EvalJob, seed: int) -> Trial:
    def build() -> tuple:
        ctrl = load_controller(job.method, **job.controller_kwargs)
        return ctrl, ctrl.make_env(job.task, **job.env_kwargs)

    ctrl, env = worker_env(("eval", k), build)
    return run_trial(env, ctrl, seed, job.max_steps)
