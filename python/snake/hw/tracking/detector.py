"""ArUco detection and per-marker planar pose.

Detection uses :class:`cv2.aruco.ArucoDetector` (OpenCV >= 4.7, main module).  Each marker's
four corners are back-projected onto the horizontal plane it lies in (body markers at the
body-marker height, the goal at its own height), which gives its floor-frame centre and
heading without a per-marker PnP: a planar square seen by a calibrated camera is fully
determined by its corners and the known plane.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from snake.hw.tracking.homography import FloorProjector


@dataclass
class Detections:
    """Markers found in one frame.

    Parameters
    ----------
    ids : numpy.ndarray, shape (N,), int
        Marker ids.
    corners : numpy.ndarray, shape (N, 4, 2)
        Corners in ArUco order (TL, TR, BR, BL of the printed marker), px.
    """

    ids: np.ndarray
    corners: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)

    def lookup(self, marker_id: int) -> np.ndarray | None:
        """Corners of ``marker_id``, shape (4, 2) px, or None if it was not seen.

        If an id appears twice (a false detection), the copy with the larger image area is
        returned.
        """
        idx = np.flatnonzero(self.ids == marker_id)
        if idx.size == 0:
            return None
        if idx.size > 1:
            areas = [abs(cv2.contourArea(self.corners[i].astype(np.float32))) for i in idx]
            return self.corners[idx[int(np.argmax(areas))]]
        return self.corners[idx[0]]


def default_parameters() -> cv2.aruco.DetectorParameters:
    """OpenCV's default detector parameters with OpenCV's corner refinement off.

    The candidate search is OpenCV's own (adaptive-threshold windows 3, 13, 23 px), so no
    marker that a default :class:`cv2.aruco.ArucoDetector` finds is lost.  An earlier tuning
    (windows 7 and 17 px, for speed) lost 10 % of 16 px markers at noise 3 + blur 0.7 px
    (``tools/bench_tracking.py``).  Corner refinement is off because
    :func:`refine_corners_by_edges` replaces it: it is ~10x more accurate than
    ``CORNER_REFINE_SUBPIX`` and ``CORNER_REFINE_CONTOUR`` on 15-30 px markers (same benchmark).
    """
    p = cv2.aruco.DetectorParameters()
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    return p


def rescue_parameters() -> cv2.aruco.DetectorParameters:
    """Parameters of the second pass for expected markers the first pass missed.

    Reading the bits at 8 px per cell instead of 4 (``perspectiveRemovePixelPerCell``) and a
    looser polygon fit (``polygonalApproxAccuracyRate`` 0.05 instead of 0.03) decode small,
    blurred, noisy markers OpenCV's defaults reject (16 px markers at noise 5 + blur 1 px:
    151 of 200 found instead of 95), but each also loses a few markers the defaults find, so
    it is a second pass, not a replacement.
    """
    p = default_parameters()
    p.perspectiveRemovePixelPerCell = 8
    p.polygonalApproxAccuracyRate = 0.05
    return p


def refine_corners_by_edges(
    gray: np.ndarray,
    corners: np.ndarray,
    samples: int = 8,
    half_width: float = 2.0,
    step: float = 0.25,
    iterations: int = 2,
) -> np.ndarray:
    """Refine marker corners by fitting lines to the four outer edges of the black border.

    On markers of 15-30 px side the corners of ``cv2.aruco`` (polygon approximation plus
    ``cornerSubPix``) are off by about 0.6 px RMS, because a convex corner blurred by the
    optics is rounded and the corner window is only a few pixels.  The straight outer edges
    carry much more information: along each edge ``samples`` intensity profiles are taken
    normal to it (bilinear interpolation, ``+-half_width`` px), the edge point of each is
    the centroid of the positive (dark-to-bright, inside-to-outside) gradient, a line is
    fitted to them by total least squares, and adjacent lines are intersected.

    Parameters
    ----------
    gray : numpy.ndarray, shape (H, W), uint8
        Image.
    corners : numpy.ndarray, shape (N, 4, 2)
        Initial corners in ArUco order, px.
    samples : int
        Profiles per edge, spread over the middle 70 % of the edge (the corners are avoided).
    half_width : float
        Profile half-length, px; must stay below the border width (one marker cell).
    step : float
        Profile sampling step, px.
    iterations : int
        Refinement passes (the second recentres the profiles on the refined edges).

    Returns
    -------
    numpy.ndarray, shape (N, 4, 2)
        Refined corners, px.  A marker whose fit is degenerate (an edge without contrast,
        e.g. partly occluded) keeps its input corners.
    """
    c = np.asarray(corners, np.float64).reshape(-1, 4, 2)
    if len(c) == 0:
        return c.copy()
    # uint8 remap: its rounding (0.3 grey levels RMS) is far below sensor noise
    img = np.ascontiguousarray(gray)
    nxt = np.array([1, 2, 3, 0])
    prv = np.array([3, 0, 1, 2])
    t_edge = np.linspace(0.15, 0.85, samples)
    offs = np.arange(-half_width, half_width + 1e-9, step)
    for _ in range(iterations):
        p0 = c
        p1 = c[:, nxt]  # edge k runs from corner k to corner k+1
        d = p1 - p0
        length = np.linalg.norm(d, axis=2, keepdims=True)
        u = d / np.maximum(length, 1e-9)
        nrm = np.stack([u[..., 1], -u[..., 0]], axis=-1)
        centre = c.mean(axis=1, keepdims=True)
        mid = 0.5 * (p0 + p1)
        outward = np.sign(np.sum((mid - centre) * nrm, axis=2, keepdims=True))
        nrm = nrm * outward  # normal pointing from the black border to the quiet zone
        base = p0[:, :, None, :] + t_edge[None, None, :, None] * d[:, :, None, :]
        pts = base[:, :, :, None, :] + offs[None, None, None, :, None] * nrm[:, :, None, None, :]
        n_m = len(c)
        flat = pts.reshape(-1, len(offs), 2).astype(np.float32)
        prof = cv2.remap(img, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
        prof = prof.reshape(n_m, 4, samples, len(offs)).astype(np.float32)
        grad = np.clip(np.diff(prof, axis=-1), 0.0, None)
        wsum = grad.sum(axis=-1)
        mids = 0.5 * (offs[1:] + offs[:-1])
        shift = (grad * mids).sum(axis=-1) / np.maximum(wsum, 1e-9)
        edge_pts = base + shift[..., None] * nrm[:, :, None, :]
        # contrast check: every profile must rise by a clear step
        rise = prof[..., -1] - prof[..., 0]
        good = (rise > 20.0).all(axis=(1, 2))
        # total-least-squares line per edge
        mean = edge_pts.mean(axis=2)
        dev = edge_pts - mean[:, :, None, :]
        cov = np.einsum("mesi,mesj->meij", dev, dev)
        _, vecs = np.linalg.eigh(cov)
        direction = vecs[..., :, 1]  # largest eigenvalue
        # intersect edge k-1 and edge k for corner k
        a_pt, a_dir = mean[:, prv], direction[:, prv]
        b_pt, b_dir = mean, direction
        cross = a_dir[..., 0] * b_dir[..., 1] - a_dir[..., 1] * b_dir[..., 0]
        diff = b_pt - a_pt
        s = (diff[..., 0] * b_dir[..., 1] - diff[..., 1] * b_dir[..., 0]) / np.where(
            np.abs(cross) > 1e-6, cross, np.nan)
        new = a_pt + s[..., None] * a_dir
        ok = good & np.isfinite(new).all(axis=(1, 2)) & (
            np.linalg.norm(new - c, axis=2).max(axis=1) < 2.0)
        c = np.where(ok[:, None, None], new, c)
    return c


class MarkerDetector:
    """Wrapper over :class:`cv2.aruco.ArucoDetector` with edge-based corner refinement.

    Detection is OpenCV's default pass; if ``expected_ids`` are given and some are missing, a
    second pass with :func:`rescue_parameters` adds the missing ones it finds (ids outside
    ``expected_ids`` are never taken from it).  Every marker of the default pass is kept, so
    detection is a superset of plain ``cv2.aruco`` by construction.

    Parameters
    ----------
    dictionary : str
        ``cv2.aruco`` predefined dictionary name.
    parameters : cv2.aruco.DetectorParameters, optional
        First-pass parameters; :func:`default_parameters` if omitted.
    edge_refine : bool
        Refine corners with :func:`refine_corners_by_edges`.
    expected_ids : iterable of int, optional
        Ids the caller is looking for (the tracker passes its bodies and goal); enables the
        second pass.
    """

    def __init__(self, dictionary: str = "DICT_4X4_50",
                 parameters: cv2.aruco.DetectorParameters | None = None,
                 edge_refine: bool = True,
                 expected_ids: Iterable[int] | None = None) -> None:
        self.dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
        self.parameters = parameters if parameters is not None else default_parameters()
        self.edge_refine = edge_refine
        self.expected_ids = (frozenset() if expected_ids is None
                             else frozenset(int(i) for i in expected_ids))
        self._detector = cv2.aruco.ArucoDetector(self.dictionary, self.parameters)
        self._rescue = cv2.aruco.ArucoDetector(self.dictionary, rescue_parameters())
        self.rescued = 0  # markers added by the second pass since construction

    def detect(self, image: np.ndarray) -> Detections:
        """Detect markers in a grey (H, W) or BGR (H, W, 3) uint8 image."""
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        corners, ids, _ = self._detector.detectMarkers(gray)
        c = np.asarray(corners, np.float64).reshape(-1, 4, 2)
        i = np.zeros(0, int) if ids is None else ids.ravel().astype(int)
        missing = self.expected_ids.difference(i.tolist())
        if missing:
            corners2, ids2, _ = self._rescue.detectMarkers(gray)
            if ids2 is not None:
                i2 = ids2.ravel().astype(int)
                take = np.isin(i2, sorted(missing))
                if take.any():
                    c2 = np.asarray(corners2, np.float64).reshape(-1, 4, 2)[take]
                    c = np.concatenate([c, c2])
                    i = np.concatenate([i, i2[take]])
                    self.rescued += int(take.sum())
        if len(i) == 0:
            return Detections(np.zeros(0, int), np.zeros((0, 4, 2)))
        if self.edge_refine:
            c = refine_corners_by_edges(gray, c)
        return Detections(i, c)


def marker_plane_pose(
    corners: np.ndarray, projector: FloorProjector, height: float
) -> tuple[np.ndarray, float, float]:
    """Floor-frame centre and heading of a face-up marker.

    Parameters
    ----------
    corners : numpy.ndarray, shape (4, 2)
        Detected corners in ArUco order, px.
    projector : FloorProjector
        Camera pose and intrinsics.
    height : float
        Height of the marker surface above the floor, m.

    Returns
    -------
    centre : numpy.ndarray, shape (2,)
        Marker centre, m (the mean of the four back-projected corners, exact for a square).
    heading : float
        Angle of the marker ``x`` axis (corner 0 -> 1 and 3 -> 2, averaged), rad in (-pi, pi].
    side : float
        Mean back-projected side length, m (a plausibility check against the printed size).
    """
    w = projector.image_to_plane(corners, height)
    centre = w.mean(axis=0)
    x_axis = (w[1] - w[0]) + (w[2] - w[3])
    y_axis = (w[0] - w[3]) + (w[1] - w[2])
    # combine both edge directions (y axis rotated by -90 deg) to halve the corner noise
    direction = x_axis + np.array([y_axis[1], -y_axis[0]])
    heading = float(np.arctan2(direction[1], direction[0]))
    side = float(np.mean(np.linalg.norm(w - np.roll(w, -1, axis=0), axis=1)))
    return centre, heading, side
