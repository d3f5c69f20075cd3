"""The goal-tracking curriculum of C1: the 12-level table of the paper's LaTeX source,
commented out of its published text (levels 0-11; docs/references.md), and level 12.

Each level gives the range of the goal distance [m], of the goal direction
relative to the robot's heading [deg] and the accepting radius [m].

Level 12 is ours: goals at any bearing (-180..180 deg, straight behind included) at the
distances and radius of level 11. The paper's table stops at +-80 deg, but a robot
driven towards waypoints or back to a goal it overshot must also turn around.

:data:`OBSTACLE_CURRICULUM` is the obstacle-density curriculum of the maze's one-goal
training episodes (R2, C1+).
"""

from __future__ import annotations

from typing import NamedTuple


class Level(NamedTuple):
    """One curriculum level."""

    distance: tuple[float, float]
    angle_deg: tuple[float, float]
    radius: float


CURRICULUM: tuple[Level, ...] = (
    Level((1.2, 1.5), (-10, 10), 0.5),
    Level((1.2, 1.5), (-10, 10), 0.4),
    Level((1.2, 1.5), (-15, 15), 0.3),
    Level((1.2, 1.5), (-20, 20), 0.25),
    Level((1.2, 1.5), (-30, 30), 0.2),
    Level((1.0, 1.5), (-40, 40), 0.18),
    Level((1.0, 1.5), (-45, 45), 0.15),
    Level((1.0, 1.5), (-50, 50), 0.12),
    Level((0.9, 1.5), (-60, 60), 0.09),
    Level((0.9, 1.5), (-60, 70), 0.06),
    Level((0.9, 1.5), (-70, 70), 0.05),
    Level((0.8, 1.5), (-80, 80), 0.05),
    Level((0.8, 1.5), (-180, 180), 0.05),
)
#: Levels of the paper's table (0-11); level 12 is :data:`CURRICULUM`'s last.
PAPER_LEVELS = 12


class ObstacleLevel(NamedTuple):
    """One level of the obstacle curriculum of R2's and C1+'s one-goal episodes.

    ``gap`` is the maze's edge-to-edge clearance range [m] (:class:`snake.sim.world.MazeSpec`),
    ``pocket_share`` the probability of an escape pocket instead of the maze
    (``ContactMazeEnv(pocket_share=...)``).
    """

    gap: tuple[float, float]
    pocket_share: float


#: From the paper's training maze (clearances 120-180 mm) to the escape experiment's gaps
#: (85-150 mm) and escape-like pockets: denser fields, where C1 alone fails more often.
OBSTACLE_CURRICULUM: tuple[ObstacleLevel, ...] = (
    ObstacleLevel((0.120, 0.180), 0.0),
    ObstacleLevel((0.100, 0.165), 0.0),
    ObstacleLevel((0.085, 0.150), 0.0),
    ObstacleLevel((0.085, 0.150), 0.25),
    ObstacleLevel((0.085, 0.150), 0.5),
)
