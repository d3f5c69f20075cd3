"""Overhead scenes rendered with OpenCV's own marker generator, independent of snake's renderer.

Test support (also used by ``tools/bench_tracking.py``): nothing here imports
``snake.hw.tracking``, so detector tests do not share code with what they test.

Each marker image is ``cv2.aruco.generateImageMarker`` with a white quiet zone, mapped into a
4x supersampled frame by the exact plane homography ``K [r1 r2 r3 h + t]`` of its height
(``cv2.warpPerspective``), averaged down to 640x480 (``INTER_AREA``), then blurred (Gaussian,
``blur`` px) and given Gaussian noise (``noise`` grey levels).  No lens distortion, so the true
corners are the pinhole projections of the marker's world corners.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

#: Supersampling factor of the renderer.
SUPERSAMPLE = 4
#: Focal length, px, and camera height, m, of the default overhead camera (2.6 mm/px on the
#: floor, a 50 mm marker at 40 mm height is ~19.7 px wide).
FOCAL = 600.0
CAMERA_HEIGHT = 1.6
IMAGE_SIZE = (640, 480)


@dataclass
class OverheadCamera:
    """Pinhole camera 1.6 m above the floor looking down, slightly tilted.

    ``rotation``/``translation`` map floor points into the camera (OpenCV axes).
    """

    camera_matrix: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    image_size: tuple[int, int] = IMAGE_SIZE

    @classmethod
    def default(cls, tilt: tuple[float, float] = (0.03, -0.02),
                height: float = CAMERA_HEIGHT) -> OverheadCamera:
        w, h = IMAGE_SIZE
        k = np.array([[FOCAL, 0, w / 2 - 0.5 + 3.0], [0, FOCAL, h / 2 - 0.5 - 2.0], [0, 0, 1]])
        # camera x = floor x, camera y = -floor y, camera z = -floor z (looking down)
        down = np.diag([1.0, -1.0, -1.0])
        rx, _ = cv2.Rodrigues(np.array([tilt[0], 0.0, 0.0]))
        ry, _ = cv2.Rodrigues(np.array([0.0, tilt[1], 0.0]))
        rot = ry @ rx @ down
        centre = np.array([0.0, 0.0, height])
        return cls(k, rot, -rot @ centre)

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """Pixels of floor-frame points, shape (N, 2)."""
        cam = np.asarray(xyz, float).reshape(-1, 3) @ self.rotation.T + self.translation
        px = cam @ self.camera_matrix.T
        return px[:, :2] / px[:, 2:3]


def square_corners(x: float, y: float, yaw: float, side: float, z: float) -> np.ndarray:
    """World corners (TL, TR, BR, BL as printed; marker x axis = yaw), shape (4, 3)."""
    h = 0.5 * side
    local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
    c, s = np.cos(yaw), np.sin(yaw)
    xy = local @ np.array([[c, s], [-s, c]]) + [x, y]
    return np.column_stack([xy, np.full(4, z)])


@dataclass
class Marker:
    """A face-up marker: id, centre (m), yaw (rad), black-square side (m), height (m)."""

    marker_id: int
    x: float
    y: float
    yaw: float
    side: float
    z: float


@dataclass
class Scene:
    """Markers of one frame and the plates under the body markers."""

    markers: list[Marker]
    plates: list[tuple[float, float, float, float, float, float]] = field(default_factory=list)


def marker_image(dictionary: int, marker_id: int, cell_px: int = 16) -> tuple[np.ndarray, float]:
    """Marker with a one-cell quiet zone; returns the image and its side / black-square side."""
    d = cv2.aruco.getPredefinedDictionary(dictionary)
    cells = d.markerSize + 2
    img = cv2.aruco.generateImageMarker(d, marker_id, cells * cell_px, borderBits=1)
    img = cv2.copyMakeBorder(img, cell_px, cell_px, cell_px, cell_px, cv2.BORDER_CONSTANT,
                             value=255)
    return img, (cells + 2) / cells


def render(camera: OverheadCamera, scene: Scene, blur: float = 0.7, noise: float = 3.0,
           dictionary: int = cv2.aruco.DICT_4X4_50, seed: int = 0) -> np.ndarray:
    """Grey 640x480 uint8 frame of ``scene``."""
    rng = np.random.default_rng(seed)
    s = SUPERSAMPLE
    w, h = camera.image_size
    # floor: mid grey with a smooth texture (concrete/lino), never marker-like
    low = cv2.resize(rng.normal(0, 12, (12, 16)).astype(np.float32), (w * s, h * s),
                     interpolation=cv2.INTER_CUBIC)
    canvas = np.clip(130.0 + low, 0, 255).astype(np.float32)
    for x, y, yaw, length, width, z in scene.plates:
        c, sn = np.cos(yaw), np.sin(yaw)
        local = np.array([[-length, width], [length, width], [length, -width],
                          [-length, -width]]) * 0.5
        xy = local @ np.array([[c, sn], [-sn, c]]) + [x, y]
        px = _to_super(camera.project(np.column_stack([xy, np.full(4, z)])))
        cv2.fillConvexPoly(canvas, np.round(px * 16).astype(np.int32), 55.0,
                           lineType=cv2.LINE_AA, shift=4)
    for m in scene.markers:
        tex, ratio = marker_image(dictionary, m.marker_id)
        n = tex.shape[0]
        dst = _to_super(camera.project(square_corners(m.x, m.y, m.yaw, m.side * ratio, m.z)))
        # texture pixel centres at i + 0.5 span the square [0, n]
        src = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float64) - 0.5
        hmg = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32))
        warped = cv2.warpPerspective(tex.astype(np.float32), hmg, (w * s, h * s),
                                     flags=cv2.INTER_LINEAR, borderValue=0.0)
        mask = cv2.warpPerspective(np.ones_like(tex, np.float32), hmg, (w * s, h * s),
                                   flags=cv2.INTER_LINEAR, borderValue=0.0)
        canvas = canvas * (1.0 - mask) + warped
    # supersampled pixel (i, j) covers image pixel ((i + 0.5) / s - 0.5)
    img = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.normal(0.0, noise, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def true_corners(camera: OverheadCamera, m: Marker) -> np.ndarray:
    """Image corners of the black square of ``m`` in ArUco order, shape (4, 2) px."""
    return camera.project(square_corners(m.x, m.y, m.yaw, m.side, m.z))


def _to_super(px: np.ndarray) -> np.ndarray:
    """Image px (pixel centres at integers) to supersampled px (same convention).

    Image pixel ``u`` covers ``[u - 0.5, u + 0.5]``, i.e. supersampled ``[(u - 0.5 + 0.5) s,
    (u + 0.5 + 0.5) s]`` minus half a supersampled pixel; ``INTER_AREA`` by an integer factor
    averages exactly those blocks.
    """
    return (px + 0.5) * SUPERSAMPLE - 0.5


BODY_IDS = (1, 2, 3, 4, 5)
GOAL_ID = 10
FLOOR_IDS = (20, 21, 22, 23)
BODY_SIDE = 0.05
BODY_HEIGHT = 0.04
GOAL_SIDE = 0.08
FLOOR_SIDE = 0.08
FLOOR_XY = ((0.6, 0.42), (-0.6, 0.42), (-0.6, -0.42), (0.6, -0.42))
#: Spacing of the body centres along the chain, m (body 0.04 m + link 0.0625 m).
BODY_PITCH = 0.1025


def robot_scene(head: np.ndarray, yaw: float, bends: np.ndarray, goal: np.ndarray,
                goal_yaw: float = 0.3) -> Scene:
    """A 5-body robot with B1 at ``head`` heading ``yaw`` and relative bends (4,), the goal and
    the four floor markers."""
    xy, yaws = [np.asarray(head, float)], [float(yaw)]
    for k in range(4):
        xy.append(xy[-1] - BODY_PITCH * np.array([np.cos(yaws[-1]), np.sin(yaws[-1])]))
        yaws.append(yaws[-1] + bends[k])
    markers = [Marker(i, p[0], p[1], a, BODY_SIDE, BODY_HEIGHT)
               for i, p, a in zip(BODY_IDS, xy, yaws, strict=True)]
    markers.append(Marker(GOAL_ID, goal[0], goal[1], goal_yaw, GOAL_SIDE, 0.0))
    markers += [Marker(i, x, y, 0.0, FLOOR_SIDE, 0.0)
                for i, (x, y) in zip(FLOOR_IDS, FLOOR_XY, strict=True)]
    plates = [(p[0], p[1], a, 0.085, 0.075, BODY_HEIGHT - 0.001)
              for p, a in zip(xy, yaws, strict=True)]
    return Scene(markers, plates)


def overhead_scenes(n: int = 6, seed: int = 20) -> list[Scene]:
    """``n`` scenes: a 5-body robot (random pose and bend), goal and four floor markers."""
    rng = np.random.default_rng(seed)
    scenes = []
    for _ in range(n):
        while True:
            head = rng.uniform([-0.4, -0.25], [0.4, 0.25])
            yaw = rng.uniform(-np.pi, np.pi)
            bends = rng.uniform(-0.45, 0.45, 4)
            scene = robot_scene(head, yaw, bends, np.zeros(2))
            xy = np.array([[m.x, m.y] for m in scene.markers[:5]])
            if np.all(np.abs(xy) < [0.5, 0.33]):
                break
        while True:
            goal = rng.uniform([-0.45, -0.3], [0.45, 0.3])
            if np.min(np.linalg.norm(xy - goal, axis=1)) > 0.15:
                break
        scenes.append(robot_scene(head, yaw, bends, goal, rng.uniform(-np.pi, np.pi)))
    return scenes


def board_views(texture: np.ndarray, width_m: float, n: int = 14, seed: int = 1,
                noise: float = 2.0) -> tuple[np.ndarray, list[np.ndarray]]:
    """Views of a flat printed sheet (``texture`` covering ``width_m`` metres) at varied tilts
    and positions filling the image, as a person waving a calibration board would take.

    Returns the camera matrix and the grey 640x480 frames.
    """
    rng = np.random.default_rng(seed)
    cam = OverheadCamera.default()
    k = cam.camera_matrix
    w, h = cam.image_size
    th, tw = texture.shape[:2]
    height_m = width_m * th / tw
    frames = []
    for v in range(n):
        rot, _ = cv2.Rodrigues(np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.3, 0.3)]))
        ang = 2 * np.pi * v / n
        centre = np.array([0.12 * np.cos(ang), 0.09 * np.sin(ang), rng.uniform(0.45, 0.6)])
        local = np.array([[-width_m, -height_m], [width_m, -height_m], [width_m, height_m],
                          [-width_m, height_m]]) * 0.5
        pts = np.column_stack([local, np.zeros(4)]) @ rot.T + centre
        px = pts @ k.T
        dst = _to_super(px[:, :2] / px[:, 2:3])
        src = np.array([[0, 0], [tw, 0], [tw, th], [0, th]], np.float64) - 0.5
        hmg = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32))
        s = SUPERSAMPLE
        canvas = cv2.warpPerspective(texture.astype(np.float32), hmg, (w * s, h * s),
                                     flags=cv2.INTER_LINEAR, borderValue=90.0)
        img = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
        img = cv2.GaussianBlur(img, (0, 0), 0.6) + rng.normal(0, noise, img.shape)
        frames.append(np.clip(np.round(img), 0, 255).astype(np.uint8))
    return k, frames
