"""Training throughput of R2 (AF-learning) against the raw env step rate, in one run.

Baseline: one R2 maze env stepped in this process with random R2 actions and a fixed
tonic input (no C1, no learning): the raw env step rate. Runs: PPOC on R2's training env
(``snake.training.train_tasks.run_recipe``'s env and PPOC settings, the recipe's
``n_envs`` envs) in ``--workers`` groups of envs
(:class:`snake.learning.grouped_vec_env.GroupedSubprocVecEnv`):

* a worker process per group, blocking pipe reads, a C1 inside every env (one torch call
  per env step);
* the same with the frozen C1 batched in the main process
  (:class:`snake.training.batched_c1.BatchedC1VecEnv`);
* what ``snake train`` does: C1 batched, the main process stepping one group itself and
  short busy-polling of the pipes (``in_main``, ``poll_seconds``), R2 acting in numpy during
  rollouts (``PPOC(numpy_rollouts=True)``, the default);
* the same with R2 acting in torch (``numpy_rollouts=False``).

Also timed: one acting call of R2's policy on the recipe's ``n_envs`` rows, torch
(``OptionCriticPolicy.act``) against numpy (``NumpyOptionActor.act``).

Each run's rate is env steps per wall second over ``--steps`` steps after a warm-up
rollout, best of ``--rounds`` interleaved rounds (a burst of load on a shared machine then
hits all parts alike).

Target (issue 40): ``snake train``'s way >= 0.6 x (raw env step rate x workers).

    python tools/bench_training.py [--workers 2] [--steps 8192] [--rounds 2]
"""

from __future__ import annotations

import argparse
import functools
import inspect
import logging
import time

import numpy as np


def raw_env_rate(seconds: float) -> float:
    """Steps per wall second of one R2 maze env with a given (zero) tonic input."""
    from snake.control.registry import policy_path
    from snake.training.train_tasks import make_r2_env

    env = make_r2_env(str(policy_path("c1")), "af", batched_c1=True)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    low, high = env.action_space.low, env.action_space.high
    channel = np.r_[np.zeros(4), 2.0, 0.0]
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        action = np.r_[rng.uniform(low[:-6], high[:-6]), channel]
        *_, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
        n += 1
    rate = n / (time.perf_counter() - start)
    env.close()
    return rate


def acting_seconds(calls: int = 2000) -> tuple[float, float]:
    """Seconds per acting call of an R2 policy on the recipe's rows: (torch, numpy)."""
    import torch as th

    from snake.control.registry import policy_path
    from snake.learning.policies import NumpyOptionActor
    from snake.learning.policy_file import load_policy
    from snake.training.train_tasks import RECIPES

    th.set_num_threads(1)
    policy = load_policy(policy_path("r2_af"))
    n = RECIPES["r2"]["n_envs"]
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (n, policy.observation_space.shape[0])).astype(np.float32)
    prev, starts = np.zeros(n, np.int64), np.zeros(n, bool)
    start = time.perf_counter()
    for _ in range(calls):
        with th.no_grad():
            step = policy.act(th.as_tensor(obs), th.as_tensor(prev), th.as_tensor(starts))
            step.actions.numpy()
    torch_s = (time.perf_counter() - start) / calls
    actor = NumpyOptionActor(policy)
    start = time.perf_counter()
    for _ in range(calls):
        actor.act(obs, prev, starts, rng)
    return torch_s, (time.perf_counter() - start) / calls


def training_rate(workers: int, steps: int, batched: bool, in_main: bool,
                  poll_seconds: float, numpy_rollouts: bool = True) -> float:
    """Env steps per wall second of PPOC on R2's env (after one warm-up rollout)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    from snake.control.registry import policy_path
    from snake.learning.grouped_vec_env import GroupedSubprocVecEnv
    from snake.learning.ppoc import PPOC
    from snake.training.batched_c1 import BatchedC1VecEnv
    from snake.training.train_tasks import RECIPES, make_r2_env, task_settings

    c1 = str(policy_path("c1"))
    venv = make_vec_env(functools.partial(make_r2_env, c1, "af", batched),
                        n_envs=RECIPES["r2"]["n_envs"], seed=0,
                        vec_env_cls=GroupedSubprocVecEnv,
                        vec_env_kwargs={"n_workers": workers, "in_main": in_main,
                                        "poll_seconds": poll_seconds})
    if batched:
        venv = BatchedC1VecEnv(venv, c1, task_settings("r2", c1).obs_scale(13))
    model = PPOC("MlpPolicy", venv, seed=0, numpy_rollouts=numpy_rollouts,
                 **RECIPES["r2"]["ppoc"])
    warmup = model.n_steps * venv.num_envs

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.start = None

        def _on_step(self) -> bool:
            if self.start is None and self.num_timesteps >= warmup:
                self.start = (time.perf_counter(), self.num_timesteps)
            return True

    clock = Clock()
    model.learn(warmup + steps, callback=clock)
    t0, n0 = clock.start
    rate = (model.num_timesteps - n0) / (time.perf_counter() - t0)
    venv.close()
    return rate


def main(argv: list[str] | None = None) -> dict[str, float]:
    from snake.argtypes import positive_float, positive_int
    from snake.learning.grouped_vec_env import GroupedSubprocVecEnv
    from snake.training.train_tasks import RECIPES

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=positive_int, default=2,
                        help="groups of envs (processes)")
    parser.add_argument("--steps", type=positive_int, default=8192,
                        help="timed env steps per run")
    parser.add_argument("--rounds", type=positive_int, default=2, help="interleaved rounds")
    parser.add_argument("--raw-seconds", type=positive_float, default=10.0)
    args = parser.parse_args(argv)
    n_envs = RECIPES["r2"]["n_envs"]
    if args.workers > n_envs:
        parser.error(f"--workers: at most the r2 recipe's {n_envs} envs, got {args.workers}")
    logging.basicConfig(level=logging.WARNING)
    default_poll = inspect.signature(GroupedSubprocVecEnv).parameters["poll_seconds"].default
    train_name = "snake train: C1 batched, main steps a group, polling"
    runs = {"C1 in every env, a worker per group": (False, False, 0.0, True),
            "C1 batched, a worker per group": (True, False, 0.0, True),
            train_name: (True, True, default_poll, True),
            "snake train with R2 acting in torch": (True, True, default_poll, False)}
    best = dict.fromkeys(["raw", *runs], 0.0)
    torch_s, numpy_s = acting_seconds()
    for _ in range(args.rounds):
        best["raw"] = max(best["raw"], raw_env_rate(args.raw_seconds))
        for name, (batched, in_main, poll, numpy_rollouts) in runs.items():
            best[name] = max(best[name], training_rate(args.workers, args.steps, batched,
                                                       in_main, poll, numpy_rollouts))
    ceiling = best["raw"] * args.workers
    print(f"raw env (1 process): {best['raw']:7.0f} steps/s; x {args.workers} workers "
          f"= {ceiling:.0f}")
    for name in runs:
        print(f"training, {name:<52}: {best[name]:5.0f} steps/s = "
              f"{best[name] / ceiling:.2f} x (raw x workers)")
    print(f"R2 acting, {n_envs} rows per call: torch {1e3 * torch_s:.3f} ms, numpy "
          f"{1e3 * numpy_s:.3f} ms ({torch_s / numpy_s:.1f} x)")
    print(f"target: snake train >= 0.60 x (raw x workers): "
          f"{best[train_name] / ceiling:.2f}")
    return {**best, "act_torch_s": torch_s, "act_numpy_s": numpy_s}


if __name__ == "__main__":
    main()
