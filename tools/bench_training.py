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
  short busy-polling of the pipes (``in_main``, ``poll_seconds``).

Each run's rate is env steps per wall second over ``--steps`` steps after a warm-up
rollout, best of ``--rounds`` interleaved rounds (a burst of load on a shared machine then
hits all parts alike).

Target (issue 16): ``snake train``'s way >= 0.5 x (raw env step rate x workers).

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


def training_rate(workers: int, steps: int, batched: bool, in_main: bool,
                  poll_seconds: float) -> float:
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
    model = PPOC("MlpPolicy", venv, seed=0, **RECIPES["r2"]["ppoc"])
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
    runs = {"C1 in every env, a worker per group": (False, False, 0.0),
            "C1 batched, a worker per group": (True, False, 0.0),
            "snake train: C1 batched, main steps a group, polling": (True, True, default_poll)}
    best = dict.fromkeys(["raw", *runs], 0.0)
    for _ in range(args.rounds):
        best["raw"] = max(best["raw"], raw_env_rate(args.raw_seconds))
        for name, (batched, in_main, poll) in runs.items():
            best[name] = max(best[name], training_rate(args.workers, args.steps, batched,
                                                       in_main, poll))
    ceiling = best["raw"] * args.workers
    print(f"raw env (1 process): {best['raw']:7.0f} steps/s; x {args.workers} workers "
          f"= {ceiling:.0f}")
    for name in runs:
        print(f"training, {name:<52}: {best[name]:5.0f} steps/s = "
              f"{best[name] / ceiling:.2f} x (raw x workers)")
    print("target: snake train >= 0.50 x (raw x workers)")
    return best


if __name__ == "__main__":
    main()
