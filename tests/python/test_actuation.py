"""snake.actuation (tonic map, FOC bound, valve duty, Actuator) and snake.observation helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

import snake
from snake.actuation import (
    DUTY_MAX,
    ActuationConfig,
    Actuator,
    coupling_matrix,
    duty_to_psi,
    foc_bound,
    psi_to_duty,
    tonic_inputs,
)
from snake.observation import HeadingErrorRate, chain_goal_state, clip_c1, wrap_angle


def test_tonic_map_keeps_the_sum_and_the_foc_bound():
    a = np.linspace(-3.0, 3.0, 61)  # beyond [-1, 1]: clipped
    u_e, u_f = tonic_inputs(a, alpha_scale=0.5, u_max=2.0)
    np.testing.assert_allclose(u_e + u_f, 2.0, atol=1e-15)
    bound = foc_bound(0.5, 2.0)
    assert bound == pytest.approx(2.0 * math.tanh(0.25))  # 0.49
    assert np.max(np.abs(u_e - u_f)) == pytest.approx(bound, abs=1e-12)  # reached at |a| = 1
    assert np.all(np.abs(u_e - u_f) <= bound + 1e-12)
    # a > 0 favours the extensor input (u_e > u_f), zero action is symmetric
    e0, f0 = tonic_inputs(np.zeros(4), 0.5, 2.0)
    np.testing.assert_allclose(e0, 1.0)
    np.testing.assert_allclose(f0, 1.0)
    assert tonic_inputs(np.ones(4), 0.5, 2.0)[0][0] > 1.0


def test_valve_duty_rounds_clips_and_inverts():
    psi = np.array([0.25, -0.5, 0.7, 0.00026])
    duty = psi_to_duty(psi, psi_full=0.5)
    np.testing.assert_array_equal(duty, [500, -1000, 1000, 1])  # clipped at full duty
    assert duty.dtype.kind == "i" and DUTY_MAX == 1000
    np.testing.assert_allclose(duty_to_psi(duty, 0.5), [0.25, -0.5, 0.5, 0.0005])
    # the rounding error is at most half a count
    x = np.linspace(-0.5, 0.5, 1001)
    assert np.max(np.abs(duty_to_psi(psi_to_duty(x, 0.5), 0.5) - x)) <= 0.5 / DUTY_MAX * 0.5 + 1e-15


def test_actuator_is_the_core_network_with_the_head_leading_coupling():
    cfg = ActuationConfig(feedback="mpf", alpha_scale=0.5, feedback_gain=0.1)
    act = Actuator(cfg)
    params = snake.MatsuokaParams(c=0.5)
    w = np.asarray(snake.default_coupling(4, params)).T  # head-leading = the transpose
    np.testing.assert_array_equal(coupling_matrix("head_leading", params), w)
    ref = snake.MatsuokaNetwork(n_links=4, params=params, feedback="mpf", coupling=w)
    p_e, p_f = np.array([0.3, 0.0, 0.9, 0.1]), np.array([0.0, 0.5, 0.1, 0.0])
    for k in range(40):
        a = np.sin(0.3 * k + np.arange(4))
        psi = act.step(0.02, a, 0.5, p_e, p_f)
        u_e, u_f = tonic_inputs(a, 0.5, 2.0)
        z = np.asarray(ref.step(0.02, u_e, u_f, 0.1 * p_e, 0.1 * p_f, 0.5))
        np.testing.assert_array_equal(act.z, z)  # the same arithmetic: bit for bit
        np.testing.assert_array_equal(psi, params.a_psi * z)
    act.reset()
    assert np.all(act.z == 0)
    for bad in ({"coupling": "ring"}, {"feedback": "pf"}, {"feedback_gain": -1.0},
                {"alpha_scale": 0.0}, {"psi_full": float("nan")}):
        with pytest.raises(ValueError):
            ActuationConfig(**bad)


def test_goal_state_and_heading_error_rate():
    head, com = np.array([1.0, 0.0]), np.array([0.0, 0.0])
    heading, dyn = chain_goal_state(head, np.zeros(2), com, np.array([0.1, 0.0]),
                                    np.array([1.0, 1.0]))
    assert heading == 0.0
    np.testing.assert_allclose(dyn, [1.0, 0.0, math.pi / 2])  # goal straight left, 1 m
    rate = HeadingErrorRate()
    assert rate.update(3.1, 0.02) == 0.0  # first value: no rate
    # wrapped across +-pi: 3.1 -> -3.1 is +0.083 rad, not -6.2
    assert rate.update(-3.1, 0.02) == pytest.approx(wrap_angle(-6.2) / 0.02)
    rate.reset()
    assert rate.update(1.0, 0.02) == 0.0
    np.testing.assert_array_equal(clip_c1(np.r_[30.0, 0.0, 0.0, 500.0, 150.0, 0, 0, -150.0]),
                                  [20.0, 0.0, 0.0, 200.0, 100.0, 0, 0, -100.0])
