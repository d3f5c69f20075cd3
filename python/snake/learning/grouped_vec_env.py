"""A vector env whose worker processes each step a group of envs per message.

SB3's :class:`~stable_baselines3.common.vec_env.SubprocVecEnv` sends one pipe message per
env and step. A snake env step takes about 0.65 ms, so that traffic costs as much as the
physics: 2 workers reach about 0.35 x (one env's rate x 2). :class:`GroupedSubprocVecEnv`
runs ``n_envs`` envs in ``n_workers`` processes, each process stepping its envs one after
another (a :class:`~stable_baselines3.common.vec_env.DummyVecEnv`) and answering once per
step for all of them. The envs, their order, seeds and auto-reset are those of a
``DummyVecEnv`` of the same factories (``tests/python/test_grouped_vec_env.py``).
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper

__all__ = ["GroupedSubprocVecEnv"]


def _worker(remote, parent_remote, fns_wrapper: CloudpickleWrapper) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process stops the run
    parent_remote.close()
    group = DummyVecEnv(fns_wrapper.var)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                group.step_async(data)
                remote.send(group.step_wait())
            elif cmd == "reset":
                obs = group.reset()
                remote.send((obs, group.reset_infos))
            elif cmd == "seed":
                group.seed(data)
                remote.send(None)
            elif cmd == "get_attr":
                remote.send(group.get_attr(*data))
            elif cmd == "set_attr":
                remote.send(group.set_attr(*data))
            elif cmd == "env_method":
                name, args, kwargs, indices = data
                remote.send(group.env_method(name, *args, indices=indices, **kwargs))
            elif cmd == "is_wrapped":
                remote.send(group.env_is_wrapped(*data))
            elif cmd == "spaces":
                remote.send((group.observation_space, group.action_space))
            elif cmd == "close":
                group.close()
                remote.close()
                break
            else:
                raise NotImplementedError(f"unknown command {cmd!r}")
    except (EOFError, KeyboardInterrupt):
        group.close()


class GroupedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``n_workers`` processes, one message per worker and step.

    Parameters
    ----------
    env_fns : sequence of callable
        Env factories (picklable, as for ``SubprocVecEnv``); env ``i`` goes to worker
        ``i * n_workers // n_envs`` (contiguous groups, sizes differing by at most one).
    n_workers : int
        Processes, 1 <= n_workers <= len(env_fns).
    start_method : str, optional
        ``multiprocessing`` start method (default: forkserver where available, else spawn).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int,
                 start_method: str | None = None) -> None:
        n_envs = len(env_fns)
        if not 1 <= n_workers <= n_envs:
            raise ValueError(f"need 1 <= n_workers <= {n_envs} envs, got {n_workers}")
        bounds = [round(k * n_envs / n_workers) for k in range(n_workers + 1)]
        self._groups = [range(bounds[k], bounds[k + 1]) for k in range(n_workers)]
        if start_method is None:
            methods = multiprocessing.get_all_start_methods()
            start_method = "forkserver" if "forkserver" in methods else "spawn"
        ctx = multiprocessing.get_context(start_method)
        self.remotes, self.processes = [], []
        for group in self._groups:
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = ctx.Process(target=_worker, args=(work_remote, remote, fns), daemon=True)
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
        replies = [remote.recv() for remote in self.remotes]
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
        if self.waiting:
            for remote in self.remotes:
                remote.recv()
        for remote in self.remotes:
            remote.send(("close", None))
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
