"""Training throughput of R2 (AF-learning) against the raw env step rate, in one run.

Baseline: one R2 maze env stepped in this process with random R2 actions and a fixed
tonic input (no C1, no learning): the raw env step rate. Runs: PPOC on R2's training env
(``snake.training.train_tasks.run_recipe``'s env and PPOC settings) with ``--workers``
``SubprocVecEnv`` workers, once with the frozen C1 batched in the main process
(:class:`snake.training.batched_c1.BatchedC1VecEnv`, what the recipe uses) and once with a
C1 inside every worker (one torch call per worker step). Each run's rate is env steps per
wall second over ``--steps`` steps after a warm-up rollout, best of ``--rounds``
interleaved rounds (a burst of load on a shared machine then hits all parts alike).

Target (issue 16): batched training >= 0.5 x (raw env step rate x workers).

    python tools/bench_training.py [--workers 2] [--steps 8192] [--rounds 2]
"""

from __future__ import annotations

import argparse
import functools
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


def training_rate(workers: int, steps: int, batched: bool) -> float:
    """Env steps per wall second of PPOC on R2's env (after one warm-up rollout)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from snake.control.registry import policy_path
    from snake.learning.ppoc import PPOC
    from snake.training.batched_c1 import BatchedC1VecEnv
    from snake.training.train_tasks import RECIPES, make_r2_env, task_settings

    c1 = str(policy_path("c1"))
    venv = make_vec_env(functools.partial(make_r2_env, c1, "af", batched), n_envs=workers,
                        seed=0, vec_env_cls=SubprocVecEnv)
    if batched:
        venv = BatchedC1VecEnv(venv, c1, task_settings("r2", c1).obs_scale(13))
    model = PPOC("MlpPolicy", venv, seed=0, **RECIPES["r2"]["ppoc"])
    warmup = model.n_steps * workers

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
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="SubprocVecEnv workers")
    parser.add_argument("--steps", type=int, default=8192, help="timed env steps per run")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds")
    parser.add_argument("--raw-seconds", type=float, default=10.0)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    best = {"raw": 0.0, "batched": 0.0, "per-worker": 0.0}
    for _ in range(args.rounds):
        best["raw"] = max(best["raw"], raw_env_rate(args.raw_seconds))
        best["batched"] = max(best["batched"], training_rate(args.workers, args.steps, True))
        best["per-worker"] = max(best["per-worker"],
                                 training_rate(args.workers, args.steps, False))
    ceiling = best["raw"] * args.workers
    print(f"raw env (1 process)        : {best['raw']:7.0f} steps/s; x {args.workers} workers "
          f"= {ceiling:.0f}")
    for name in ("batched", "per-worker"):
        print(f"training, C1 {name:<12}: {best[name]:7.0f} steps/s = "
              f"{best[name] / ceiling:.2f} x (raw x workers)")
    print("target: batched >= 0.50 x (raw x workers)")
    return best


if __name__ == "__main__":
    main()
