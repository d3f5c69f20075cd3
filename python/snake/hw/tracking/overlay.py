"""What the tracker sees, drawn on the camera frame (``snake track``).

Detected markers (outline, id, a dot on corner 0), the filtered body chain B1..B5 (magenta)
with heading arrows (orange, red while a body is held unseen), the goal (yellow, red while
held) joined to the head, and C1's observation with the state flags.
"""

from __future__ import annotations

import itertools

import cv2
import numpy as np

from snake.hw.tracking.tracker import Tracker, TrackingResult

#: Names and units of C1's observation, in order (``c1_observation``).
C1_LABELS = ("rho_g m", "v_g m/s", "theta_g rad", "dtheta_g rad/s",
             "kappa1 1/m", "kappa2 1/m", "kappa3 1/m", "kappa4 1/m")

_GREEN = (60, 200, 60)
_RED = (40, 40, 230)
_ORANGE = (0, 160, 255)
_CYAN = (230, 200, 0)
_YELLOW = (0, 230, 230)
_MAGENTA = (230, 60, 230)


def _pt(p: np.ndarray) -> tuple[int, int]:
    return round(float(p[0])), round(float(p[1]))


def draw_overlay(frame: np.ndarray, result: TrackingResult, tracker: Tracker,
                 observation: np.ndarray | None = None) -> np.ndarray:
    """BGR copy of ``frame`` with the tracking result drawn on it.

    Parameters
    ----------
    frame : numpy.ndarray, shape (H, W) or (H, W, 3), uint8
        The frame that was processed.
    result : TrackingResult
        Output of ``tracker.process(frame, t)``.
    tracker : Tracker
        Supplies the camera pose and the layout (marker heights).
    observation : numpy.ndarray, shape (8,), optional
        C1's observation to print (computed from ``result.state`` if omitted).

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
    """
    img = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR) if frame.ndim == 2 else frame.copy()
    lay, proj, st = tracker.layout, tracker.projector, result.state
    det = result.detections
    robot_ids = {*lay.body_ids, lay.goal_id}
    floor_ids = set(lay.floor_ids)
    for mid, c in zip(det.ids, det.corners, strict=True):
        colour = _GREEN if mid in robot_ids else _CYAN if mid in floor_ids else _RED
        cv2.polylines(img, [np.round(c * 16).astype(np.int32)], True, colour, 1, cv2.LINE_AA,
                      shift=4)
        cv2.circle(img, _pt(c[0]), 2, colour, -1, cv2.LINE_AA)
        cv2.putText(img, str(int(mid)), _pt(c.mean(axis=0) + np.array([6.0, -6.0])),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1, cv2.LINE_AA)
    h = lay.body_marker_height
    seen = np.isfinite(st.body_xy[:, 0])
    if seen.any():
        px = np.full((len(seen), 2), np.nan)
        px[seen] = proj.plane_to_image(st.body_xy[seen], h)
        good = [k for k in range(len(seen)) if seen[k]]
        for a, b in itertools.pairwise(good):
            cv2.line(img, _pt(px[a]), _pt(px[b]), _MAGENTA, 1, cv2.LINE_AA)
        for k in good:
            # heading: a 7 cm arrow along the body's forward axis, projected
            tip = st.body_xy[k] + 0.07 * np.array([np.cos(st.body_heading[k]),
                                                   np.sin(st.body_heading[k])])
            tip_px = proj.plane_to_image(tip[None], h)[0]
            colour = _ORANGE if st.body_visible[k] else _RED
            cv2.arrowedLine(img, _pt(px[k]), _pt(tip_px), colour, 2, cv2.LINE_AA,
                            tipLength=0.3)
            cv2.putText(img, f"B{k + 1}", _pt(px[k] + np.array([-16.0, 14.0])),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1, cv2.LINE_AA)
    if np.isfinite(st.goal_xy).all():
        g = proj.plane_to_image(st.goal_xy[None], lay.goal_marker_height)[0]
        colour = _YELLOW if st.goal_visible else _RED
        cv2.circle(img, _pt(g), 12, colour, 2, cv2.LINE_AA)
        cv2.putText(img, "goal", _pt(g + np.array([14.0, 4.0])), cv2.FONT_HERSHEY_SIMPLEX,
                    0.4, colour, 1, cv2.LINE_AA)
        if seen[0]:
            cv2.line(img, _pt(px[0]), _pt(g), colour, 1, cv2.LINE_AA)
    obs = tracker.c1_observation(st) if observation is None else observation
    lines = [f"t {st.time:.3f} s  {'VALID' if st.valid else 'INVALID'}  markers {len(det)}",
             "C1 observation:"]
    lines += [f"  {name} {v:+.3f}" for name, v in zip(C1_LABELS, obs, strict=True)]
    if st.flags:
        lines.append(", ".join(st.flags)[:60])
    # text panel on a darkened box (bottom left), so it stays readable on any floor
    font, scale, step = cv2.FONT_HERSHEY_SIMPLEX, 0.38, 14
    width = max(cv2.getTextSize(line, font, scale, 1)[0][0] for line in lines) + 12
    top = img.shape[0] - step * len(lines) - 10
    box = img[top:, :width]
    box[:] = (0.35 * box).astype(np.uint8)
    for k, line in enumerate(lines):
        colour = (_GREEN if st.valid else _RED) if k == 0 else (235, 235, 235)
        cv2.putText(img, line, (6, top + 14 + k * step), font, scale, colour, 1, cv2.LINE_AA)
    return img
