"""Simulation speed: bare PyBullet chain versus the full closed loop, in one run.

Baselines: the robot's planar PyBullet multibody (same bodies and joints, no
obstacles), stepping physics only at the simulator's physics rate, once at rest
and once driven by a travelling torque wave (the fair baseline: a resting chain
costs the solver about half as much as a moving one). The ratio is taken against
the moving chain; the at-rest ratio is printed too.
Closed loops: ``snake/GoalTracking-v0`` and ``snake/ContactMaze-v0`` with
AF-local feedback (physics, chambers, wheel friction, 12 tactile sensors among
the maze's cans, CPG, reward, task), each one continuing episode.

The parts are measured in ``--rounds`` interleaved rounds of ``--seconds``
simulated time each and the best round of each part is reported, so that a
burst of load from other processes on a shared machine hits all parts alike and
drops out. Rates use this process's CPU time (``time.process_time``; PyBullet
DIRECT runs in-process), the real-time factors also wall-clock time.
Target (issue 4): closed loop >= 0.4 x bare physics steps/s, >= 25x real time.
The maze loop runs twice, with the robot's compliant contact and with PyBullet's rigid
contact (the model before it); target: compliant >= 0.9 x rigid.

    python tools/bench_sim.py [--seconds 4] [--rounds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


class BarePhysics:
    """The bare chain: ``stepSimulation`` only."""

    name = "bare physics"

    def __init__(self):
        from snake.sim import PhysicsParams, SimConfig, SnakeSimulator

        self.cfg = SimConfig()
        self.sim = SnakeSimulator(self.cfg)
        self.sim.reset(PhysicsParams(), np.zeros((0, 2)), (0, 0), 0.0)
        self.step = self.sim.client.stepSimulation

    def run(self, sim_seconds: float) -> int:
        """Simulate ``sim_seconds``; return the number of physics steps."""
        n = round(sim_seconds / self.cfg.physics_dt)
        for _ in range(n):
            self.step()
        return n

    def close(self):
        self.sim.close()


class BareMovingPhysics(BarePhysics):
    """The bare chain in motion: a travelling torque wave on the link joints, physics only.

    A chain at rest is nearly free for the solver (nothing moves, bodies sleep), which
    flatters the baseline by about 2x; this one does the same physics work as a gait.
    The torques are set once per control step (one call per ``physics_substeps``).
    """

    name = "bare physics, moving"

    def __init__(self):
        super().__init__()
        robot = self.sim.robot
        self.set_torques = robot.set_all_torques
        self.n_all = len(robot.all_joints)
        self.link_joints = len(robot.joint_ids)
        self.t = 0.0

    def run(self, sim_seconds: float) -> int:
        n = round(sim_seconds / self.cfg.physics_dt)
        substeps = self.cfg.physics_substeps
        tau = np.zeros(self.n_all)
        phase = 0.5 * np.arange(self.link_joints)
        for k in range(n):
            if k % substeps == 0:
                tau[-self.link_joints :] = 0.02 * np.sin(2 * np.pi * self.t / 3.6 - phase)
                self.set_torques(forces=tau)
            self.step()
            self.t += self.cfg.physics_dt
        return n


class ClosedLoop:
    """One environment stepped with a constant action (straight tonic input, K_f = 1)."""

    def __init__(self, env_id: str, label: str = "", **kwargs):
        import gymnasium

        import snake.envs  # noqa: F401

        self.name = env_id.split("/")[1] + label
        self.env = gymnasium.make(env_id, action_space="dict", **kwargs)
        self.unwrapped = self.env.unwrapped
        self.rounds = 0
        self.action = {"tonic": np.zeros(4, np.float32), "option": 2}
        if "termination" in self.env.action_space.spaces:
            self.action["termination"] = np.zeros(1, np.float32)
        self.substeps = self.unwrapped.config.sim.physics_substeps

    def prepare(self) -> None:
        """A fresh episode per round, seeded by the round: every part meets the same starts."""
        self.env.reset(seed=self.rounds)
        self.rounds += 1

    def run(self, sim_seconds: float) -> int:
        n = round(sim_seconds / self.unwrapped.config.sim.control_dt)
        for _ in range(n):
            *_, terminated, truncated, _ = self.unwrapped.step(self.action)
            if terminated or truncated:
                self.env.reset()
        return n * self.substeps

    def close(self):
        self.env.close()


def measure(parts, sim_seconds: float, rounds: int) -> dict[str, tuple[float, float]]:
    """Best (physics steps per CPU second, real-time factor by wall clock) of each part."""
    best = {p.name: (0.0, 0.0) for p in parts}
    for _ in range(rounds):
        for p in parts:
            if hasattr(p, "prepare"):
                p.prepare()  # untimed
            c0, w0 = time.process_time(), time.perf_counter()
            n = p.run(sim_seconds)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            rate, rt = best[p.name]
            best[p.name] = (max(rate, n / cpu), max(rt, sim_seconds / wall))
    return best


def main(argv: list[str] | None = None) -> dict[str, tuple[float, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated time per round")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    args = parser.parse_args(argv)
    from snake.sim import PhysicsParams
    from snake.sim.robot import RobotParams

    rest = BarePhysics()
    bare = BareMovingPhysics()
    parts = [
        rest,
        bare,
        ClosedLoop("snake/GoalTracking-v0"),
        ClosedLoop("snake/ContactMaze-v0", " AF-local", feedback_owner="local"),
        ClosedLoop("snake/ContactMaze-v0", " AF-local rigid", feedback_owner="local",
                   physics=PhysicsParams(robot=RobotParams(contact_stiffness=None,
                                                           contact_damping=None))),
    ]
    try:
        best = measure(parts, args.seconds, args.rounds)
    finally:
        for p in parts:
            p.close()
    dt = bare.cfg.physics_dt
    bare_rate = best[bare.name][0]
    print(f"physics dt {dt * 1e3:.2f} ms, best of {args.rounds} rounds x {args.seconds:g} s")
    for name, (rate, rt_wall) in best.items():
        line = (
            f"{name:24s}: {rate:8.0f} physics steps/s = {rate * dt:6.1f}x real time per CPU s"
            f" (wall {rt_wall:6.1f}x)"
        )
        if name not in (bare.name, rest.name):
            line += f"  ratio {rate / bare_rate:.3f} (vs at rest {rate / best[rest.name][0]:.3f})"
        print(line)
    print("target: ratio >= 0.4 (vs the moving bare chain) and >= 25x real time")
    compliant = best["ContactMaze-v0 AF-local"][0]
    rigid = best["ContactMaze-v0 AF-local rigid"][0]
    print(f"compliant / rigid robot-can contact: {compliant / rigid:.3f} (target >= 0.9)")
    return best


if __name__ == "__main__":
    main()
