"""Simulation speed: bare PyBullet chain versus the full closed loop, in one run.

Baseline: a planar PyBullet chain with the robot's body count (same multibody,
no obstacles), stepping physics only at the simulator's physics rate.
Closed loop: ``snake/ContactMaze-v0`` with AF-local feedback (physics, chambers,
wheel friction, 12 tactile sensors among the maze's cans, CPG, reward, task).
Prints steps/s, the ratio and the real-time factor (target: ratio >= 0.4, >= 25x).

    python tools/bench_sim.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def bare_physics(sim_seconds: float) -> tuple[float, float]:
    """(physics steps/s, real-time factor) of the bare chain."""
    from snake.sim import PhysicsParams, SimConfig, SnakeSimulator

    cfg = SimConfig()
    sim = SnakeSimulator(cfg)
    sim.reset(PhysicsParams(), np.zeros((0, 2)), (0, 0), 0.0)
    n = round(sim_seconds / cfg.physics_dt)
    step = sim.client.stepSimulation
    t0 = time.perf_counter()
    for _ in range(n):
        step()
    wall = time.perf_counter() - t0
    sim.close()
    return n / wall, sim_seconds / wall


def closed_loop(sim_seconds: float) -> tuple[float, float, float]:
    """(control steps/s, physics steps/s, real-time factor) of the maze env."""
    import gymnasium

    import snake.envs  # noqa: F401

    env = gymnasium.make("snake/ContactMaze-v0", feedback_owner="local")
    unwrapped = env.unwrapped
    env.reset(seed=0)
    act = {"tonic": np.zeros(4, np.float32), "option": 2, "termination": np.zeros(1, np.float32)}
    n = round(sim_seconds / unwrapped.config.sim.control_dt)
    t0 = time.perf_counter()
    for _ in range(n):
        unwrapped.step(act)
    wall = time.perf_counter() - t0
    env.close()
    sub = unwrapped.config.sim.physics_substeps
    return n / wall, n * sub / wall, sim_seconds / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated time per part")
    args = parser.parse_args()
    bare_sps, bare_rt = bare_physics(args.seconds)
    ctrl_sps, phys_sps, loop_rt = closed_loop(args.seconds)
    print(f"bare physics : {bare_sps:9.0f} physics steps/s  ({bare_rt:6.1f}x real time)")
    print(f"closed loop  : {ctrl_sps:9.0f} control steps/s = {phys_sps:.0f} physics steps/s "
          f"({loop_rt:6.1f}x real time)")
    print(f"ratio closed/bare: {phys_sps / bare_sps:.3f}  (target >= 0.4; >= 25x real time)")


if __name__ == "__main__":
    main()
