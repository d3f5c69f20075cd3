"""Image pixels to floor coordinates: camera pose from floor markers, plane homographies.

A marker glued on a rigid body lies in a horizontal plane ``z = h`` above the floor.  For a
calibrated camera with world-to-camera pose ``(R, t)`` the ideal (undistorted, normalised)
image point ``x ~ [r1 r2 r3 h + t] [X Y 1]^T`` of a point ``(X, Y, h)``, so every height has its
own 3x3 homography ``G_h = [r1 r2 r3 h + t]`` and ``[X Y 1]^T ~ G_h^{-1} x``.  Ignoring the
height would shift a marker at radius ``r`` from the principal point by about ``r h / H``
(``H`` camera height): 15 mm for ``h = 4 cm``, ``r = 0.6 m``, ``H = 1.6 m`` — so the height is a
parameter of every back-projection.

The pose ``(R, t)`` comes from surveyed floor markers (:func:`estimate_floor_pose`) or from a
calibration board lying on the floor in a known place.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from snake.hw.tracking import _jsonio
from snake.hw.tracking._cvcompat import undistort_normalized
from snake.hw.tracking.calibration import CameraCalibration
from snake.hw.tracking.layout import MarkerLayout

log = logging.getLogger(__name__)


@dataclass
class FloorProjector:
    """Back-projects image points onto horizontal planes of the floor frame.

    Parameters
    ----------
    calibration : CameraCalibration
        Intrinsics and distortion.
    rotation : numpy.ndarray, shape (3, 3)
        Floor-to-camera rotation ``R``.
    translation : numpy.ndarray, shape (3,)
        Floor-to-camera translation ``t``, m.
    reprojection_rms : float
        RMS reprojection error of the pose fit, px (``nan`` if unknown).
    """

    calibration: CameraCalibration
    rotation: np.ndarray
    translation: np.ndarray
    reprojection_rms: float = float("nan")

    def __post_init__(self) -> None:
        self.rotation = np.asarray(self.rotation, np.float64).reshape(3, 3)
        self.translation = np.asarray(self.translation, np.float64).reshape(3)
        self._inverse_cache: dict[float, np.ndarray] = {}

    @property
    def camera_position(self) -> np.ndarray:
        """Camera centre in the floor frame, shape (3,), m."""
        return -self.rotation.T @ self.translation

    def homography(self, height: float = 0.0) -> np.ndarray:
        """Plane-to-normalised-image homography ``G_h`` for the plane ``z = height``.

        Parameters
        ----------
        height : float
            Plane height, m.

        Returns
        -------
        numpy.ndarray, shape (3, 3)
            Maps ``[X, Y, 1]`` (m) to homogeneous normalised image coordinates.
        """
        r = self.rotation
        return np.column_stack([r[:, 0], r[:, 1], r[:, 2] * height + self.translation])

    def pixel_homography(self, height: float = 0.0) -> np.ndarray:
        """Plane-to-undistorted-pixel homography ``K G_h``, shape (3, 3)."""
        return self.calibration.camera_matrix @ self.homography(height)

    def _inverse(self, height: float) -> np.ndarray:
        key = float(height)
        inv = self._inverse_cache.get(key)
        if inv is None:
            inv = np.linalg.inv(self.homography(key))
            self._inverse_cache[key] = inv
        return inv

    def image_to_plane(self, pixels: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Floor-frame ``(x, y)`` of image points lying on the plane ``z = height``.

        Parameters
        ----------
        pixels : numpy.ndarray, shape (N, 2)
            Observed (distorted) pixel coordinates, px.
        height : float
            Height of the plane the points lie on, m.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            Floor coordinates, m.
        """
        norm = undistort_normalized(
            pixels, self.calibration.camera_matrix, self.calibration.dist_coeffs
        )
        h = np.column_stack([norm, np.ones(len(norm))]) @ self._inverse(height).T
        return h[:, :2] / h[:, 2:3]

    def plane_to_image(self, points: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Distorted pixels of floor-frame points ``(x, y)`` at ``z = height``, shape (N, 2) px."""
        pts = np.asarray(points, np.float64).reshape(-1, 2)
        xyz = np.column_stack([pts, np.full(len(pts), height)])
        rvec, _ = cv2.Rodrigues(self.rotation)
        px, _ = cv2.projectPoints(xyz.reshape(-1, 1, 3), rvec, self.translation,
                                  self.calibration.camera_matrix,
                                  self.calibration.dist_coeffs)
        return px.reshape(-1, 2)

    def to_json(self, path: str | Path) -> None:
        """Write the pose (not the intrinsics) as JSON."""
        Path(path).write_text(json.dumps({
            "rotation": self.rotation.tolist(),
            "translation": self.translation.tolist(),
            "reprojection_rms": self.reprojection_rms,
        }, indent=2))

    @classmethod
    def from_json(cls, path: str | Path, calibration: CameraCalibration) -> FloorProjector:
        """Read a pose written by :meth:`to_json` (strictly checked; ValueError)."""
        data = _jsonio.read_object(path, {"rotation", "translation"}, {"reprojection_rms"})
        rot = _jsonio.array(data["rotation"], (3, 3), f"{path}: rotation")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
            raise ValueError(f"{path}: rotation is not a rotation matrix")
        t = _jsonio.array(data["translation"], (3,), f"{path}: translation")
        rms = _jsonio.number(data.get("reprojection_rms", float("nan")),
                             f"{path}: reprojection_rms", allow_nan=True)
        return cls(calibration, rot, t, rms)


def estimate_floor_pose(
    corners: np.ndarray,
    ids: np.ndarray,
    layout: MarkerLayout,
    calibration: CameraCalibration,
) -> FloorProjector:
    """Camera pose in the floor frame from detected surveyed floor markers.

    Parameters
    ----------
    corners : numpy.ndarray, shape (N, 4, 2)
        Detected marker corners in ArUco order, px.
    ids : numpy.ndarray, shape (N,)
        Detected ids.
    layout : MarkerLayout
        Must list the floor markers with their surveyed poses.
    calibration : CameraCalibration
        Intrinsics.

    Returns
    -------
    FloorProjector
        Pose fitted by ``cv2.solvePnP`` (iterative, all corners) with its RMS reprojection error.

    Raises
    ------
    ValueError
        If fewer than two floor markers are visible (eight coplanar corners are the minimum
        used here, so the fit is over-determined and a wrong id shows in the residual).
    """
    by_id = {m.marker_id: m for m in layout.floor_markers}
    obj, img = [], []
    for c, i in zip(np.asarray(corners).reshape(-1, 4, 2), np.asarray(ids).ravel(), strict=True):
        if int(i) in by_id:
            obj.append(by_id[int(i)].corners())
            img.append(c)
    if len(obj) < 2:
        raise ValueError(
            f"need at least 2 visible floor markers of {sorted(by_id)}, saw {len(obj)}"
        )
    obj_pts = np.concatenate(obj).astype(np.float64)
    img_pts = np.concatenate(img).astype(np.float64)
    k, dist = calibration.camera_matrix, calibration.dist_coeffs
    ok, rvec, tvec = cv2.solvePnP(obj_pts, img_pts, k, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise ValueError("solvePnP failed on the floor markers")
    rvec, tvec = cv2.solvePnPRefineLM(obj_pts, img_pts, k, dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj_pts, rvec, tvec, k, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img_pts) ** 2, axis=1))))
    rot, _ = cv2.Rodrigues(rvec)
    log.info("floor pose from %d markers: rms %.3f px, camera at %s m", len(obj), rms,
             np.round(-rot.T @ tvec.ravel(), 3))
    return FloorProjector(calibration, rot, tvec.ravel(), rms)


#: Reprojection RMS of a good / still usable floor pose, px.
FLOOR_RMS_GOOD = 0.5
FLOOR_RMS_USABLE = 1.5


def floor_pose_problems(projector: FloorProjector, layout: MarkerLayout,
                        expected_height: float | None = None) -> tuple[list[str], list[str]]:
    """Checks of a floor pose a person should act on.

    Parameters
    ----------
    projector : FloorProjector
        Result of :func:`estimate_floor_pose`.
    layout : MarkerLayout
        Supplies the body-marker size for the resolution check.
    expected_height : float, optional
        Measured camera height above the floor, m; a fitted height more than 10 % off means
        wrong printed marker sizes or a wrong survey.

    Returns
    -------
    errors, warnings : list of str
    """
    errors, warnings = [], []
    height = float(projector.camera_position[2])
    rms = projector.reprojection_rms
    if not np.isfinite(rms) or rms > FLOOR_RMS_USABLE:
        errors.append(f"reprojection RMS {rms:.2f} px > {FLOOR_RMS_USABLE} px: a floor marker "
                      "is misplaced in layout.json (position, yaw or size) or not flat")
    elif rms > FLOOR_RMS_GOOD:
        warnings.append(f"reprojection RMS {rms:.2f} px > {FLOOR_RMS_GOOD} px: check the survey")
    if not 0.3 < height < 6.0:
        errors.append(f"camera height {height:.2f} m is implausible (camera below the floor or "
                      "marker sizes in layout.json wrong)")
    elif expected_height is not None and abs(height / expected_height - 1.0) > 0.10:
        errors.append(f"camera height {height:.2f} m, expected {expected_height:.2f} m: the "
                      "printed floor-marker size differs from layout.json (print at 100 %)")
    tilt = camera_tilt_deg(projector)
    if tilt > 25.0:
        warnings.append(f"optical axis {tilt:.0f} deg from vertical: markers far from the "
                        "camera get small and oblique")
    fx = projector.calibration.camera_matrix[0, 0]
    body_px = fx * layout.body_marker_size / max(height - layout.body_marker_height, 1e-3)
    if body_px < 14.0:
        warnings.append(f"body markers are ~{body_px:.0f} px wide: below ~14 px detection "
                        "becomes unreliable; lower the camera or print larger markers")
    return errors, warnings


def camera_tilt_deg(projector: FloorProjector) -> float:
    """Angle between the optical axis and straight down, deg."""
    return float(np.degrees(np.arccos(np.clip(-projector.rotation[2, 2], -1.0, 1.0))))
