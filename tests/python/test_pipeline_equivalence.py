"""One pipeline for sim and robot: the env path and the host loop give the same valve commands.

The same shipped policy runs on the same seeded maze twice: in ``snake/ContactMaze-v0``
(``Controller.make_env``) and through :class:`snake.hw.loop.HostLoop` against a
:class:`snake.hw.robot.SimRobot` that starts from the env's pose among the env's obstacles,
at the policy's control period and the env's physics step. The env's command of a step is
its actuation ``psi`` mapped to the per-mille valve duty (:func:`snake.actuation.psi_to_duty`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from snake.actuation import psi_to_duty
from snake.control.controllers import load_controller
from snake.hw.loop import CpgDriver, HostLoop
from snake.hw.policies import LEARNED_METHODS, make_policy
from snake.hw.robot import SimRobot
from snake.tactile import DipoleTactileSensor

#: 2.47 s at the shipped policies' 30 Hz. On seed 3 the body first touches a cylinder at
#: step 56 (the C1 of 2026-12-25, K_f 0.5) and the runs drift apart by more than the duty
#: rounding at step 74 (af-learning; af-local at 91): a contact ends one step earlier in one
#: of them, since the host's forces come through the chip model and the stiff tactile fields
#: (1564 N/m) turn tiny differences into contact timing. So the comparison includes 18 steps
#: of the contact reflexes / R2.
STEPS = 74
#: Step of the first contact: up to it the runs differ by the duty rounding only.
FIRST_CONTACT = 56
SEED = 3


def _env_duties(method: str):
    ctrl = load_controller(method)
    env = ctrl.make_env("maze")
    base = env.unwrapped
    duties = []
    try:
        obs, info = env.reset(seed=SEED)
        ctrl.reset(SEED)
        st = base.sim.robot.state
        start = {"head_xy": st.pos[0].copy(), "heading": math.atan2(st.fwd[0][1], st.fwd[0][0]),
                 "obstacles": np.asarray(base.sim.obstacles.centers).copy(),
                 "physics": base.config.physics,
                 "physics_substeps": base.config.sim.physics_substeps}
        goal = base.goal.copy()
        psi_full = base.config.physics.pneumatics.psi_full
        for _ in range(STEPS):
            obs, _, terminated, truncated, info = env.step(ctrl.act(obs, info))
            assert not (terminated or truncated)
            duties.append(psi_to_duty(base.actuator.a_psi * info["cpg_output"], psi_full))
    finally:
        env.close()
    return ctrl.settings, start, goal, np.array(duties)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["af-local", "af-learning"])
def test_env_and_host_loop_send_the_same_valve_commands(method: str):
    settings, start, goal, env_duty = _env_duties(method)
    # noise-free chips: the host's default force model is fitted to this dipole sensor, so
    # its forces are the sim's; with the chips' white noise on, the local reflex reacts to
    # ~0.004 N of noise the env's ideal force sensors do not have
    robot = SimRobot(rate_hz=settings.rate_hz, sensor=DipoleTactileSensor(noise_ut=(0.0, 0.0)),
                     **start)
    policy = make_policy(method)
    form, reflex = LEARNED_METHODS[method]
    loop = HostLoop(robot, policy, CpgDriver(settings.actuation(form), reflex), sim_goal=goal)
    stats = loop.run(STEPS / settings.rate_hz, record=True)
    host_duty = np.array([row["duty"] for row in loop.log])
    assert host_duty.shape == env_duty.shape == (STEPS, 4)
    # the comparison covers contact, not only free crawling (measured: 18 steps)
    touching = [np.abs(row["contact"]).max() > 0.05 for row in loop.log]
    assert sum(touching) >= 5 and stats.contact_steps >= 5
    # The env drives its chambers with the exact psi, the host's sim with psi rounded to the
    # per-mille duty (<= 0.5 / 1000 of psi_full), so a command may differ by one count of
    # that rounding (measured on seed 3: max 1 for af-local and af-learning). Any
    # difference of the two pipelines shows at once: the chips' noise alone (~0.004 N)
    # moves af-local's duties by 10-50 per-mille within 3 steps.
    np.testing.assert_array_less(np.abs(host_duty - env_duty)[:FIRST_CONTACT], 2)
    # in contact the host's forces come through the chip model (quantization and the force
    # model's fit, ~1 %), so p and the duty may move by a count more (measured: max 2)
    np.testing.assert_array_less(np.abs(host_duty - env_duty), 3)
    assert np.mean(np.abs(env_duty)) > 300  # the commands are not trivially zero
