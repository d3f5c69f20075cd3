"""Marker layout: which ArUco id sits on which rigid body, the goal and the floor.

Nothing here imports OpenCV, so the layout can be read and written anywhere.

Conventions
-----------
* Floor (world) frame: right-handed, ``z`` up, metres; the floor is the plane ``z = 0``.
* Every marker lies face up.  Its own ``x`` axis points from the marker's left edge to its
  right edge as printed (ArUco corner 0 -> corner 1), its ``y`` axis from the bottom edge to
  the top edge (corner 3 -> corner 0).  The *heading* of a marker is the angle of its ``x``
  axis in the floor frame, rad, counter-clockwise from floor ``+x``.
* Body markers are glued with their ``x`` axis pointing forward (towards the head), so the
  marker heading is the body heading.  ``body_offsets`` moves from the marker centre to the
  body reference point, in the body frame (forward, left), m.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from snake.hw.tracking import _jsonio

#: Number of rigid bodies of the robot (B1 head .. B5 tail).
NUM_BODIES = 5
#: Number of soft links (L1 .. L4).
NUM_LINKS = NUM_BODIES - 1


@dataclass(frozen=True)
class FloorMarker:
    """A marker fixed on the floor at a surveyed pose, used to find the camera pose.

    Parameters
    ----------
    marker_id : int
        ArUco id.
    x, y : float
        Marker centre in the floor frame, m.
    yaw : float
        Marker heading in the floor frame, rad.
    size : float
        Side length of the black square, m.
    """

    marker_id: int
    x: float
    y: float
    yaw: float = 0.0
    size: float = 0.10

    def corners(self) -> np.ndarray:
        """Corner positions in ArUco order (TL, TR, BR, BL), shape (4, 3), m (z = 0)."""
        return marker_corners_world(self.x, self.y, self.yaw, self.size, 0.0)


@dataclass(frozen=True)
class MarkerLayout:
    """Assignment of ArUco ids and sizes to the tracked objects.

    Parameters
    ----------
    dictionary : str
        Name of the predefined OpenCV dictionary (``cv2.aruco.<name>``).
    body_ids : tuple of int, length 5
        Ids on B1 (head) .. B5 (tail).
    goal_id : int
        Id on the goal.
    body_marker_size : float
        Black-square side of the body markers, m.
    goal_marker_size : float
        Black-square side of the goal marker, m.
    body_marker_height : float
        Height of the body-marker surface above the floor, m (parallax correction).
    goal_marker_height : float
        Height of the goal-marker surface above the floor, m.
    body_offsets : tuple of (float, float), length 5
        Body reference point relative to the marker centre in the body frame (forward, left), m.
    floor_markers : tuple of FloorMarker
        Surveyed floor markers that define the floor frame for the extrinsic calibration.
    """

    dictionary: str = "DICT_4X4_50"
    body_ids: tuple[int, ...] = (1, 2, 3, 4, 5)
    goal_id: int = 10
    body_marker_size: float = 0.05
    goal_marker_size: float = 0.08
    body_marker_height: float = 0.04
    goal_marker_height: float = 0.0
    body_offsets: tuple[tuple[float, float], ...] = ((0.0, 0.0),) * NUM_BODIES
    floor_markers: tuple[FloorMarker, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if len(self.body_ids) != NUM_BODIES:
            raise ValueError(f"need {NUM_BODIES} body ids, got {len(self.body_ids)}")
        if len(self.body_offsets) != NUM_BODIES:
            raise ValueError(f"need {NUM_BODIES} body offsets, got {len(self.body_offsets)}")
        ids = [*self.body_ids, self.goal_id, *(m.marker_id for m in self.floor_markers)]
        if len(set(ids)) != len(ids):
            raise ValueError(f"marker ids must be unique, got {ids}")

    @property
    def floor_ids(self) -> tuple[int, ...]:
        """Ids of the floor markers."""
        return tuple(m.marker_id for m in self.floor_markers)

    def to_json(self, path: str | Path) -> None:
        """Write the layout as JSON."""
        Path(path).write_text(json.dumps(asdict(self), indent=2))

    @classmethod
    def from_json(cls, path: str | Path) -> MarkerLayout:
        """Read a layout written by :meth:`to_json` (strictly checked; ValueError).

        Keys left out take their defaults; unknown keys are refused.
        """
        names = {f.name for f in fields(cls)}
        data = _jsonio.read_object(path, set(), names)
        out: dict = {}
        where = str(path)
        for key, value in data.items():
            w = f"{where}: {key}"
            if key == "dictionary":
                if not isinstance(value, str) or not value.startswith("DICT_"):
                    raise ValueError(f"{w}: expected an OpenCV dictionary name like DICT_4X4_50")
                out[key] = value
            elif key == "body_ids":
                if not isinstance(value, list):
                    raise ValueError(f"{w}: expected a list of {NUM_BODIES} ids")
                out[key] = tuple(_jsonio.integer(v, w, 0, 1023) for v in value)
            elif key == "goal_id":
                out[key] = _jsonio.integer(value, w, 0, 1023)
            elif key == "body_offsets":
                out[key] = tuple(map(tuple, _jsonio.array(value, (NUM_BODIES, 2), w).tolist()))
            elif key == "floor_markers":
                if not isinstance(value, list):
                    raise ValueError(f"{w}: expected a list of floor markers")
                out[key] = tuple(_floor_marker(m, f"{w}[{k}]") for k, m in enumerate(value))
            else:
                out[key] = _jsonio.number(value, w)
                if key.endswith("_size") and not out[key] > 0:
                    raise ValueError(f"{w}: must be positive")
        return cls(**out)


def _floor_marker(data: object, where: str) -> FloorMarker:
    """A :class:`FloorMarker` from its JSON object, checked."""
    d = _jsonio.check_keys(data, {"marker_id", "x", "y"}, {"yaw", "size"}, where)
    size = _jsonio.number(d.get("size", 0.10), f"{where}.size")
    if not size > 0:
        raise ValueError(f"{where}.size: must be positive")
    return FloorMarker(_jsonio.integer(d["marker_id"], f"{where}.marker_id", 0, 1023),
                       _jsonio.number(d["x"], f"{where}.x"), _jsonio.number(d["y"], f"{where}.y"),
                       _jsonio.number(d.get("yaw", 0.0), f"{where}.yaw"), size)


def default_floor_markers(
    half_x: float = 0.7, half_y: float = 0.5, size: float = 0.10, first_id: int = 20
) -> tuple[FloorMarker, ...]:
    """Four floor markers at the corners of a ``2 half_x`` by ``2 half_y`` rectangle.

    Parameters
    ----------
    half_x, half_y : float
        Half extent of the rectangle of marker centres, m.
    size : float
        Marker side, m.
    first_id : int
        Id of the first marker; the others follow counter-clockwise.

    Returns
    -------
    tuple of FloorMarker
        Markers at (+x, +y), (-x, +y), (-x, -y), (+x, -y).
    """
    signs = ((1, 1), (-1, 1), (-1, -1), (1, -1))
    return tuple(
        FloorMarker(first_id + k, sx * half_x, sy * half_y, 0.0, size)
        for k, (sx, sy) in enumerate(signs)
    )


def marker_corners_world(x: float, y: float, yaw: float, size: float, z: float) -> np.ndarray:
    """World corners of a face-up marker in ArUco order (TL, TR, BR, BL).

    Parameters
    ----------
    x, y : float
        Marker centre, m.
    yaw : float
        Marker heading, rad.
    size : float
        Side of the black square, m.
    z : float
        Height of the marker surface, m.

    Returns
    -------
    numpy.ndarray, shape (4, 3)
        Corner positions, m.
    """
    h = 0.5 * size
    local = np.array([[-h, h], [h, h], [h, -h], [-h, -h]])
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    xy = local @ rot.T + np.array([x, y])
    return np.column_stack([xy, np.full(4, z)])
