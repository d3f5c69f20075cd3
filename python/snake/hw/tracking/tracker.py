"""Full camera pipeline: frame -> ArUco detections -> floor poses -> chain state -> observation."""

from __future__ import annotations

import logging
import time as _time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from snake.hw.tracking.chain_state import (
    ChainEstimator,
    ChainEstimatorConfig,
    ChainState,
    c1_observation,
    r2_observation,
)
from snake.hw.tracking.detector import Detections, MarkerDetector, marker_plane_pose
from snake.hw.tracking.homography import FloorProjector
from snake.hw.tracking.layout import NUM_BODIES, MarkerLayout

log = logging.getLogger(__name__)


@dataclass
class TrackingResult:
    """Output of :meth:`Tracker.process` for one frame.

    Attributes
    ----------
    state : ChainState
        Filtered chain and goal state.
    detections : Detections
        Raw detections of the frame.
    marker_xy : numpy.ndarray, shape (6, 2)
        Unfiltered floor positions of B1..B5 reference points and of the goal, m (NaN if
        not seen or rejected).
    marker_heading : numpy.ndarray, shape (6,)
        Unfiltered headings, rad (NaN if not seen; the goal's is its marker's heading).
    """

    state: ChainState
    detections: Detections
    marker_xy: np.ndarray
    marker_heading: np.ndarray


class Tracker:
    """Tracks the robot and the goal from overhead camera frames.

    Parameters
    ----------
    projector : FloorProjector
        Calibrated camera and its pose in the floor frame.
    layout : MarkerLayout
        Marker ids, sizes and heights.
    estimator_config : ChainEstimatorConfig, optional
        Filter tuning and link length.
    detector : MarkerDetector, optional
        Detector (default: :class:`MarkerDetector` for the layout's dictionary).
    size_tolerance : float
        A marker whose back-projected side differs from the printed one by more than this
        fraction is rejected (a misread id or a marker at the wrong height).
    """

    def __init__(
        self,
        projector: FloorProjector,
        layout: MarkerLayout | None = None,
        estimator_config: ChainEstimatorConfig | None = None,
        detector: MarkerDetector | None = None,
        size_tolerance: float = 0.25,
    ) -> None:
        self.projector = projector
        self.layout = layout or MarkerLayout()
        self.detector = detector or MarkerDetector(
            self.layout.dictionary, expected_ids=(*self.layout.body_ids, self.layout.goal_id))
        self.estimator = ChainEstimator(estimator_config)
        self.size_tolerance = size_tolerance
        self._offsets = np.asarray(self.layout.body_offsets, float)
        self.frames = 0
        self.invalid_frames = 0

    def measure(self, detections: Detections) -> tuple[np.ndarray, np.ndarray]:
        """Unfiltered floor poses of B1..B5 and the goal.

        Parameters
        ----------
        detections : Detections
            Markers of one frame.

        Returns
        -------
        xy : numpy.ndarray, shape (6, 2)
            Body reference points (marker centre plus ``body_offsets``) and goal, m; NaN if
            missing.
        heading : numpy.ndarray, shape (6,)
            Headings, rad; NaN if missing.
        """
        lay = self.layout
        xy = np.full((NUM_BODIES + 1, 2), np.nan)
        heading = np.full(NUM_BODIES + 1, np.nan)
        targets = [(k, mid, lay.body_marker_height, lay.body_marker_size)
                   for k, mid in enumerate(lay.body_ids)]
        targets.append((NUM_BODIES, lay.goal_id, lay.goal_marker_height, lay.goal_marker_size))
        for k, marker_id, height, size in targets:
            corners = detections.lookup(marker_id)
            if corners is None:
                continue
            centre, phi, side = marker_plane_pose(corners, self.projector, height)
            if abs(side / size - 1.0) > self.size_tolerance:
                log.debug("marker %d rejected: side %.4f m, printed %.4f m", marker_id, side, size)
                continue
            if k < NUM_BODIES:
                c, s = np.cos(phi), np.sin(phi)
                off = self._offsets[k]
                centre = centre + np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
            xy[k] = centre
            heading[k] = phi
        return xy, heading

    def process(self, frame: np.ndarray, timestamp: float) -> TrackingResult:
        """Run the whole pipeline on one frame.

        Parameters
        ----------
        frame : numpy.ndarray
            Grey (H, W) or BGR (H, W, 3) uint8 image.
        timestamp : float
            Capture time, s.

        Returns
        -------
        TrackingResult
        """
        det = self.detector.detect(frame)
        xy, heading = self.measure(det)
        state = self.estimator.update(timestamp, xy[:NUM_BODIES], heading[:NUM_BODIES],
                                      xy[NUM_BODIES])
        self.frames += 1
        if not state.valid:
            self.invalid_frames += 1
        return TrackingResult(state, det, xy, heading)

    def c1_observation(self, state: ChainState) -> np.ndarray:
        """C1's 8-vector of ``state`` (see :func:`snake.hw.tracking.chain_state.c1_observation`)."""
        return c1_observation(state, self.estimator)

    def r2_observation(self, state: ChainState, previous_action: np.ndarray,
                       contact: np.ndarray) -> np.ndarray:
        """R2's 19-vector (see :func:`snake.hw.tracking.chain_state.r2_observation`)."""
        return r2_observation(state, self.estimator, previous_action, contact)


class CameraSource:
    """Frames from a camera index or a video file through :class:`cv2.VideoCapture`.

    Parameters
    ----------
    source : int or str
        Camera index (``0``) or a video path.
    width, height : int
        Requested resolution, px (cameras only).
    fps : float
        Requested frame rate, Hz (cameras only).
    """

    def __init__(self, source: int | str = 0, width: int = 640, height: int = 480,
                 fps: float = 120.0) -> None:
        self.source = source
        self.is_file = isinstance(source, str) and not source.isdigit()
        self.cap = cv2.VideoCapture(int(source) if not self.is_file else source)
        if not self.cap.isOpened():
            raise FileNotFoundError(f"cannot open camera/video {source!r}")
        if not self.is_file:
            self.cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            self.cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            self.cap.set(cv2.CAP_PROP_FPS, fps)
        self._t0 = _time.monotonic()

    def read(self) -> tuple[np.ndarray | None, float]:
        """Next frame and its timestamp, s (video time for files); ``(None, t)`` at the end."""
        ok, frame = self.cap.read()
        if self.is_file:
            t = self.cap.get(cv2.CAP_PROP_POS_MSEC) * 1e-3
        else:
            t = _time.monotonic() - self._t0
        return (frame if ok else None), t

    def close(self) -> None:
        """Release the device."""
        self.cap.release()

    def __enter__(self) -> CameraSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: File suffixes read as still images (everything else is opened as a camera or video).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def iter_frames(sources: list[str], fps: float = 30.0,
                max_frames: int | None = None) -> Iterator[tuple[np.ndarray, float]]:
    """Frames and timestamps from image files, a video file or a camera.

    Parameters
    ----------
    sources : list of str
        Image paths (read in the given order, timestamps ``k / fps``), or one camera index
        (``"0"``), device path or video file.
    fps : float
        Frame rate assumed for image lists, Hz.
    max_frames : int, optional
        Stop after this many frames (a camera never ends by itself).

    Yields
    ------
    frame : numpy.ndarray
        BGR or grey uint8 image.
    t : float
        Timestamp, s.
    """
    if not sources:
        raise ValueError("no image, video or camera given")
    n = 0
    if all(Path(s).suffix.lower() in IMAGE_SUFFIXES for s in sources):
        for s in sources:
            if max_frames is not None and n >= max_frames:
                return
            img = cv2.imread(s, cv2.IMREAD_UNCHANGED)
            if img is None:
                raise FileNotFoundError(f"cannot read image {s!r}")
            if img.dtype != np.uint8:
                raise ValueError(f"{s}: need an 8-bit image, got {img.dtype}")
            if img.ndim == 3 and img.shape[2] == 4:
                img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
            yield img, n / fps
            n += 1
        return
    if len(sources) != 1:
        raise ValueError("give image files, or exactly one camera index / device / video file")
    with CameraSource(sources[0]) as cam:
        while max_frames is None or n < max_frames:
            frame, t = cam.read()
            if frame is None:
                return
            yield frame, t
            n += 1
