"""Open-loop serpentine gait: constant tonic input, no feedback, no obstacles.

Prints the distance travelled, the mean speed [m/s] and the heading change [rad].

    python examples/open_loop_gait.py [--seconds 10] [--alpha 0.0]
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

log = logging.getLogger(__name__)


def main(argv: list[str] | None = None) -> dict:
    """Run the gait; return ``{"distance": m, "speed": m/s, "turn": rad}``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--alpha", type=float, default=0.0, help="tonic bias action in [-1, 1]")
    args = parser.parse_args(argv)
    import gymnasium

    import snake.envs  # noqa: F401

    env = gymnasium.make("snake/GoalTracking-v0", action_space="dict", randomization=None)
    env.reset(seed=0)
    u = env.unwrapped
    start, heading0 = u.com_pos.copy(), u.heading
    action = {"tonic": np.full(4, args.alpha, np.float32), "option": 2}
    for _ in range(round(args.seconds / u.config.sim.control_dt)):
        env.step(action)
    d = float(np.hypot(*(u.com_pos - start)))
    turn = float(np.angle(np.exp(1j * (u.heading - heading0))))
    env.close()
    result = {"distance": d, "speed": d / args.seconds, "turn": turn}
    print(f"distance {d:.3f} m, speed {result['speed']:.4f} m/s, heading change {turn:+.2f} rad")
    return result


if __name__ == "__main__":
    main()
