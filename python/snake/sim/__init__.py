"""PyBullet model of the 4-link pneumatic soft snake robot and its obstacle worlds.

Importing this package does not import PyBullet; :func:`snake.sim.simulator.connect`
does, when a simulator is created. Constants and their reasoning: ``docs/sim.md``.
"""

from snake.sim.friction import FrictionParams, WheelFriction
from snake.sim.pneumatics import PneumaticLinks, PneumaticParams
from snake.sim.randomization import DomainRandomization, PhysicsParams
from snake.sim.robot import N_BODIES, N_LINKS, RobotParams, RobotState, SnakeRobot
from snake.sim.sensors import SENSORS_PER_SIDE, TactileArray, TactileParams
from snake.sim.simulator import SimConfig, SnakeSimulator
from snake.sim.world import (
    OBSTACLE_DIAMETER,
    OBSTACLE_HEIGHT,
    EscapeSpec,
    MazeSpec,
    ObstacleField,
    escape_layout,
    maze_layout,
    waypoints,
)

__all__ = [
    "N_BODIES",
    "N_LINKS",
    "OBSTACLE_DIAMETER",
    "OBSTACLE_HEIGHT",
    "SENSORS_PER_SIDE",
    "DomainRandomization",
    "EscapeSpec",
    "FrictionParams",
    "MazeSpec",
    "ObstacleField",
    "PhysicsParams",
    "PneumaticLinks",
    "PneumaticParams",
    "RobotParams",
    "RobotState",
    "SimConfig",
    "SnakeRobot",
    "SnakeSimulator",
    "TactileArray",
    "TactileParams",
    "WheelFriction",
    "escape_layout",
    "maze_layout",
    "waypoints",
]
