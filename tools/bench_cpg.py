#!/usr/bin/env python3
"""Benchmark of the CPG network: numpy baseline vs the C++ core, in one run.

Measures
  1. a straightforward numpy implementation of the same RK4 network (the baseline,
     one step per call, 4 links),
  2. ``snake.MatsuokaNetwork.step`` called once per step from Python,
  3. ``snake.MatsuokaBatch`` with 1024 networks (network-steps per second),
  4. ``snake.MatsuokaNetwork.rollout`` (C++ loop, for reference).
Targets (issue 2): (2) >= 50x (1); (3) >= 5 M network-steps/s on one core.
The numpy baseline is checked against the core first, so the ratio compares equal work.

Usage: python tools/bench_cpg.py [--repeat 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import snake

DT = 0.02


class NumpyMatsuoka:
    """The paper's network (AF form) in plain numpy, RK4 with inputs held over the step."""

    def __init__(self, n_links: int = 4, params: snake.MatsuokaParams | None = None) -> None:
        self.p = params or snake.MatsuokaParams()
        self.w = snake.default_coupling(n_links, self.p)
        self.state = np.zeros((4, n_links))
        self.state[0] = 0.1

    def _deriv(self, s, u_e, u_f, p_e, p_f, kf):
        p = self.p
        x_e, x_f, y_e, y_f = s
        z_e, z_f = np.maximum(0.0, x_e), np.maximum(0.0, x_f)
        dx_e = (-x_e - p.a * z_f - p.b * y_e - self.w @ y_e + u_e + p.c) / (kf * p.tau_r)
        dx_f = (-x_f - p.a * z_e - p.b * y_f - self.w @ y_f + u_f + p.c) / (kf * p.tau_r)
        dy_e = (z_e - y_e - p_e) / (kf * p.tau_a)
        dy_f = (z_f - y_f - p_f) / (kf * p.tau_a)
        return np.stack([dx_e, dx_f, dy_e, dy_f])

    def step(self, dt, u_e, u_f, p_e, p_f, kf=1.0):
        s = self.state
        k1 = self._deriv(s, u_e, u_f, p_e, p_f, kf)
        k2 = self._deriv(s + 0.5 * dt * k1, u_e, u_f, p_e, p_f, kf)
        k3 = self._deriv(s + 0.5 * dt * k2, u_e, u_f, p_e, p_f, kf)
        k4 = self._deriv(s + dt * k3, u_e, u_f, p_e, p_f, kf)
        self.state = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return np.maximum(0.0, self.state[0]) - np.maximum(0.0, self.state[1])


def best_rate(fn, n_calls: int, repeat: int) -> float:
    """Calls per second of ``fn`` (best of ``repeat`` timings of ``n_calls`` calls)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(n_calls)
        best = min(best, time.perf_counter() - t0)
    return n_calls / best


def check_agreement() -> float:
    rng = np.random.default_rng(0)
    ref, core = NumpyMatsuoka(), snake.MatsuokaNetwork(feedback="af")
    err = 0.0
    for _ in range(500):
        u_e, u_f, p_e, p_f = rng.uniform(0, 1, (4, 4))
        diff = ref.step(DT, u_e, u_f, p_e, p_f) - core.step(DT, u_e, u_f, p_e, p_f)
        err = max(err, float(np.abs(diff).max()))
    if err > 1e-10:
        raise SystemExit(f"numpy baseline and core disagree by {err:g}; benchmark invalid")
    return err


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    args = parser.parse_args()

    err = check_agreement()
    u = np.full(4, 0.5)
    p = np.zeros(4)

    ref = NumpyMatsuoka()

    def numpy_steps(n):
        for _ in range(n):
            ref.step(DT, u, u, p, p)

    net = snake.MatsuokaNetwork(feedback="af")

    def core_steps(n):
        for _ in range(n):
            net.step(DT, u, u, p, p)

    batch = snake.MatsuokaBatch(args.batch, feedback="af")
    ub = np.full((args.batch, 4), 0.5)
    pb = np.zeros((args.batch, 4))

    def batch_steps(n):
        for _ in range(n):
            batch.step(DT, ub, ub, pb, pb)

    roll = snake.MatsuokaNetwork(feedback="af")

    def rollout_steps(n):
        roll.rollout(DT, n, u, u, p, p)

    numpy_rate = best_rate(numpy_steps, 2000, args.repeat)
    core_rate = best_rate(core_steps, 50000, args.repeat)
    batch_rate = best_rate(batch_steps, 200, args.repeat) * args.batch
    rollout_rate = best_rate(rollout_steps, 200000, args.repeat)

    results = {
        "numpy_steps_per_s": numpy_rate,
        "core_step_per_call_steps_per_s": core_rate,
        "core_rollout_steps_per_s": rollout_rate,
        "batch_network_steps_per_s": batch_rate,
        "batch": args.batch,
        "ratio_core_step_vs_numpy": core_rate / numpy_rate,
        "ratio_batch_vs_numpy": batch_rate / numpy_rate,
        "max_abs_disagreement": err,
        "cpu": os.uname().machine,
    }
    rows = [
        ("numpy baseline, 1 step per call", numpy_rate, ""),
        ("C++ MatsuokaNetwork.step per call", core_rate, "target >= 50x numpy"),
        ("C++ MatsuokaNetwork.rollout", rollout_rate, ""),
        (f"C++ MatsuokaBatch({args.batch})", batch_rate, "target >= 5 M network-steps/s"),
    ]
    for name, rate, target in rows:
        print(f"{name:36s} {rate / 1e6:9.3f} M steps/s  {rate / numpy_rate:8.1f}x numpy  {target}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
