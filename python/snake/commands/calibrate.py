"""``snake calibrate``: fit every tactile sensor from load-cell CSV data.

Runs :func:`snake.calibration.calibrate` and prints its report table; the input format
is in docs/tactile.md.
"""

from __future__ import annotations

import argparse

from snake._core import Mlx90393Config
from snake.argtypes import input_file, nonnegative_int, number, output_dir, positive_float
from snake.calibration import calibrate, report
from snake.calibration.fit import DEFAULT_FORCE_RANGE_N
from snake.calibration.samples import parse_sensor_ids

_ORDER = number(0, 8, integer=True)
_RADIUS = number(0.0, 100.0, lo_open=True)


def _order_arg(text: str) -> int | str:
    return text if text == "auto" else _ORDER(text)


def _h_arg(text: str) -> float | str:
    return text if text == "auto" else _RADIUS(text)


def _hallconf_arg(text: str) -> int:
    try:
        return int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer such as 0xC, got {text!r}") from None


def _sensors_arg(text: str) -> list[int]:
    try:
        return parse_sensor_ids(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _run(args: argparse.Namespace) -> int:
    config = Mlx90393Config(
        gain_sel=args.gain_sel,
        res_x=args.res,
        res_y=args.res,
        res_z=args.res_z,
        hallconf=args.hallconf,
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
        sensor_ids=args.sensors,
        config=config,
        full_scale=args.full_scale,
        n_blocks=args.blocks,
        holdout_every=args.holdout_every,
        alpha=args.alpha,
        plots=not args.no_plots,
        force_range=args.force_range,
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
    p.add_argument("csv", nargs="+", type=input_file, help="calibration CSV file(s)")
    p.add_argument("-o", "--out", required=True, type=output_dir,
                   help="output directory (replaced as a whole; see manifest.json)")
    p.add_argument("--method", choices=("mls", "poly"), default="mls",
                   help="force model: moving least squares or a global polynomial")
    p.add_argument("--order", type=_order_arg, default=3, help="polynomial order or 'auto'")
    p.add_argument("--h", type=_h_arg, default="auto", help="MLS radius (normalized) or 'auto'")
    p.add_argument("--weight", choices=("wendland", "gaussian"), default="wendland",
                   help="mls: weight function of the neighbours")
    p.add_argument("--sensors", type=_sensors_arg, default="0-11",
                   help="accepted sensor ids, e.g. 0-11 or 0,3,5")
    p.add_argument(
        "--full-scale",
        type=positive_float,
        nargs=3,
        metavar=("FX", "FY", "FZ"),
        help="per-axis full scale in N (default: max |F| of the training data)",
    )
    p.add_argument("--blocks", type=number(2, 10_000, integer=True), default=10,
                   help="time blocks of the split")
    p.add_argument("--holdout-every", type=number(2, 10_000, integer=True), default=5,
                   help="hold out every k-th block")
    p.add_argument("--force-range", type=positive_float, default=DEFAULT_FORCE_RANGE_N,
                   help="rated per-axis load-cell range in N; samples beyond it are dropped "
                        f"and counted (default: {DEFAULT_FORCE_RANGE_N:g})")
    p.add_argument(
        "--alpha",
        type=number(-0.1, 0.1),
        default=0.0,
        help="field temperature coefficient 1/degC (NdFeB: -0.0012)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    chip = p.add_argument_group("MLX90393 settings (raw-word input; recorded in the models)")
    robot = Mlx90393Config()  # defaults: the robot's one configuration (sensor_config.h)
    chip.add_argument("--gain-sel", type=nonnegative_int, default=robot.gain_sel,
                      help="MLX90393 GAIN_SEL")
    chip.add_argument("--res", type=nonnegative_int, default=robot.res_x, help="RES_X = RES_Y")
    chip.add_argument("--res-z", type=nonnegative_int, default=robot.res_z,
                      help="MLX90393 RES_Z")
    chip.add_argument("--hallconf", type=_hallconf_arg, default=hex(robot.hallconf),
                      help="0xC or 0x0")
    chip.add_argument("--osr", type=nonnegative_int, default=robot.osr,
                      help="MLX90393 OSR (oversampling)")
    chip.add_argument("--dig-filt", type=nonnegative_int, default=robot.dig_filt,
                      help="MLX90393 DIG_FILT (digital filter)")
    p.set_defaults(func=_run)
