"""Synthetic camera images with known marker poses, for the tests (test support code).

The renderer ray-casts every pixel of a (supersampled) pinhole camera with radial/tangential
distortion onto textured planar patches (floor, rigid-body plates, ArUco markers, calibration
boards) and composites them, so the ground truth of every marker corner is exact up to the
anti-aliasing filter.  Degradations (sensor noise, defocus blur, motion blur, occluders,
illumination gradient) are applied on top.

Frames
------
World: floor frame, ``z`` up, m.  Camera: OpenCV convention (``x`` right, ``y`` down, ``z``
along the optical axis); ``rotation`` and ``translation`` map world points into the camera,
``p_cam = R p_world + t``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from snake.hw.tracking._cvcompat import undistort_normalized
from snake.hw.tracking.layout import NUM_BODIES, MarkerLayout


@dataclass
class PinholeCamera:
    """Calibrated camera with its pose in the world.

    Parameters
    ----------
    camera_matrix : numpy.ndarray, shape (3, 3)
        Intrinsics ``K``, px.
    dist_coeffs : numpy.ndarray, shape (5,)
        OpenCV distortion ``(k1, k2, p1, p2, k3)``.
    rotation : numpy.ndarray, shape (3, 3)
        World-to-camera rotation.
    translation : numpy.ndarray, shape (3,)
        World-to-camera translation, m.
    image_size : tuple of int
        ``(width, height)``, px.
    """

    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    image_size: tuple[int, int] = (640, 480)

    @classmethod
    def overhead(
        cls,
        height: float = 1.6,
        focal: float = 600.0,
        image_size: tuple[int, int] = (640, 480),
        dist_coeffs: tuple[float, ...] = (-0.12, 0.05, 0.0005, -0.0003, 0.0),
        center: tuple[float, float] = (0.0, 0.0),
        tilt: tuple[float, float] = (0.0, 0.0),
    ) -> PinholeCamera:
        """A ceiling camera looking straight down (optionally tilted).

        Parameters
        ----------
        height : float
            Camera height above the floor, m.
        focal : float
            Focal length, px.
        image_size : tuple of int
            ``(width, height)``, px.
        dist_coeffs : tuple of float
            OpenCV distortion coefficients.
        center : tuple of float
            Floor point below the camera, m.
        tilt : tuple of float
            Small rotations about camera ``x`` and ``y``, rad.

        Returns
        -------
        PinholeCamera
            Image ``x`` runs along floor ``+x``, image ``y`` along floor ``-y``.
        """
        w, h = image_size
        k = np.array([[focal, 0.0, (w - 1) / 2 + 3.0], [0.0, focal, (h - 1) / 2 - 2.0], [0, 0, 1]])
        base = np.diag([1.0, -1.0, -1.0])
        tilt_rot, _ = cv2.Rodrigues(np.array([tilt[0], tilt[1], 0.0]))
        rot = tilt_rot @ base
        cam_pos = np.array([center[0], center[1], height])
        return cls(k, np.asarray(dist_coeffs, float), rot, -rot @ cam_pos, image_size)

    @property
    def position(self) -> np.ndarray:
        """Camera centre in the world, shape (3,), m."""
        return -self.rotation.T @ self.translation

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project world points, shape (N, 3) m, to distorted pixels, shape (N, 2) px."""
        rvec, _ = cv2.Rodrigues(self.rotation)
        px, _ = cv2.projectPoints(
            np.asarray(points, np.float64).reshape(-1, 1, 3),
            rvec,
            self.translation.astype(np.float64),
            self.camera_matrix,
            self.dist_coeffs,
        )
        return px.reshape(-1, 2)


@dataclass
class PlanarPatch:
    """A textured rectangle in 3-D.

    Parameters
    ----------
    origin : numpy.ndarray, shape (3,)
        Centre of the rectangle, m.
    axis_u, axis_v : numpy.ndarray, shape (3,)
        Unit vectors along the texture's right and up directions.
    width, height : float
        Extent along ``axis_u`` and ``axis_v``, m.
    texture : numpy.ndarray, shape (Th, Tw), uint8
        Grey texture; row 0 is the ``+axis_v`` edge.
    """

    origin: np.ndarray
    axis_u: np.ndarray
    axis_v: np.ndarray
    width: float
    height: float
    texture: np.ndarray

    @classmethod
    def on_plane(
        cls, x: float, y: float, yaw: float, z: float, width: float, height: float, texture
    ) -> PlanarPatch:
        """A face-up patch at height ``z`` with heading ``yaw`` (rad) of its ``u`` axis."""
        c, s = np.cos(yaw), np.sin(yaw)
        return cls(
            np.array([x, y, z]), np.array([c, s, 0.0]), np.array([-s, c, 0.0]), width, height,
            np.ascontiguousarray(texture, np.uint8),
        )

    def corners(self) -> np.ndarray:
        """World corners, shape (4, 3), m."""
        hu, hv = 0.5 * self.width * self.axis_u, 0.5 * self.height * self.axis_v
        return np.array(
            [self.origin - hu + hv, self.origin + hu + hv, self.origin + hu - hv,
             self.origin - hu - hv]
        )


def marker_texture(dictionary_name: str, marker_id: int, cell_px: int = 12,
                   quiet_cells: float = 1.0) -> tuple[np.ndarray, float]:
    """ArUco marker image with a white quiet zone.

    Parameters
    ----------
    dictionary_name : str
        ``cv2.aruco`` predefined dictionary name.
    marker_id : int
        Marker id.
    cell_px : int
        Texture pixels per marker cell.
    quiet_cells : float
        Width of the white margin, in cells.

    Returns
    -------
    texture : numpy.ndarray, uint8
        Square texture.
    scale : float
        Texture side divided by the black-square side.
    """
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary_name))
    cells = dictionary.markerSize + 2
    img = cv2.aruco.generateImageMarker(dictionary, marker_id, cells * cell_px, borderBits=1)
    pad = round(quiet_cells * cell_px)
    img = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    return img, img.shape[0] / (cells * cell_px)


def checkerboard_texture(inner: tuple[int, int], square_px: int = 40) -> np.ndarray:
    """Checkerboard with ``inner`` = (cols, rows) inner corners and a one-square white margin."""
    cols, rows = inner[0] + 1, inner[1] + 1
    yy, xx = np.mgrid[0:rows, 0:cols]
    board = np.where((xx + yy) % 2 == 0, 0, 255).astype(np.uint8)
    board = np.kron(board, np.ones((square_px, square_px), np.uint8))
    return cv2.copyMakeBorder(board, square_px, square_px, square_px, square_px,
                              cv2.BORDER_CONSTANT, value=255)


@dataclass
class Degradation:
    """Image degradations applied after rendering.

    Parameters
    ----------
    noise_sigma : float
        Std of additive Gaussian noise, grey levels.
    blur_sigma : float
        Std of an isotropic Gaussian (defocus) blur, px; 0 disables it.
    motion_blur_px : float
        Length of a linear motion-blur kernel, px; 0 disables it.
    motion_angle : float
        Direction of the motion blur in the image, rad.
    gain_gradient : float
        Relative illumination drop from the left to the right image edge.
    """

    noise_sigma: float = 0.0
    blur_sigma: float = 0.0
    motion_blur_px: float = 0.0
    motion_angle: float = 0.0
    gain_gradient: float = 0.0

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Degrade a float image in grey levels (0..255); returns uint8."""
        img = image.astype(np.float32)
        if self.gain_gradient:
            ramp = 1.0 - self.gain_gradient * np.linspace(0.0, 1.0, img.shape[1], dtype=np.float32)
            img *= ramp[None, :]
        if self.motion_blur_px > 1.0:
            n = int(np.ceil(self.motion_blur_px)) | 1
            kernel = np.zeros((n, n), np.float32)
            c = n // 2
            d = 0.5 * (self.motion_blur_px - 1)
            p0 = (c - d * np.cos(self.motion_angle), c - d * np.sin(self.motion_angle))
            p1 = (c + d * np.cos(self.motion_angle), c + d * np.sin(self.motion_angle))
            for s in np.linspace(0.0, 1.0, 4 * n):
                kx = p0[0] + s * (p1[0] - p0[0])
                ky = p0[1] + s * (p1[1] - p0[1])
                kernel[round(ky), round(kx)] += 1.0
            img = cv2.filter2D(img, -1, kernel / kernel.sum())
        if self.blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_sigma)
        if self.noise_sigma > 0:
            img += rng.normal(0.0, self.noise_sigma, img.shape).astype(np.float32)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)


@dataclass
class SnakeScene:
    """Ground truth of one synthetic frame.

    Parameters
    ----------
    body_xy : numpy.ndarray, shape (5, 2)
        Marker centres of B1..B5, m.
    body_yaw : numpy.ndarray, shape (5,)
        Body headings, rad.
    goal_xy : numpy.ndarray, shape (2,)
        Goal marker centre, m.
    occluded : tuple of int
        Indices (0..4 bodies, 5 = goal) that the renderer covers with an occluder.
    """

    body_xy: np.ndarray
    body_yaw: np.ndarray
    goal_xy: np.ndarray
    occluded: tuple[int, ...] = ()


def snake_chain_pose(
    head_xy: tuple[float, float],
    head_yaw: float,
    link_angles: np.ndarray,
    body_lengths: tuple[float, ...] = (0.07, 0.05, 0.05, 0.05, 0.06),
    link_length: float = 0.0625,
) -> tuple[np.ndarray, np.ndarray]:
    """Body centres and headings of a chain with constant-curvature links.

    Each soft link is an arc of length ``link_length``; rigid bodies are straight segments.
    Sign convention of :mod:`snake.sim.robot`: ``link_angles[i] = phi_{i+1} - phi_i`` (tail-side
    minus head-side heading), so a positive angle means the head-side body is turned to the
    right of the tail-side one and the link curvature is ``link_angles[i] / link_length``.

    Parameters
    ----------
    head_xy : tuple of float
        Centre of B1, m.
    head_yaw : float
        Heading of B1, rad.
    link_angles : numpy.ndarray, shape (4,)
        ``phi_{i+1} - phi_i``, rad.
    body_lengths : tuple of float, length 5
        Rigid body lengths B1..B5, m (defaults: ``snake.sim.robot.RobotParams``).
    link_length : float
        Link arc length, m.

    Returns
    -------
    xy : numpy.ndarray, shape (5, 2)
        Body centres, m.
    yaw : numpy.ndarray, shape (5,)
        Body headings, rad.
    """
    xy = np.zeros((NUM_BODIES, 2))
    yaw = np.zeros(NUM_BODIES)
    xy[0] = head_xy
    yaw[0] = head_yaw
    for i, a in enumerate(np.asarray(link_angles, float)):
        fwd = np.array([np.cos(yaw[i]), np.sin(yaw[i])])
        p = xy[i] - 0.5 * body_lengths[i] * fwd  # rear end of body i
        # walking tail -> head along the link the heading changes by dphi = phi_i - phi_{i+1}
        dphi = -a
        if abs(dphi) < 1e-9:
            p = p - link_length * fwd
        else:
            r = link_length / dphi  # signed radius, centre on the left for dphi > 0
            left = np.array([-fwd[1], fwd[0]])
            centre = p + r * left
            ang = yaw[i] - np.pi / 2 - dphi
            p = centre + r * np.array([np.cos(ang), np.sin(ang)])
        yaw[i + 1] = yaw[i] + a
        rear_fwd = np.array([np.cos(yaw[i + 1]), np.sin(yaw[i + 1])])
        xy[i + 1] = p - 0.5 * body_lengths[i + 1] * rear_fwd
    return xy, yaw


@dataclass
class SceneRenderer:
    """Renders snake scenes and calibration boards for one camera.

    Parameters
    ----------
    camera : PinholeCamera
        Camera model and pose.
    layout : MarkerLayout
        Marker ids, sizes and heights.
    supersample : int
        Rendering supersampling factor (anti-aliasing).
    body_plate : tuple of float
        Footprint (length, width) of the rigid-body plates under the markers, m.
    seed : int
        Seed of the floor texture and of the degradations.
    """

    camera: PinholeCamera
    layout: MarkerLayout = field(default_factory=MarkerLayout)
    supersample: int = 2
    body_plate: tuple[float, float] = (0.085, 0.075)
    seed: int = 0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        w, h = self.camera.image_size
        s = self.supersample
        # pixel-centre grid of the supersampled image, in original-image pixel coordinates
        us = (np.arange(w * s) + 0.5) / s - 0.5
        vs = (np.arange(h * s) + 0.5) / s - 0.5
        uu, vv = np.meshgrid(us, vs)
        pts = np.stack([uu.ravel(), vv.ravel()], 1)
        norm = undistort_normalized(
            pts, self.camera.camera_matrix, self.camera.dist_coeffs
        ).reshape(h * s, w * s, 2)
        rays = np.concatenate([norm, np.ones((h * s, w * s, 1))], axis=2)
        self._rays = (rays @ self.camera.rotation).astype(np.float64)  # world directions
        self._centre = self.camera.position
        self._textures: dict[int, tuple[np.ndarray, float]] = {}
        self._floor = self._render_floor()

    # ------------------------------------------------------------------ rendering core
    def _render_floor(self) -> np.ndarray:
        h, w = self._rays.shape[:2]
        d = self._rays
        t = -self._centre[2] / d[..., 2]
        x = self._centre[0] + t * d[..., 0]
        y = self._centre[1] + t * d[..., 1]
        # smooth mid-grey floor with a faint low-frequency pattern
        rng = np.random.default_rng(self.seed + 1)
        k = rng.normal(size=(4, 2)) * 3.0
        ph = rng.uniform(0, 2 * np.pi, 4)
        floor = 150.0 + sum(6.0 * np.sin(k[i, 0] * x + k[i, 1] * y + ph[i]) for i in range(4))
        return floor.astype(np.float32).reshape(h, w)

    def _composite(self, canvas: np.ndarray, patch: PlanarPatch) -> None:
        """Paint ``patch`` into the supersampled float canvas (in place)."""
        s = self.supersample
        px = self.camera.project(patch.corners()) * s + (s - 1) / 2
        hh, ww = canvas.shape
        x0 = int(np.clip(np.floor(px[:, 0].min()) - 2 * s, 0, ww))
        x1 = int(np.clip(np.ceil(px[:, 0].max()) + 2 * s, 0, ww))
        y0 = int(np.clip(np.floor(px[:, 1].min()) - 2 * s, 0, hh))
        y1 = int(np.clip(np.ceil(px[:, 1].max()) + 2 * s, 0, hh))
        if x1 <= x0 or y1 <= y0:
            return
        d = self._rays[y0:y1, x0:x1]
        normal = np.cross(patch.axis_u, patch.axis_v)
        denom = d @ normal
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((patch.origin - self._centre) @ normal) / denom
        p = self._centre + t[..., None] * d - patch.origin
        a = p @ patch.axis_u
        b = p @ patch.axis_v
        th, tw = patch.texture.shape
        mapx = ((a / patch.width + 0.5) * tw - 0.5).astype(np.float32)
        mapy = ((0.5 - b / patch.height) * th - 0.5).astype(np.float32)
        bad = ~np.isfinite(t) | (t <= 0)
        mapx[bad] = -10.0
        mapy[bad] = -10.0
        tex = cv2.remap(patch.texture.astype(np.float32), mapx, mapy, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        mask = cv2.remap(np.ones_like(patch.texture, np.float32), mapx, mapy, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        view = canvas[y0:y1, x0:x1]
        view *= 1.0 - mask
        view += tex

    def _finish(self, canvas: np.ndarray, degradation: Degradation | None) -> np.ndarray:
        w, h = self.camera.image_size
        img = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
        return (degradation or Degradation()).apply(img, self.rng)

    def _marker(self, marker_id: int) -> tuple[np.ndarray, float]:
        if marker_id not in self._textures:
            self._textures[marker_id] = marker_texture(self.layout.dictionary, marker_id)
        return self._textures[marker_id]

    def render_patches(self, patches: list[PlanarPatch],
                       degradation: Degradation | None = None) -> np.ndarray:
        """Render arbitrary patches over the floor; returns a uint8 grey image (H, W)."""
        canvas = self._floor.copy()
        for patch in patches:
            self._composite(canvas, patch)
        return self._finish(canvas, degradation)

    # ------------------------------------------------------------------ scenes
    def scene_patches(self, scene: SnakeScene) -> list[PlanarPatch]:
        """Patches (body plates, markers, goal, floor markers) for a scene."""
        lay = self.layout
        patches: list[PlanarPatch] = []
        for fm in lay.floor_markers:
            tex, scale = self._marker(fm.marker_id)
            patches.append(PlanarPatch.on_plane(fm.x, fm.y, fm.yaw, 0.0, fm.size * scale,
                                                fm.size * scale, tex))
        plate = np.full((4, 4), 60, np.uint8)
        zb = lay.body_marker_height
        for i in range(NUM_BODIES):
            x, y = scene.body_xy[i]
            yaw = scene.body_yaw[i]
            patches.append(PlanarPatch.on_plane(x, y, yaw, max(zb - 0.002, 0.0),
                                                *self.body_plate, plate))
            tex, scale = self._marker(lay.body_ids[i])
            size = lay.body_marker_size * scale
            patches.append(PlanarPatch.on_plane(x, y, yaw, zb, size, size, tex))
        tex, scale = self._marker(lay.goal_id)
        size = lay.goal_marker_size * scale
        patches.append(PlanarPatch.on_plane(scene.goal_xy[0], scene.goal_xy[1], 0.0,
                                            lay.goal_marker_height, size, size, tex))
        for k in scene.occluded:
            # a dark bar ("hand" or cable) above the marker covering a corner and half an edge
            if k < NUM_BODIES:
                x, y = scene.body_xy[k]
                yaw, z, side = scene.body_yaw[k], zb, lay.body_marker_size
            else:
                (x, y), yaw, z, side = scene.goal_xy, 0.0, lay.goal_marker_height, \
                    lay.goal_marker_size
            c, s = np.cos(yaw), np.sin(yaw)
            off = 0.3 * side
            patches.append(PlanarPatch.on_plane(
                x + off * (c - s), y + off * (s + c), yaw + 0.4, z + 0.05,
                0.8 * side, 0.5 * side, np.full((4, 4), 40, np.uint8)))
        return patches

    def render_scene(self, scene: SnakeScene, degradation: Degradation | None = None
                     ) -> np.ndarray:
        """Render a snake scene; returns a uint8 grey image, shape (H, W)."""
        return self.render_patches(self.scene_patches(scene), degradation)

    def render_board(self, texture: np.ndarray, board_size: tuple[float, float],
                     rotation: np.ndarray, origin: np.ndarray,
                     degradation: Degradation | None = None) -> np.ndarray:
        """Render a calibration board.

        Parameters
        ----------
        texture : numpy.ndarray, uint8
            Board image (row 0 at the board's ``+v`` edge).
        board_size : tuple of float
            Physical (width, height) of the texture, m.
        rotation : numpy.ndarray, shape (3, 3)
            Columns are the board's ``u``, ``v`` and normal axes in the world.
        origin : numpy.ndarray, shape (3,)
            Board centre in the world, m.
        degradation : Degradation, optional
            Applied after rendering.

        Returns
        -------
        numpy.ndarray, shape (H, W), uint8
        """
        patch = PlanarPatch(np.asarray(origin, float), rotation[:, 0], rotation[:, 1],
                            board_size[0], board_size[1], np.ascontiguousarray(texture))
        return self.render_patches([patch], degradation)
