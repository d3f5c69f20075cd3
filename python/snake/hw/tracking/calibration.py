"""Intrinsic camera calibration from checkerboard or ChArUco images.

Workflow (see ``docs/tracking.md``): record 15-30 views of a board at varied tilts and
positions covering the whole image, run :func:`calibrate_checkerboard` or
:func:`calibrate_charuco`, check the RMS reprojection error (well below 0.5 px for a good
calibration) and save the result with :meth:`CameraCalibration.to_json`.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from snake.hw.tracking import _jsonio

log = logging.getLogger(__name__)


@dataclass
class CameraCalibration:
    """Pinhole intrinsics with OpenCV distortion.

    Parameters
    ----------
    camera_matrix : numpy.ndarray, shape (3, 3)
        ``K`` with focal lengths and principal point, px.
    dist_coeffs : numpy.ndarray, shape (5,)
        ``(k1, k2, p1, p2, k3)``.
    image_size : tuple of int
        ``(width, height)`` the calibration is valid for, px.
    rms : float
        RMS reprojection error of the calibration, px (``nan`` if unknown).
    """

    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    image_size: tuple[int, int]
    rms: float = float("nan")

    def __post_init__(self) -> None:
        self.camera_matrix = np.asarray(self.camera_matrix, np.float64).reshape(3, 3)
        self.dist_coeffs = np.asarray(self.dist_coeffs, np.float64).ravel()
        self.image_size = (int(self.image_size[0]), int(self.image_size[1]))

    def to_json(self, path: str | Path) -> None:
        """Write the calibration as JSON."""
        Path(path).write_text(json.dumps({
            "camera_matrix": self.camera_matrix.tolist(),
            "dist_coeffs": self.dist_coeffs.tolist(),
            "image_size": list(self.image_size),
            "rms": self.rms,
        }, indent=2))

    @classmethod
    def from_json(cls, path: str | Path) -> CameraCalibration:
        """Read a calibration written by :meth:`to_json` (strictly checked; ValueError)."""
        d = _jsonio.read_object(path, {"camera_matrix", "dist_coeffs", "image_size"}, {"rms"})
        k = _jsonio.array(d["camera_matrix"], (3, 3), f"{path}: camera_matrix")
        if not (k[0, 0] > 0 and k[1, 1] > 0 and np.allclose(k[2], [0, 0, 1])):
            raise ValueError(f"{path}: camera_matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]]"
                             " with fx, fy > 0")
        dist = np.asarray(d["dist_coeffs"], dtype=object)
        if dist.ndim != 1 or len(dist) not in (4, 5, 8, 12, 14):
            raise ValueError(f"{path}: dist_coeffs must hold 4, 5, 8, 12 or 14 numbers")
        dist = _jsonio.array(d["dist_coeffs"], (len(dist),), f"{path}: dist_coeffs")
        size = d["image_size"]
        if not isinstance(size, list) or len(size) != 2:
            raise ValueError(f"{path}: image_size must be [width, height]")
        w, h = (_jsonio.integer(v, f"{path}: image_size", 1, 1 << 16) for v in size)
        rms = _jsonio.number(d.get("rms", float("nan")), f"{path}: rms", allow_nan=True)
        return cls(k, dist, (w, h), rms)


def _gray(image: np.ndarray) -> np.ndarray:
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def _calibrate(obj: list[np.ndarray], img: list[np.ndarray], size: tuple[int, int],
               min_views: int, fix_k3: bool) -> CameraCalibration:
    if len(obj) < min_views:
        raise ValueError(f"board found in {len(obj)} images, need at least {min_views}")
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, k, dist, _, _ = cv2.calibrateCamera(obj, img, size, None, None, flags=flags)
    log.info("calibrated from %d views: rms %.3f px, f = (%.1f, %.1f) px", len(obj), rms,
             k[0, 0], k[1, 1])
    return CameraCalibration(k, dist.ravel()[:5], size, float(rms))


def find_checkerboard(image: np.ndarray, inner: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners of a checkerboard, shape (cols * rows, 2) px, or None."""
    gray = _gray(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, inner, flags=flags)
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
    return corners.reshape(-1, 2)


def calibrate_checkerboard(
    images: Iterable[np.ndarray],
    inner: tuple[int, int],
    square: float,
    min_views: int = 5,
    fix_k3: bool = True,
) -> CameraCalibration:
    """Calibrate from views of a checkerboard.

    Parameters
    ----------
    images : iterable of numpy.ndarray
        Grey or BGR images, all of one size.
    inner : tuple of int
        Inner corners per row and column ``(cols, rows)``.
    square : float
        Square side, m.
    min_views : int
        Minimum number of views in which the board must be found.
    fix_k3 : bool
        Hold ``k3 = 0``: webcam lenses are described by ``k1, k2`` and a free ``k3`` trades
        off against the principal point unless the views reach far into the image corners.

    Returns
    -------
    CameraCalibration
    """
    cols, rows = inner
    grid = np.zeros((cols * rows, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    obj, img, size = [], [], None
    for image in images:
        size = (image.shape[1], image.shape[0])
        corners = find_checkerboard(image, inner)
        if corners is None:
            log.debug("checkerboard not found in a view")
            continue
        obj.append(grid)
        img.append(corners.astype(np.float32))
    if size is None:
        raise ValueError("no images")
    return _calibrate(obj, img, size, min_views, fix_k3)


def charuco_board(
    squares: tuple[int, int] = (7, 5),
    square: float = 0.035,
    marker: float = 0.026,
    dictionary: str = "DICT_5X5_50",
) -> cv2.aruco.CharucoBoard:
    """A ChArUco board description.

    Parameters
    ----------
    squares : tuple of int
        Squares along x and y.
    square, marker : float
        Chessboard square side and marker side, m.
    dictionary : str
        ``cv2.aruco`` predefined dictionary name.  The default differs from the robot's
        (``DICT_4X4_50``) so board and robot markers are never confused; the defaults fit an
        A4 page (``snake markers``).
    """
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    return cv2.aruco.CharucoBoard(squares, square, marker, d)


def calibrate_charuco(
    images: Iterable[np.ndarray],
    board: cv2.aruco.CharucoBoard,
    min_views: int = 5,
    min_corners: int = 6,
    fix_k3: bool = True,
) -> CameraCalibration:
    """Calibrate from views of a ChArUco board (partial views are fine).

    Parameters
    ----------
    images : iterable of numpy.ndarray
        Grey or BGR images, all of one size.
    board : cv2.aruco.CharucoBoard
        The board, e.g. from :func:`charuco_board`.
    min_views : int
        Minimum number of usable views.
    min_corners : int
        Minimum interpolated chessboard corners for a view to be used.
    fix_k3 : bool
        Hold ``k3 = 0`` (see :func:`calibrate_checkerboard`).

    Returns
    -------
    CameraCalibration
    """
    detector = cv2.aruco.CharucoDetector(board)
    obj, img, size = [], [], None
    for image in images:
        gray = _gray(image)
        size = (gray.shape[1], gray.shape[0])
        ch_corners, ch_ids, _, _ = detector.detectBoard(gray)
        if ch_ids is None or len(ch_ids) < min_corners:
            log.debug("ChArUco board not found in a view")
            continue
        o, i = board.matchImagePoints(ch_corners, ch_ids)
        obj.append(o.astype(np.float32))
        img.append(i.astype(np.float32))
    if size is None:
        raise ValueError("no images")
    return _calibrate(obj, img, size, min_views, fix_k3)


#: RMS reprojection error of a good / still usable intrinsic calibration, px.
RMS_GOOD = 0.5
RMS_USABLE = 1.0


def calibration_problems(calib: CameraCalibration, views: int) -> tuple[list[str], list[str]]:
    """Checks of an intrinsic calibration a person should act on.

    Parameters
    ----------
    calib : CameraCalibration
        The result.
    views : int
        Number of views it was fitted to.

    Returns
    -------
    errors : list of str
        Reasons not to use it (RMS above :data:`RMS_USABLE` px, focal lengths that differ by
        more than 5 %, a principal point more than 15 % of the image from its centre).
    warnings : list of str
        Reasons to redo it when convenient (RMS above :data:`RMS_GOOD` px, fewer than 10 views).
    """
    errors, warnings = [], []
    w, h = calib.image_size
    fx, fy = calib.camera_matrix[0, 0], calib.camera_matrix[1, 1]
    cx, cy = calib.camera_matrix[0, 2], calib.camera_matrix[1, 2]
    if not np.isfinite(calib.rms) or calib.rms > RMS_USABLE:
        errors.append(f"RMS {calib.rms:.2f} px > {RMS_USABLE} px: blurred or mis-detected views, "
                      "or a board that is not flat; retake sharp views")
    elif calib.rms > RMS_GOOD:
        warnings.append(f"RMS {calib.rms:.2f} px > {RMS_GOOD} px: usable, but sharper views "
                        "(more light, shorter exposure) would help")
    if abs(fx / fy - 1.0) > 0.05:
        errors.append(f"fx / fy = {fx / fy:.3f}: webcams have square pixels; the views do not "
                      "constrain the focal length (tilt the board more)")
    if abs(cx - w / 2) > 0.15 * w or abs(cy - h / 2) > 0.15 * h:
        errors.append(f"principal point ({cx:.0f}, {cy:.0f}) px is far from the image centre "
                      f"({w / 2:.0f}, {h / 2:.0f}): cover the whole image, corners included")
    if views < 10:
        warnings.append(f"only {views} views; 15-30 spread over the image are recommended")
    return errors, warnings
