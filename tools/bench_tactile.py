"""Benchmark of the tactile force model (issue targets), measured in one run.

Reports held-out RMSE (% FS per axis) on synthetic dipole-sensor data for poly and
MLS over orders and radii, the sensitivity to magnet misalignment, fit time on
10 k samples, and per-sample evaluation time (single call and batched).

Run: ``python tools/bench_tactile.py``
"""

from __future__ import annotations

import time

import numpy as np

from snake.tactile import (
    DipoleTactileSensor,
    TactileForceModel,
    TactileModel,
    block_split,
    full_scale,
    press_sequence,
    relative_rmse,
)


def dataset(seed: int, n_presses: int = 60, **sensor):
    rng = np.random.default_rng(seed)
    t, force = press_sequence(n_presses, rng)
    _, field = DipoleTactileSensor(**sensor).measure(t, force, rng)
    return t, field, force


def heldout(t, field, force, **fit):
    train, test = block_split(t)
    model = TactileModel.fit(field[train], force[train], **fit)
    return relative_rmse(model.predict(field[test]), force[test], full_scale(force[train])), model


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    print("== held-out RMSE, % FS (fx, fy, fz); 3 data sets, default sensor, mean")
    sets = [dataset(seed) for seed in (1, 2, 3)]
    for method, radii in (("poly", (None,)), ("mls", (0.15, 0.25, 0.4, 0.6, "auto"))):
        for order in (1, 2, 3, 4):
            for h in radii:
                opts = {"order": order, "method": method}
                if h is not None:
                    opts["h"] = h
                errs = np.mean([heldout(*s, **opts)[0] for s in sets], axis=0)
                print(f"{method:>4} n={order} h={h!s:>5}: {np.round(errs, 2)}")
    print("== misalignment sensitivity (poly n=3 / mls n=3 h=auto), % FS")
    for offset in (0.0, 0.02, 0.05, 0.1):
        s = dataset(4, misalignment=(offset, 0.0))
        e_p = heldout(*s, order=3, method="poly")[0]
        e_m = heldout(*s, order=3, method="mls")[0]
        print(f"offset {offset:.2f} mm: poly {np.round(e_p, 2)}  mls {np.round(e_m, 2)}")

    print("== speed")
    _t, field, force = dataset(5, n_presses=50)
    field, force = field[:10_000], force[:10_000]
    bc = field - field[np.linalg.norm(force, axis=1) == 0].mean(0)
    for method, h in (("poly", 0.25), ("mls", 0.25), ("mls", 0.15)):
        fit_s = best_of(lambda m=method, hh=h: TactileForceModel.fit(bc, force, m, 3, hh), 3)
        model, _ = TactileForceModel.fit(bc, force, method, 3, h)
        one = bc[123].copy()
        n_single = 20_000
        single = best_of(lambda mm=model, b=one, n=n_single: [mm.predict(b) for _ in range(n)], 3)
        batch = best_of(lambda mm=model: mm.predict(bc), 5)
        print(
            f"{method} n=3 h={h}: fit {len(bc)} samples {fit_s * 1e3:.1f} ms (target 500); "
            f"single-sample Python call {single / n_single * 1e6:.2f} us (upper bound of the "
            f"C++ cost, target 5); batched {batch / len(bc) * 1e6:.3f} us/sample"
        )


if __name__ == "__main__":
    main()
