"""Off-screen images of a snake world and GIF / MP4 export.

Images come from PyBullet's software renderer (``ER_TINY_RENDERER``), which
works in DIRECT mode without a display. GIFs are written with Pillow (a
dependency of matplotlib), MP4 with ``imageio[ffmpeg]`` (a dependency of snake;
its wheel ships the ffmpeg binary).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def render_top_down(
    sim, goal: np.ndarray, width: int = 320, height: int = 240, view_size: float = 1.2
) -> np.ndarray:
    """A top-down RGB image centred between the robot's COM and the goal.

    Parameters
    ----------
    sim : snake.sim.SnakeSimulator
    goal : ndarray, shape (2,)
        Goal position [m].
    width, height : int
        Image size [px].
    view_size : float
        Minimum width of the ground area shown [m].

    Returns
    -------
    ndarray, shape (height, width, 3), uint8
    """
    pb = sim.client
    com, _ = sim.robot.com()
    center = 0.5 * (com + np.asarray(goal, float))
    span = max(view_size, 1.3 * float(np.hypot(*(com - goal))) + 0.4)
    fov = 60.0
    dist = 0.5 * span / np.tan(np.deg2rad(fov / 2))
    view = pb.computeViewMatrix(
        cameraEyePosition=[center[0], center[1], dist],
        cameraTargetPosition=[center[0], center[1], 0.0],
        cameraUpVector=[0, 1, 0],
    )
    proj = pb.computeProjectionMatrixFOV(
        fov=fov, aspect=width / height, nearVal=0.05, farVal=dist + 1.0
    )
    _, _, rgba, _, _ = pb.getCameraImage(
        width,
        height,
        viewMatrix=view,
        projectionMatrix=proj,
        renderer=pb.ER_TINY_RENDERER,
        shadow=0,
    )
    img = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
    return np.ascontiguousarray(img[:, :, :3])


def label_frame(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """``frame`` with ``lines`` of text in its top-left corner, on a dark band.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3), uint8
    lines : sequence of str
        Text lines (ASCII), e.g. time, method, outcome.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        A labelled copy; the text scales with the frame height.
    """
    import cv2

    img = np.ascontiguousarray(frame, dtype=np.uint8).copy()
    scale = max(0.35, img.shape[0] / 800.0)
    thick = max(1, round(scale * 1.6))
    step = round(24 * scale) + 4
    band = step * len(lines) + 6
    img[:band] = (0.45 * img[:band]).astype(np.uint8)  # darken behind the text
    for i, text in enumerate(lines):
        cv2.putText(img, text, (6, step * (i + 1)), cv2.FONT_HERSHEY_SIMPLEX, scale,
                    (255, 255, 255), thick, cv2.LINE_AA)
    return img


def save_animation(frames: Sequence[np.ndarray], path: str | Path, fps: float = 25.0) -> Path:
    """Write RGB frames (each (H, W, 3) uint8) as a GIF (Pillow) or MP4 (imageio).

    Parameters
    ----------
    frames : sequence of ndarray
    path : str or Path
        ``.gif`` or ``.mp4``.
    fps : float
        Frames per second.

    Returns
    -------
    Path
    """
    path = Path(path)
    if not frames:
        raise ValueError("no frames to save")
    suffix = path.suffix.lower()
    if suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
        images[0].save(
            path, save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0
        )
    elif suffix == ".mp4":
        try:
            import imageio.v2 as imageio
        except ImportError as exc:  # optional dependency
            raise RuntimeError("MP4 export needs `pip install imageio[ffmpeg]`; use .gif") from exc
        imageio.mimwrite(path, [np.asarray(f, dtype=np.uint8) for f in frames], fps=fps)
    else:
        raise ValueError(f"unsupported animation format {suffix!r}; use .gif or .mp4")
    return path
