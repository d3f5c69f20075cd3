"""Obstacle worlds: cylinder pegs, the random training maze, the escape pocket and waypoints.

Obstacles are the paper's tin cans: fixed cylinders of 100 mm diameter and
80 mm height. Obstacle spacings given by the paper (maze 120..180 mm, escape
85..150 mm) are read as edge-to-edge clearances between neighbouring cans:
centre spacings of 120 mm between 100 mm cans would leave 20 mm gaps, too narrow
for the 50 mm wide robot that the paper shows passing between them.
All positions are planar (x, y) in m, angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake.sim.sensors import TactileParams

OBSTACLE_DIAMETER = 0.100
OBSTACLE_HEIGHT = 0.080
#: The escape pocket's own cans, first in :func:`escape_layout`'s list (the outer row of
#: its closed right side follows).
ESCAPE_POCKET_CANS = 8


@dataclass
class MazeSpec:
    """The 6 x 5 random maze of the training task (paper Sec. "Simulated Training").

    Attributes
    ----------
    cols, rows : int
        Obstacles along / across the start-goal axis (5 x 6). The paper's "6 x 5"
        does not say which way round; with 6 columns along the 1.5 m axis the grid
        spans ~1.25 m and its first column stands 0.06-0.15 m in front of the head
        at the start, so most trials would begin with a head-on collision before the
        robot moves (docs/history/measurements-in-docstrings.md). With 5 along the first
        column is ~0.25 m ahead and the grid is 6 cans (~1.2 m) wide across the axis.
    gap : tuple of float
        Range of the edge-to-edge clearance between neighbours [m].
    noise_clip : float
        Clip of the N(0, 1) noise added to every coordinate [m] (|w| < 0.01).
    goal_distance : float
        Start-to-goal distance [m] (1.5).
    heading_deviation : tuple of float
        Range of the initial heading deviation from the goal direction [rad].
    goal_clearance : float
        Minimum clearance of any can from the goal [m].
    """

    cols: int = 5
    rows: int = 6
    gap: tuple[float, float] = (0.120, 0.180)
    noise_clip: float = 0.01
    goal_distance: float = 1.5
    heading_deviation: tuple[float, float] = (0.0, np.deg2rad(60.0))
    goal_clearance: float = 0.08


def clipped_noise(rng: np.random.Generator, shape, clip: float) -> np.ndarray:
    """Standard normal samples w ~ N(0, 1) clipped to (-clip, clip), as the paper's maze noise."""
    return np.clip(rng.standard_normal(shape), -clip, clip)


def maze_layout(
    rng: np.random.Generator, start: np.ndarray, goal: np.ndarray, spec: MazeSpec | None = None
) -> np.ndarray:
    """Cylinder centres of a random maze between ``start`` and ``goal``.

    The grid is aligned with the start-goal axis and centred on its midpoint;
    the spacings between neighbouring columns and rows are drawn independently
    (clearance U(gap) plus the diameter), then every coordinate gets clipped
    noise. Cans closer than ``goal_clearance`` to the goal are removed.

    Parameters
    ----------
    rng : numpy.random.Generator
    start, goal : ndarray, shape (2,)
        Head start and goal positions [m].
    spec : MazeSpec, optional

    Returns
    -------
    ndarray, shape (M, 2), M <= cols * rows
    """
    spec = spec or MazeSpec()
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    axis = goal - start
    length = np.linalg.norm(axis)
    ex = axis / length
    ey = np.array([-ex[1], ex[0]])
    dx = OBSTACLE_DIAMETER + rng.uniform(*spec.gap, size=spec.cols - 1)
    dy = OBSTACLE_DIAMETER + rng.uniform(*spec.gap, size=spec.rows - 1)
    xs = np.concatenate([[0.0], np.cumsum(dx)])
    ys = np.concatenate([[0.0], np.cumsum(dy)])
    xs += 0.5 * length - 0.5 * xs[-1]
    ys -= 0.5 * ys[-1]
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    local = np.stack([gx.ravel(), gy.ravel()], axis=1)
    local += clipped_noise(rng, local.shape, spec.noise_clip)
    centers = start + local[:, :1] * ex + local[:, 1:] * ey
    keep = np.linalg.norm(centers - goal, axis=1) > OBSTACLE_DIAMETER / 2 + spec.goal_clearance
    return centers[keep]


@dataclass
class EscapeSpec:
    """The goal-oriented escaping task (paper Sec. "Escaping experiment").

    A pocket of cans around the robot, which starts bent to its left. Four rigid bodies
    touch cans from alternating sides (B2 right, B3 left, B4 right, B5 left), their
    sensors pressed. A wall runs along the right side and on ahead of the head, another
    can closes the pocket behind the tail; the pocket's exit is ahead on the left, the
    goal lies ``goal_from_exit`` from the exit on the right of the pocket, so the robot
    leaves to the left and turns back around the front wall.

    The right side is closed, as the paper's pocket whose only exit is on the left: an outer
    row of cans runs behind the right-hand ones (behind the tail, beside B4 and B2, beside
    the head and along the front wall), ``wall_gap`` behind them edge to edge, with edge
    gaps of at most ``wall_gap`` along it, narrower than any part of the robot; its ends
    meet the can behind the tail and the front wall's last can.

    Attributes
    ----------
    gap : tuple of float
        Edge-to-edge clearance between neighbouring cans of the front wall [m] (85..150 mm),
        before the right side is closed.
    touch_force : tuple of float
        Range of the reading [N] of each touching sensor at placement: the can stands where
        the sensor's two hemisphere fields push it with a force drawn from this range, so
        the robot starts pressed lightly (well under 1 N) but touching (over the contact
        gate's 0.03 N).
    touch_slide : float
        Clip of the N(0, 1) shift [m] of a touching can along its body (its distance from
        the body then follows from ``touch_force``).
    pass_clearance : float
        Clearance between the body and every can it must pass [m]: at least the tactile
        field's radius (6 mm), so a sensor can release when the body moves on.
    wall_gap : float
        Largest edge gap between neighbouring cans of the closed right side's outer row, and
        its distance behind the right-hand cans [m]: below the soft links' 40 mm width, so
        neither a body nor a link fits through the row.
    bend : float
        Initial bending angle of every link (to the left, i.e. < 0) [rad].
    goal_from_exit : float
        Distance from the pocket's exit to the goal [m] (540 mm).
    settle_s : float
        Time the bent robot settles with its valves vented, in free space, before the
        pocket is built around the settled pose [s].
    """

    gap: tuple[float, float] = (0.085, 0.150)
    touch_force: tuple[float, float] = (0.2, 0.8)
    touch_slide: float = 0.0015
    pass_clearance: float = 0.010
    wall_gap: float = 0.030
    bend: float = -0.35
    goal_from_exit: float = 0.540
    settle_s: float = 0.5


def _row(path: np.ndarray, max_gap: float) -> np.ndarray:
    """Can centres spaced evenly along ``path`` (K, 2), both ends included.

    As few as leave edge gaps (along the path) of at most ``max_gap`` between neighbours.
    """
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = int(np.ceil(s[-1] / (OBSTACLE_DIAMETER + max_gap)))
    at = np.linspace(0.0, s[-1], n + 1)
    return np.stack([np.interp(at, s, path[:, 0]), np.interp(at, s, path[:, 1])], axis=1)


def touch_distance(force: float, along: float, field_radius: float, field_spacing: float,
                   field_stiffness: float) -> float:
    """Distance [m] from a body's side to a can's centre at which its sensor reads ``force``.

    The sensor's two hemisphere fields (radius ``field_radius``, ``field_spacing`` apart,
    ``field_stiffness`` each, as :class:`snake.sim.sensors.TactileParams`) sit on the side
    surface; the can's centre is ``along`` [m] ahead of the sensor's middle. Each field
    pushes with ``stiffness * (radius - distance to the can's surface)`` where positive.

    Raises
    ------
    ValueError
        ``force`` is not in (0, the force of a can touching the side surface).
    """
    r = OBSTACLE_DIAMETER / 2
    xs = np.array([along - field_spacing / 2, along + field_spacing / 2])

    def reading(d: float) -> float:
        gap = np.hypot(d, xs) - r
        return float(field_stiffness * np.clip(field_radius - gap, 0.0, None).sum())

    lo, hi = r, r + field_radius  # touching the side surface, and just out of both fields
    if not 0.0 < force < reading(lo):
        raise ValueError(f"touch force must be in (0, {reading(lo):.3g}) N, got {force}")
    for _ in range(60):  # bisection: the reading falls monotonically with the distance
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if reading(mid) > force else (lo, mid)
    return 0.5 * (lo + hi)


def escape_layout(
    rng: np.random.Generator,
    body_xy: np.ndarray,
    body_fwd: np.ndarray,
    body_width: float,
    spec: EscapeSpec | None = None,
    tactile=None,
):
    """Cans around a bent robot pose, with the only exit ahead on the robot's left.

    Parameters
    ----------
    rng : numpy.random.Generator
    body_xy : ndarray, shape (5, 2)
        COM positions of B1..B5 in the initial (bent) pose [m].
    body_fwd : ndarray, shape (5, 2)
        Heading axes of B1..B5.
    body_width : float
        Width of the rigid bodies [m].
    spec : EscapeSpec, optional
    tactile : snake.sim.sensors.TactileParams, optional
        The sensors' fields, which set where a touching can stands (default the nominal).

    Returns
    -------
    centers : ndarray, shape (M, 2)
        Can centres [m]: the four touching cans (B2, B3, B4, B5), the front wall (beside
        the head and two ahead), the can behind the tail, then the outer row of the right.
    exit_point : ndarray, shape (2,)
        Middle of the pocket's exit [m].
    goal : ndarray, shape (2,)
        Goal position [m].
    """
    spec = spec or EscapeSpec()
    tactile = tactile or TactileParams()
    r = OBSTACLE_DIAMETER / 2
    passing = body_width / 2 + spec.pass_clearance + r
    left = np.stack([-body_fwd[:, 1], body_fwd[:, 0]], axis=1)
    # the four touching cans, alternating sides (B2, B4 right; B3, B5 left), each where its
    # sensor (at the body's middle) reads a force drawn from touch_force
    centers = []
    for body, side in ((1, -1.0), (2, 1.0), (3, -1.0), (4, 1.0)):
        along = float(clipped_noise(rng, (), spec.touch_slide))
        d = touch_distance(rng.uniform(*spec.touch_force), along, tactile.radius,
                           tactile.spacing, tactile.stiffness)
        centers.append(body_xy[body] + along * body_fwd[body]
                       + side * (body_width / 2 + d) * left[body])
    touch = float(np.mean([np.dot(side * (c - body_xy[b]), left[b])
                           for b, side, c in zip((1, 2, 3, 4), (-1, 1, -1, 1), centers,
                                                 strict=True)]))
    # right wall ahead: beside the head, then on along its heading, spaced by the gap
    p = body_xy[0] - passing * left[0]
    centers.append(p.copy())
    for _ in range(2):
        p = p + (2 * r + rng.uniform(*spec.gap)) * body_fwd[0]
        centers.append(p.copy())
    # back wall behind the tail
    centers.append(body_xy[4] - (0.03 + spec.pass_clearance + r) * body_fwd[4])
    centers = np.asarray(centers)
    # placement noise of the passing cans, well inside their clearance
    centers[4:] += clipped_noise(rng, centers[4:].shape, 0.0015)
    # close the right side: an outer row of cans wall_gap behind the right-hand ones (edge
    # gaps of at most wall_gap along it), from behind the tail to the front wall's end, so
    # no opening of the inner side leads out
    out = 2 * r + spec.wall_gap
    path = np.concatenate([[centers[7] - out * left[4]],
                           body_xy[::-1] - (touch + out) * left[::-1],
                           centers[5:7] - (touch + out - passing) * left[0]])
    centers = np.concatenate([centers, _row(path, spec.wall_gap)])
    # the exit: the free side ahead of the head on its left
    exit_point = body_xy[0] + passing * left[0] + r * body_fwd[0]
    # the goal is on the head's right, opposite to the exit, goal_from_exit from it
    goal = exit_point - spec.goal_from_exit * left[0]
    return centers, exit_point, goal


def waypoints(shape: str, center=(0.0, 0.0), size: float = 1.0, heading: float = 0.0) -> np.ndarray:
    """Closed waypoint sequences of the evaluation tasks.

    Parameters
    ----------
    shape : {"square", "triangle"}
    center : array_like, shape (2,)
        Centre of the figure [m].
    size : float
        Side length [m].
    heading : float
        Rotation of the figure [rad].

    Returns
    -------
    ndarray, shape (n, 2)
        Waypoints in visiting order (the figure's corners, back to the first).
    """
    if shape == "square":
        h = size / 2
        pts = np.array([[h, -h], [h, h], [-h, h], [-h, -h], [h, -h]])
    elif shape == "triangle":
        rad = size / np.sqrt(3.0)
        ang = np.deg2rad([-30.0, 90.0, 210.0, -30.0])
        pts = rad * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    else:
        raise ValueError(f"unknown waypoint shape {shape!r}; use 'square' or 'triangle'")
    c, s = np.cos(heading), np.sin(heading)
    rot = np.array([[c, -s], [s, c]])
    return pts @ rot.T + np.asarray(center, float)


class ObstacleField:
    """Static cylinders in one PyBullet client plus fast neighbour queries.

    Every can is a static maximal-coordinate (rigid) body: a fixed-base multibody
    per can costs the solver about 0.25 us per can and physics step even far from
    the robot (measured with 30 cans: +7 us per step, 60 % of the bare chain's
    step); static rigid bodies cost nothing until their AABB meets the robot's.

    Parameters
    ----------
    client : BulletClient
    centers : ndarray, shape (M, 2)
        Cylinder centres [m].
    friction : float
        PyBullet lateral friction of the cans (the robot's scales set the pair's value).
    """

    def __init__(self, client, centers: np.ndarray, friction: float = 1.0):
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        self.radius = OBSTACLE_DIAMETER / 2
        self.ids: list[int] = []
        if len(self.centers) == 0:
            return
        col = client.createCollisionShape(
            client.GEOM_CYLINDER, radius=self.radius, height=OBSTACLE_HEIGHT
        )
        vis = client.createVisualShape(
            client.GEOM_CYLINDER,
            radius=self.radius,
            length=OBSTACLE_HEIGHT,
            rgbaColor=[0.6, 0.6, 0.55, 1],
        )
        for c in self.centers:
            bid = client.createMultiBody(
                0.0,
                col,
                vis,
                [float(c[0]), float(c[1]), OBSTACLE_HEIGHT / 2],
                useMaximalCoordinates=True,
            )
            client.changeDynamics(bid, -1, lateralFriction=friction)
            self.ids.append(bid)

    def near(self, points: np.ndarray, reach: float) -> np.ndarray:
        """Centres of cylinders whose axis is within ``reach`` [m] of any of ``points`` (P, 2)."""
        if len(self.centers) == 0:
            return self.centers
        d = self.centers[:, None, :] - points[None, :, :]
        close = (np.einsum("mpk,mpk->mp", d, d) < reach * reach).any(axis=1)
        return self.centers[close]
