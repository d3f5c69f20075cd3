"""An AF-local episode in the contact maze (or another task), exported as a GIF.

The agent's tonic input steers towards the goal (:class:`snake.envs.tonic.HeadingTonicPolicy`
on the heading error); the CPG's feedback comes from the local reflex of the 12 sensors.

    python examples/maze_episode_gif.py [--steps 500] [--task maze] [--out maze.gif]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> dict:
    """Run the episode; return ``{"path": Path, "frames": int, "max_contact": float, ...}``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="control steps (20 ms)")
    parser.add_argument("--task", default="maze", choices=["maze", "escape", "square", "triangle"])
    parser.add_argument("--every", type=int, default=10, help="record every n-th step")
    parser.add_argument("--size", type=int, nargs=2, default=(240, 180), help="frame px")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("maze_episode.gif"))
    args = parser.parse_args(argv)
    import gymnasium

    import snake.envs  # noqa: F401
    from snake.envs.rendering import save_animation
    from snake.envs.tonic import HeadingTonicPolicy

    env = gymnasium.make(
        "snake/ContactMaze-v0",
        action_space="dict",
        feedback_owner="local",
        task=args.task,
        render_mode="rgb_array",
        render_size=tuple(args.size),
    )
    obs, info = env.reset(seed=args.seed)
    steer = HeadingTonicPolicy()
    frames, max_contact, n_success = [env.render()], 0.0, 0
    for k in range(args.steps):
        tonic, option, term = steer(obs)
        action = {
            "tonic": tonic.astype(np.float32),
            "option": option,
            "termination": np.array([term], np.float32),
        }
        obs, _, terminated, truncated, info = env.step(action)
        max_contact = max(max_contact, float(np.abs(info["contact"]).max()))
        n_success = info["n_success"]
        if (k + 1) % args.every == 0:
            frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    fps = 1.0 / (0.02 * args.every)
    path = save_animation(frames, args.out, fps=fps)
    print(f"{len(frames)} frames -> {path}; max |N| {max_contact:.2f}, successes {n_success}")
    return {"path": path, "frames": len(frames), "max_contact": max_contact, "n_success": n_success}


if __name__ == "__main__":
    main()
