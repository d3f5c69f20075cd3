"""Small shims over OpenCV API differences between the 4.x and 5.x Python bindings."""

from __future__ import annotations

import cv2
import numpy as np

#: Iterate the undistortion until 1e-9 (normalised units) or 30 iterations.
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-9)


def undistort_normalized(
    pixels: np.ndarray, camera_matrix: np.ndarray, dist_coeffs: np.ndarray | None
) -> np.ndarray:
    """Distorted pixels to ideal normalised image coordinates.

    Parameters
    ----------
    pixels : numpy.ndarray, shape (N, 2)
        Observed (distorted) pixel coordinates, px.
    camera_matrix : numpy.ndarray, shape (3, 3)
        Intrinsics ``K``, px.
    dist_coeffs : numpy.ndarray or None
        OpenCV distortion coefficients.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        ``(x, y)`` with ``x = X / Z``, ``y = Y / Z`` in the camera frame (dimensionless).
    """
    src = np.ascontiguousarray(pixels, np.float64).reshape(-1, 1, 2)
    if src.shape[0] == 0:
        return np.zeros((0, 2))
    dist = np.zeros(5) if dist_coeffs is None else np.asarray(dist_coeffs, np.float64)
    if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4.x
        out = cv2.undistortPointsIter(src, camera_matrix, dist, None, None, UNDISTORT_CRITERIA)
    else:  # OpenCV 5.x: undistortPoints takes the criteria itself
        out = cv2.undistortPoints(src, camera_matrix, dist, None, None, None, UNDISTORT_CRITERIA)
    return out.reshape(-1, 2)
