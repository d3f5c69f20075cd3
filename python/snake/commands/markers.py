"""``snake markers``: printable true-scale marker sheets and a ChArUco calibration board.

Examples::

    snake markers --out sheet.pdf
    snake markers --out sheet.pdf --layout layout.json --paper letter
    snake markers --out sheet.png --dpi 300 --write-layout layout.json

See ``docs/tracking.md``.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import replace
from pathlib import Path

import cv2

from snake.hw.tracking.calibration import charuco_board
from snake.hw.tracking.layout import MarkerLayout, default_floor_markers
from snake.hw.tracking.sheet import marker_sheets, write_sheets

log = logging.getLogger(__name__)


def parse_grid(text: str) -> tuple[int, int]:
    """``"7x5"`` -> ``(7, 5)``."""
    try:
        a, b = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected COLSxROWS like 7x5, got {text!r}") from None
    if a < 2 or b < 2:
        raise argparse.ArgumentTypeError(f"need at least 2x2, got {text!r}")
    return a, b


def add_board_arguments(ap: argparse.ArgumentParser) -> None:
    """The ChArUco board options shared by ``snake markers`` and ``snake camera calibrate``."""
    ap.add_argument("--charuco", type=parse_grid, default=(7, 5), metavar="COLSxROWS",
                    help="ChArUco squares (default: 7x5, fits A4)")
    ap.add_argument("--square", type=float, default=35.0, metavar="MM",
                    help="board square side [mm] (default: 35)")
    ap.add_argument("--marker", type=float, default=26.0, metavar="MM",
                    help="ChArUco marker side [mm] (default: 26)")
    ap.add_argument("--dictionary", default="DICT_5X5_50",
                    help="ChArUco dictionary (default: DICT_5X5_50, unlike the robot's markers)")


def board_from_args(args: argparse.Namespace) -> cv2.aruco.CharucoBoard:
    """The ChArUco board of :func:`add_board_arguments`' options."""
    if not 0 < args.marker < args.square:
        raise ValueError("--marker must be smaller than --square")
    return charuco_board(args.charuco, args.square * 1e-3, args.marker * 1e-3, args.dictionary)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake markers``."""
    ap = subparsers.add_parser(
        "markers", help="write printable marker sheets (body, goal, floor, ChArUco board)",
        description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, metavar="sheet.pdf|sheet.png",
                    help="PDF (vector, print at 100 %%) or PNG (one file per page)")
    ap.add_argument("--layout", metavar="layout.json",
                    help="marker ids and sizes (default: layout with 4 floor markers)")
    ap.add_argument("--paper", choices=("a4", "letter", "a3"), default="a4",
                    help="paper size of the PDF pages")
    ap.add_argument("--dpi", type=float, default=300.0, help="PNG resolution (default: 300)")
    ap.add_argument("--no-board", action="store_true", help="leave out the ChArUco board")
    ap.add_argument("--write-layout", metavar="layout.json",
                    help="also write the layout the sheets show (edit the floor survey in it)")
    add_board_arguments(ap)
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the sheets; returns the exit code."""
    if not 50 <= args.dpi <= 1200:
        raise ValueError(f"--dpi must be in [50, 1200], got {args.dpi:g}")
    layout = MarkerLayout.from_json(args.layout) if args.layout else MarkerLayout()
    if not layout.floor_markers:
        layout = replace(layout, floor_markers=default_floor_markers())
    board = None if args.no_board else board_from_args(args)
    pages = marker_sheets(layout, board, args.dictionary, args.paper)
    paths = write_sheets(pages, args.out, args.dpi)
    if args.write_layout:
        layout.to_json(args.write_layout)
        log.info("layout written to %s (survey the floor markers and edit it)",
                 args.write_layout)
    for p in paths:
        log.info("wrote %s", Path(p))
    log.info("%d page(s); print at 100 %% (actual size) and check that a %g mm body marker "
             "measures %g mm", len(pages), layout.body_marker_size * 1e3,
             layout.body_marker_size * 1e3)
    return 0
