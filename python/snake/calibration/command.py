"""``snake calibrate``: fit every tactile sensor from load-cell CSV data.

Usable from Python as :func:`calibrate`. All input is read and validated, every
sensor fitted and the report rendered before anything is written; each output
file is then written atomically (temporary file + rename).
"""

from __future__ import annotations

import argparse
import logging
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from snake._core import Mlx90393Config, tactile_basis_size
from snake.calibration import report
from snake.calibration.metrics import heldout_metrics
from snake.calibration.samples import parse_sensor_ids, read_samples
from snake.tactile.model import TactileModel, atomic_write_text
from snake.tactile.selection import DEFAULT_ORDER_CANDIDATES, block_split

log = logging.getLogger(__name__)

#: Fewest training samples per coefficient of the largest order tried.
MIN_SAMPLES_PER_COEFFICIENT = 3


def calibrate(
    paths: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike,
    *,
    method: str = "mls",
    order: int | str = 3,
    h: float | str = "auto",
    weight: str = "wendland",
    sensor_ids: Sequence[int] = range(12),
    config: Mlx90393Config | None = None,
    full_scale: Sequence[float] | None = None,
    n_blocks: int = 10,
    holdout_every: int = 5,
    alpha: float = 0.0,
    plots: bool = True,
) -> dict[int, dict]:
    """Calibrate all sensors found in ``paths`` and write models and a report.

    Parameters
    ----------
    paths : calibration CSV files (``docs/tactile.md``).
    out_dir : output directory, created if needed. Writes ``sensor_<id>.json``,
        ``report.md``, ``report.json`` and (``plots``) ``sensor_<id>_heldout.png``.
    method, order, h, weight : force model (see :meth:`TactileModel.fit`).
    sensor_ids : accepted sensor ids.
    config : MLX90393 settings (needed for raw-word columns; recorded in the models).
    full_scale : (3,) N per-axis full scale for % figures; default max |F| of the
        training data of each sensor.
    n_blocks, holdout_every : time-block split (:func:`block_split`).
    alpha : 1/degC field temperature coefficient (used with temperature columns).

    Returns
    -------
    dict sensor id -> result (method, order, h, sample counts, held-out metrics).

    Raises
    ------
    ValueError
        Malformed input (naming file and line), too few samples, failed fits.
        Nothing is written then.
    """
    samples = read_samples(paths, sensor_ids, config)
    fs_given = None if full_scale is None else np.asarray(full_scale, dtype=float)
    if fs_given is not None and (fs_given.shape != (3,) or np.any(fs_given <= 0)):
        raise ValueError(f"full_scale must be 3 positive numbers, got {full_scale}")
    max_order = max(DEFAULT_ORDER_CANDIDATES) if order == "auto" else int(order)
    need = MIN_SAMPLES_PER_COEFFICIENT * tactile_basis_size(max_order)
    results: dict[int, dict] = {}
    models: dict[int, TactileModel] = {}
    pngs: dict[int, bytes] = {}
    for sid, s in samples.items():
        where = ", ".join(s.sources)
        train, test = block_split(s.t, n_blocks, holdout_every) if len(s.t) >= 2 else ([], [])
        if len(train) < need or len(test) < 1:
            raise ValueError(
                f"{where}: sensor {sid} has {len(s.t)} samples ({len(train)} for training); "
                f"order {max_order} needs at least {need} training samples"
            )
        t_train = None if s.temperature is None else s.temperature[train]
        try:
            model = TactileModel.fit(
                s.B[train],
                s.F[train],
                order,
                method,
                h=h,
                weight=weight,
                temperature=t_train,
                alpha=alpha,
                sensor=config,
            )
        except ValueError as err:
            raise ValueError(f"{where}: sensor {sid}: {err}") from err
        t_test = None if s.temperature is None else s.temperature[test]
        pred = model.predict(s.B[test], t_test)
        fs = fs_given if fs_given is not None else model.full_scale
        metrics = heldout_metrics(s.t[test], s.F[test], pred, fs)
        model.stats["heldout"] = metrics
        models[sid] = model
        results[sid] = {
            "method": model.method,
            "order": model.order,
            "h": model.h,
            "train_samples": len(train),
            "model": f"sensor_{sid}.json",
            "heldout": metrics,
        }
        if plots:
            pngs[sid] = report.plot_png(sid, s.F[test], pred)
            results[sid]["plot"] = f"sensor_{sid}_heldout.png"
        log.info("sensor %d: held-out RMSE %s %% FS", sid, np.round(metrics["rmse_pct_fs"], 2))
    sources = sorted({p for s in samples.values() for p in s.sources})
    md = report.markdown(results, sources)
    js = report.report_json(results, sources)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for sid, model in models.items():
        model.save(out / f"sensor_{sid}.json")
    for sid, png in pngs.items():
        report.write_bytes_atomic(out / f"sensor_{sid}_heldout.png", png)
    atomic_write_text(out / "report.md", md)
    atomic_write_text(out / "report.json", js)
    return results


def _order_arg(text: str) -> int | str:
    return text if text == "auto" else int(text)


def _h_arg(text: str) -> float | str:
    return text if text == "auto" else float(text)


def _run(args: argparse.Namespace) -> int:
    config = Mlx90393Config(
        gain_sel=args.gain_sel,
        res_x=args.res,
        res_y=args.res,
        res_z=args.res_z,
        hallconf=int(args.hallconf, 0),
        osr=args.osr,
        dig_filt=args.dig_filt,
    )
    results = calibrate(
        args.csv,
        args.out,
        method=args.method,
        order=args.order,
        h=args.h,
        weight=args.weight,
        sensor_ids=parse_sensor_ids(args.sensors),
        config=config,
        full_scale=args.full_scale,
        n_blocks=args.blocks,
        holdout_every=args.holdout_every,
        alpha=args.alpha,
        plots=not args.no_plots,
    )
    print(report.table(results))
    print(f"models and report written to {args.out}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake calibrate``."""
    p = subparsers.add_parser(
        "calibrate",
        help="fit tactile force models from load-cell calibration CSV files",
        description="Fit one force model per tactile sensor from CSV samples (fields and "
        "load-cell forces), score it on held-out blocks of time, write sensor_<id>.json "
        "models, report.md / report.json and plots. Format: docs/tactile.md.",
    )
    p.add_argument("csv", nargs="+", help="calibration CSV file(s)")
    p.add_argument("-o", "--out", required=True, help="output directory")
    p.add_argument("--method", choices=("mls", "poly"), default="mls")
    p.add_argument("--order", type=_order_arg, default=3, help="polynomial order or 'auto'")
    p.add_argument("--h", type=_h_arg, default="auto", help="MLS radius (normalized) or 'auto'")
    p.add_argument("--weight", choices=("wendland", "gaussian"), default="wendland")
    p.add_argument("--sensors", default="0-11", help="accepted sensor ids, e.g. 0-11 or 0,3,5")
    p.add_argument(
        "--full-scale",
        type=float,
        nargs=3,
        metavar=("FX", "FY", "FZ"),
        help="per-axis full scale in N (default: max |F| of the training data)",
    )
    p.add_argument("--blocks", type=int, default=10, help="time blocks of the split")
    p.add_argument("--holdout-every", type=int, default=5, help="hold out every k-th block")
    p.add_argument(
        "--alpha",
        type=float,
        default=0.0,
        help="field temperature coefficient 1/degC (NdFeB: -0.0012)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    chip = p.add_argument_group("MLX90393 settings (raw-word input; recorded in the models)")
    robot = Mlx90393Config()  # defaults: the robot's one configuration (sensor_config.h)
    chip.add_argument("--gain-sel", type=int, default=robot.gain_sel)
    chip.add_argument("--res", type=int, default=robot.res_x, help="RES_X = RES_Y")
    chip.add_argument("--res-z", type=int, default=robot.res_z)
    chip.add_argument("--hallconf", default=hex(robot.hallconf))
    chip.add_argument("--osr", type=int, default=robot.osr)
    chip.add_argument("--dig-filt", type=int, default=robot.dig_filt)
    p.set_defaults(func=_run)
