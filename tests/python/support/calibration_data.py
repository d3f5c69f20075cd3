"""Test support: synthetic calibration CSV files from the dipole sensor model."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from snake.tactile.dipole import DipoleTactileSensor, press_sequence


def write_synthetic_csv(
    path: str | os.PathLike,
    sensor_ids: Sequence[int] = (0,),
    n_presses: int = 40,
    rate_hz: float = 100.0,
    seed: int = 0,
    raw: bool = False,
    temperature: bool = False,
    sensor: DipoleTactileSensor | None = None,
) -> None:
    """Write a calibration CSV of simulated presses, one block of rows per sensor.

    Each sensor gets its own press history and a slightly different build (magnet
    misalignment drawn within +-0.03 mm). With ``temperature`` the chip temperature
    drifts slowly over 20-35 degC and the file gets a ``temperature`` column.

    Parameters
    ----------
    path : output file.
    sensor_ids : ids to simulate.
    n_presses : presses per sensor (about 2.5 s each).
    rate_hz : sampling rate, Hz.
    seed : random seed.
    raw : write MLX90393 words (``bx_raw`` ...) instead of uT.
    temperature : add a temperature column (degC).
    sensor : base sensor (default :class:`DipoleTactileSensor`).
    """
    rng = np.random.default_rng(seed)
    base = sensor or DipoleTactileSensor()
    rows = []
    for sid in sensor_ids:
        unit = DipoleTactileSensor(
            **{**base.__dict__, "misalignment": tuple(rng.uniform(-0.03, 0.03, 2))}
        )
        t, force = press_sequence(n_presses, rng, rate_hz)
        temp = 27.5 + 7.5 * np.sin(2 * np.pi * t / t[-1] + rng.uniform(0, 2 * np.pi))
        words, field = unit.measure(t, force, rng, temp if temperature else None)
        values = words if raw else field
        for k in range(len(t)):
            cells = [f"{t[k]:.4f}", str(sid)]
            cells += [f"{v:.0f}" for v in values[k]] if raw else [f"{v:.3f}" for v in values[k]]
            if temperature:
                cells.append(f"{temp[k]:.2f}")
            cells += [f"{v:.5f}" for v in force[k]]
            rows.append(",".join(cells))
    field_cols = "bx_raw,by_raw,bz_raw" if raw else "bx,by,bz"
    header = f"timestamp,sensor_id,{field_cols}" + (",temperature" if temperature else "")
    with open(path, "w", encoding="utf-8") as out:
        out.write("# synthetic dipole-sensor calibration data (tests support)\n")
        out.write(header + ",fx,fy,fz\n")
        out.write("\n".join(rows) + "\n")
