"""A vector env whose worker processes each step a group of envs per message.

SB3's :class:`~stable_baselines3.common.vec_env.SubprocVecEnv` sends one pipe message per
env and step. A snake env step takes 0.65-1.7 ms (by host), so that traffic costs about
as much as the physics. :class:`GroupedSubprocVecEnv` runs ``n_envs`` envs in
``n_workers`` groups, each process stepping its group's envs one after another (a
:class:`~stable_baselines3.common.vec_env.DummyVecEnv`) and answering once per step for
all of them. By default the calling process steps the first group itself while the
workers step theirs, instead of waiting idle (``in_main``). The envs, their order, seeds
and auto-reset are those of a ``DummyVecEnv`` of the same factories
(``tests/python/test_grouped_vec_env.py``).
"""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper

__all__ = ["GroupedSubprocVecEnv"]


def _serve(group: DummyVecEnv, cmd: str, data: Any) -> Any:
    """A group's reply to one command (in a worker process and in the calling one)."""
    if cmd == "step":
        group.step_async(data)
        return group.step_wait()
    if cmd == "reset":
        obs = group.reset()
        return obs, group.reset_infos
    if cmd == "seed":
        group.seed(data)
        return None
    if cmd == "get_attr":
        return group.get_attr(*data)
    if cmd == "set_attr":
        return group.set_attr(*data)
    if cmd == "env_method":
        name, args, kwargs, indices = data
        return group.env_method(name, *args, indices=indices, **kwargs)
    if cmd == "is_wrapped":
        return group.env_is_wrapped(*data)
    if cmd == "spaces":
        return group.observation_space, group.action_space
    if cmd == "close":
        group.close()
        return None
    raise NotImplementedError(f"unknown command {cmd!r}")


def _poll(remote, seconds: float) -> None:
    """Busy-wait up to ``seconds`` for a message on ``remote`` before a blocking read.

    A process blocked on a pipe gives its core back; on the 2-core VMs measured here its
    wake-up then costs about a millisecond per message, more than a snake env step.
    """
    if seconds > 0:
        deadline = time.perf_counter() + seconds
        while not remote.poll() and time.perf_counter() < deadline:
            pass


def _worker(remote, parent_remote, fns_wrapper: CloudpickleWrapper,
            poll_seconds: float) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process stops the run
    parent_remote.close()
    group = DummyVecEnv(fns_wrapper.var)
    try:
        while True:
            _poll(remote, poll_seconds)
            cmd, data = remote.recv()
            reply = _serve(group, cmd, data)
            if cmd == "close":
                remote.close()
                break
            remote.send(reply)
    except (EOFError, KeyboardInterrupt):
        group.close()


class _InProcessGroup:
    """The calling process's group behind a pipe's ``send``/``recv``.

    A command runs when its reply is read, so ``step_async`` sends every worker its
    actions before the calling process steps its own envs in ``step_wait``.
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]]) -> None:
        self.group = DummyVecEnv(list(env_fns))
        self._message: tuple[str, Any] | None = None

    def send(self, message: tuple[str, Any]) -> None:
        self._message = message

    def recv(self) -> Any:
        if self._message is None:
            raise RuntimeError("recv() without a command")
        (cmd, data), self._message = self._message, None
        return _serve(self.group, cmd, data)


class GroupedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``n_workers`` groups, one message per worker and step.

    Parameters
    ----------
    env_fns : sequence of callable
        Env factories (picklable, as for ``SubprocVecEnv``); env ``i`` goes to group
        ``i * n_workers // n_envs`` (contiguous groups, sizes differing by at most one).
    n_workers : int
        Groups, 1 <= n_workers <= len(env_fns), each stepped by one process.
    in_main : bool, default True
        Step the first group in the calling process, between sending the other groups
        their actions and reading their replies, so ``n_workers - 1`` worker processes
        are started. The calling process would otherwise wait idle while the workers
        step; on a machine with ``n_workers`` cores this keeps one process per core.
        ``False`` starts a worker per group.
    poll_seconds : float, default 0.005
        How long a process waiting for a message (a worker for its actions, the calling
        process for the workers' replies) busy-polls the pipe before it blocks. Longer
        than the learner's work between two steps, so a worker keeps its core through
        the rollout and sleeps during the update. ``0`` blocks at once: use it when
        more processes than cores share the machine. Both settings are measured in
        ``tools/bench_training.py``.
    start_method : str, optional
        ``multiprocessing`` start method (default: forkserver where available, else spawn).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int,
                 in_main: bool = True, poll_seconds: float = 0.005,
                 start_method: str | None = None) -> None:
        n_envs = len(env_fns)
        if not 1 <= n_workers <= n_envs:
            raise ValueError(f"need 1 <= n_workers <= {n_envs} envs, got {n_workers}")
        if not 0 <= poll_seconds < 1:
            raise ValueError(f"poll_seconds must be in [0, 1), got {poll_seconds}")
        self.poll_seconds = float(poll_seconds)
        bounds = [round(k * n_envs / n_workers) for k in range(n_workers + 1)]
        self._groups = [range(bounds[k], bounds[k + 1]) for k in range(n_workers)]
        if start_method is None:
            methods = multiprocessing.get_all_start_methods()
            start_method = "forkserver" if "forkserver" in methods else "spawn"
        ctx = multiprocessing.get_context(start_method)
        self.remotes: list[Any] = []
        self.processes = []
        for k, group in enumerate(self._groups):
            fns = [env_fns[i] for i in group]
            if k == 0 and in_main:
                self.remotes.append(_InProcessGroup(fns))
                continue
            remote, work_remote = ctx.Pipe()
            process = ctx.Process(target=_worker,
                                  args=(work_remote, remote, CloudpickleWrapper(fns),
                                        self.poll_seconds),
                                  daemon=True)
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.waiting = False
        self.closed = False
        self.remotes[0].send(("spaces", None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(n_envs, observation_space, action_space)

    # ------------------------------------------------------------ stepping
    def step_async(self, actions: np.ndarray) -> None:
        for remote, group in zip(self.remotes, self._groups, strict=True):
            remote.send(("step", actions[group.start:group.stop]))
        self.waiting = True

    def step_wait(self):
        replies = []
        for remote in self.remotes:  # the calling process's own group steps first
            if not isinstance(remote, _InProcessGroup):
                _poll(remote, self.poll_seconds)
            replies.append(remote.recv())
        self.waiting = False
        obs = np.concatenate([r[0] for r in replies])
        rewards = np.concatenate([r[1] for r in replies])
        dones = np.concatenate([r[2] for r in replies])
        infos = [info for r in replies for info in r[3]]
        return obs, rewards, dones, infos

    def reset(self) -> np.ndarray:
        if any(self._options):
            raise NotImplementedError("GroupedSubprocVecEnv does not pass reset options")
        for k, remote in enumerate(self.remotes):
            first = self._seeds[self._groups[k].start]
            if first is not None:
                remote.send(("seed", first))  # consecutive seeds, as VecEnv.seed gives
                remote.recv()
        replies = []
        for remote in self.remotes:
            remote.send(("reset", None))
            replies.append(remote.recv())
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [info for _, infos in replies for info in infos]
        return np.concatenate([obs for obs, _ in replies])

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:  # read the workers' replies; the calling process's step is dropped
            for remote in self.remotes:
                if not isinstance(remote, _InProcessGroup):
                    remote.recv()
        for remote in self.remotes:
            remote.send(("close", None))
            if isinstance(remote, _InProcessGroup):
                remote.recv()
        for process in self.processes:
            process.join()
        self.closed = True

    # ------------------------------------------------------------ attributes
    def _targets(self, indices) -> list[tuple[int, list[int]]]:
        """(worker, local indices) of the global env indices."""
        wanted = set(self._get_indices(indices))
        return [(k, [i - g.start for i in g if i in wanted])
                for k, g in enumerate(self._groups) if any(i in wanted for i in g)]

    def _ask(self, cmd: str, make, indices) -> list[Any]:
        targets = self._targets(indices)
        for k, local in targets:
            self.remotes[k].send((cmd, make(local)))
        out: list[Any] = []
        for k, _ in targets:
            out.extend(self.remotes[k].recv())
        return out

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return self._ask("get_attr", lambda local: (attr_name, local), indices)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        targets = self._targets(indices)
        for k, local in targets:
            self.remotes[k].send(("set_attr", (attr_name, value, local)))
        for k, _ in targets:
            self.remotes[k].recv()

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return self._ask("env_method",
                         lambda local: (method_name, method_args, method_kwargs, local), indices)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return self._ask("is_wrapped", lambda local: (wrapper_class, local), indices)

    def get_images(self):  # pragma: no cover - rendering goes through the viewer, not here
        raise NotImplementedError("GroupedSubprocVecEnv does not render")
