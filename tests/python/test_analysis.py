"""Behaviour of the CPG analyses: Remark 1, Proposition 1, Appendix B, reflex cases."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import snake
from snake.analysis import (
    REFLEX_CASES,
    harmonic_kn,
    m_coefficient,
    run_activating_feedback,
    run_proposition1,
    run_reflex_cases,
    run_remark1,
    theoretical_coefficients,
    write_activating_feedback_figure,
    write_proposition1_figure,
    write_reflex_cases_figure,
    write_remark1_figure,
)
from snake.analysis.remark1 import recovery_delays
from snake.analysis.signals import (
    fundamental_amplitude,
    oscillation_period,
    smooth_pulse_train,
    square_wave,
    time_grid,
    upward_zero_crossings,
)

# --------------------------------------------------------------------------- signals


def test_smooth_pulse_train_plateau_and_edges():
    t = np.arange(0.0, 5.0, 0.01)
    p = smooth_pulse_train(t, [1.0, 3.0], 1.0, [0.5, 0.8], rise=0.2)
    assert p[t < 1.0].max() == 0.0
    # Plateau of each pulse between the edges is exactly its amplitude.
    assert np.allclose(p[(t >= 1.2) & (t <= 1.8)], 0.5)
    assert np.allclose(p[(t >= 3.2) & (t <= 3.8)], 0.8)
    # Raised cosine: half height half-way up the rising edge.
    assert p[np.argmin(np.abs(t - 1.1))] == pytest.approx(0.25, abs=1e-12)
    assert p[(t > 2.0) & (t < 3.0)].max() == 0.0


def test_square_wave_duty_and_centre():
    phase = np.linspace(0.0, 10.0, 100_000, endpoint=False)
    w = square_wave(phase, 0.3, centre=0.25)
    # 1e4 samples per cycle: the duty is exact up to 2 samples per cycle.
    assert w.mean() == pytest.approx(0.3, abs=2e-4)
    assert square_wave(np.array([0.25, 0.39, 0.41, 0.75]), 0.3).tolist() == [1, 1, 0, 0]


def test_zero_crossings_and_period_of_a_sine():
    t = np.arange(0.0, 20.0, 0.01)
    z = 0.3 * np.sin(2 * np.pi * t / 2.5 - 1.0)
    ups = upward_zero_crossings(t, z)
    # Exact crossings at t = 2.5 (k + 1/(2 pi)); linear interpolation error ~ (dt w)^2 << 1e-4 s.
    expected = 2.5 * (np.arange(ups.size) + 1.0 / (2 * np.pi))
    assert np.allclose(ups, expected, atol=1e-4)
    assert oscillation_period(t, z) == pytest.approx(2.5, abs=1e-4)
    win = (t >= ups[0]) & (t < ups[-1])
    assert fundamental_amplitude(t[win], z[win], 2.5) == pytest.approx(0.3, rel=1e-3)


def test_recovery_delay_of_a_synthetic_restart():
    # Output silent for 2 s after the pulse, then the free sine (A0 = 0.2, T0 = 2 s) restarts.
    # A forward window [s, s + T0] sees amplitude A0 once it holds a peak and a trough, and a
    # mean below 0.1 A0 once it starts less than 0.19 T0 before the restart (1 - cos(2 pi d/T0)
    # <= 0.2 pi), so the delay must lie in [2 - 0.19 * 2, 2] s.
    t = time_grid(20.0, 0.01)
    z = np.where(t < 7.0, 0.0, 0.2 * np.sin(2 * np.pi * (t - 7.0) / 2.0))
    delay = recovery_delays(t, z, np.array([5.0]), np.array([20.0]), 0.2, 2.0)[0]
    assert 2.0 - 0.19 * 2.0 <= delay <= 2.0


# --------------------------------------------------------------------------- Remark 1


@pytest.fixture(scope="module", params=["e", "f", "both"])
def remark1(request):
    return run_remark1(side=request.param)


def test_remark1_free_reference(remark1):
    # Table I primitive oscillator, c = 0.5, u = 0.5: measured A0 = 0.2545, T0 = 3.622 s.
    assert remark1.free_amplitude == pytest.approx(0.2545, abs=1e-3)
    assert remark1.free_period == pytest.approx(3.622, abs=0.01)
    assert remark1.metrics["af"].n_pulses == 5


def test_remark1_mpf_overshoots_more_than_af(remark1):
    af, mpf = remark1.metrics["af"], remark1.metrics["mpf"]
    # Per pulse, one-sided: AF 0.16-0.53, MPF 2.40-2.75; both sides: AF -0.63..-0.49,
    # MPF -0.61..+0.21 (MPF overshoots the held Case II oscillation's amplitude on 4 of 5).
    # Peak / free amplitude, one-sided: AF 3.3-5.1, MPF 9.6-12.8 on every pulse. Two-sided:
    # MPF 7.5-11.5 vs AF 3.3-4.4 except the 44.85 s pulse (MPF 3.03 vs AF 3.23).
    wins = np.count_nonzero(mpf.peak_ratio > 2.0 * af.peak_ratio)
    one_sided = remark1.p_f.max() == 0 or remark1.p_e.max() == 0
    assert wins == (af.n_pulses if one_sided else 4)
    assert mpf.mean_overshoot > af.mean_overshoot + 0.4  # smallest measured gap 0.53 (both)
    assert mpf.mean_peak_ratio > 2.0 * af.mean_peak_ratio  # measured 2.3-2.9x


def test_remark1_mpf_recovers_later_than_af(remark1):
    af, mpf = remark1.metrics["af"], remark1.metrics["mpf"]
    # The last pulse (56.9 s) leaves too little run to recover; the other 4 recover in both.
    assert af.n_recovered == 4 and mpf.n_recovered == 4
    both = np.isfinite(af.recovery_delay) & np.isfinite(mpf.recovery_delay)
    assert np.all(mpf.recovery_delay[both] > af.recovery_delay[both])
    # Measured means: AF 1.4-2.2 s, MPF 4.2-4.6 s (ratio >= 1.97).
    assert mpf.mean_recovery_delay > 1.5 * af.mean_recovery_delay
    assert mpf.mean_recovery_delay > 3.0


def test_remark1_settled_levels_shared_by_both_forms(remark1):
    # Under held p, y' = y + p maps AF onto MPF exactly, so the held responses coincide; the
    # two-sided case is a limit cycle whose sampled peak (dt = 0.01 s, w ~ 1.7 rad/s) can miss
    # the true peak by (w dt)^2 / 2 ~ 1.5e-4 relative.
    assert np.allclose(remark1.metrics["af"].settled, remark1.metrics["mpf"].settled, rtol=2e-4)


# --------------------------------------------------------------------------- Proposition 1


def test_theoretical_coefficients_for_table_one():
    params = snake.MatsuokaParams()
    # Hand computation: K_n = 2.5424 / (1.7728 * 4.6062) = 0.31134; asin(K_n) = 0.31661;
    # denominator of m = 2 K_n - 1 + (2/pi) 14.6417 * 0.31661 = 2.57390; m = 0.12367;
    # b - a + 2 = 7.4293.
    assert harmonic_kn(params) == pytest.approx(0.31134, abs=1e-5)
    assert m_coefficient(params, harmonic_kn(params)) == pytest.approx(0.12367, abs=1e-4)
    coef_u, coef_p = theoretical_coefficients(params)
    assert coef_u == pytest.approx(1.24734 / 7.4293, abs=1e-4)
    assert coef_p == pytest.approx(10.0355 / 7.4293, abs=1e-4)


@pytest.fixture(scope="module")
def prop1():
    return run_proposition1()


def test_proposition1_forcing_is_entrained(prop1):
    # Every run locks to the forcing period (measured 3.620-3.622 s, forcing 3.622 s).
    assert np.allclose(prop1.period, prop1.forcing_period, rtol=0.01)
    # Whole forcing periods: bias = 2 D - 1 up to one 0.01 s sample per switch (0.3 % of T).
    assert np.allclose(prop1.bias_u, 2 * prop1.duty_u - 1, atol=0.01)
    assert np.allclose(prop1.bias_p, 2 * prop1.duty_p - 1, atol=0.01)


def test_proposition1_bias_is_linear_with_dominant_feedback(prop1):
    # Measured: bias(z) = 0.126 bias(u) + 0.810 bias(p) + 0.000, R^2 = 0.9998.
    assert prop1.r_squared > 0.99
    assert prop1.fit_u > 0 and prop1.fit_p > 0
    assert prop1.fit_p > 4.0 * prop1.fit_u  # measured 6.4x (theory 8.0x): b >> 1 + 2m
    assert abs(prop1.fit_0) < 0.01  # duty grid symmetric about 0.5


def test_proposition1_exact_identity_and_measured_discrepancy(prop1):
    # Time-averaging the merged AF equations is exact; residual is the finite-window mean of
    # tau dx/dt, measured 3e-4 against |bias(x)| up to 2.4.
    assert prop1.identity_residual < 5e-3
    # The formula overestimates both slopes: measured fit/theory - 1 = -0.25 (u), -0.40 (p).
    # The proof's approximate step bias(z) = bias(x)/2 + m bias(u) fails for these large,
    # non-sinusoidal oscillations: the measured slope of bias(z) on bias(x) is 0.144, not 0.5.
    # These bands pin the documented discrepancy so that a change in it gets noticed.
    assert -0.32 < prop1.rel_error_u < -0.18
    assert -0.46 < prop1.rel_error_p < -0.34
    assert 0.10 < prop1.x_slope < 0.20
    # Describing-function gain of the free oscillator: 0.356 vs the harmonic K_n = 0.311.
    assert prop1.kn_measured == pytest.approx(0.356, abs=0.01)


# --------------------------------------------------------------------------- Appendix B


@pytest.mark.parametrize("kf", [1.0, 2.5])
def test_activating_feedback_stalls_on_two_sided_contact(kf):
    res = run_activating_feedback("both", kf=kf)
    width = 6.0
    # Measured stall: activating 10.64 s (kf 1) and 16.89 s (kf 2.5), i.e. silent for the whole
    # 6 s contact and beyond; inhibiting 0.0 s (it oscillates with a larger amplitude instead).
    assert res.stall_time["activating"] > width
    assert res.stall_time["inhibiting"] < 0.5
    assert res.stall_time["activating"] > 10 * max(res.stall_time["inhibiting"], 0.1)
    in_contact = res.contact > 0
    assert np.all(res.z["activating"][in_contact & res.silent["activating"]] == 0.0)
    assert np.ptp(res.z["inhibiting"][in_contact]) > 2.0  # measured 4.0 (kf 2.5) and 5.6 (kf 1)


def test_activating_feedback_slower_oscillation_stalls_longer():
    fast = run_activating_feedback("both", kf=1.0)
    slow = run_activating_feedback("both", kf=2.5)
    assert slow.free_period == pytest.approx(2.5 * fast.free_period, rel=0.01)
    assert slow.stall_time["activating"] > fast.stall_time["activating"] + 3.0  # 16.9 vs 10.6


def test_activating_feedback_one_sided_bends_the_wrong_way():
    res = run_activating_feedback("e", kf=2.5)
    # Inhibiting p_e drives the extensor side (Case I, measured mean z +0.905); activating p_e
    # silences the extensor and hands the link to the flexor (measured -0.101).
    assert res.contact_mean_z["inhibiting"] > 0.5
    assert res.contact_mean_z["activating"] < 0.0
    assert res.stall_time["inhibiting"] == 0.0


# --------------------------------------------------------------------------- reflex cases


@pytest.fixture(scope="module")
def reflex_outcomes():
    return {o.case.name: o for o in run_reflex_cases()}


def test_reflex_table_covers_every_link():
    assert {c.link for c in REFLEX_CASES} == {1, 2, 3, 4}
    assert len({c.name for c in REFLEX_CASES}) == len(REFLEX_CASES)


@pytest.mark.parametrize("case", REFLEX_CASES, ids=[c.name for c in REFLEX_CASES])
def test_reflex_case(case, reflex_outcomes):
    out = reflex_outcomes[case.name]
    i = case.link - 1
    assert out.observed_case == case.expected_case
    if case.expected_case == "I":
        assert out.observed_side == case.expected_side
        active, other = (out.p_e, out.p_f) if case.expected_side == "e" else (out.p_f, out.p_e)
        # One-sided: p = |N| / (|N| + 1e-6) with |N| >= 0.6, so within 2e-6 of 1.
        assert active[i] == pytest.approx(1.0, abs=2e-6)
        assert other[i] == 0.0
        sign = 1.0 if case.expected_side == "e" else -1.0
        # Held biased to the fed side (measured |mean z| 0.93-1.06), no zero crossing.
        assert sign * out.mean_z > 0.5
        assert out.n_cycles == 0
    else:
        assert out.p_e[i] > 0 and out.p_f[i] > 0
        # Keeps oscillating, with more than twice the free amplitude 0.24 (measured 1.25-1.66).
        assert out.oscillating
        assert out.amplitude > 0.5
        dp = out.p_e[i] - out.p_f[i]
        if abs(dp) > 0.1:
            # Proposition 1: the bias follows bias(p) (measured -0.24 to -0.52 for dp < 0).
            assert np.sign(out.mean_z) == np.sign(dp)


# --------------------------------------------------------------------------- figures


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    return width, height, len(data)


def test_figures_are_written(tmp_path, prop1, reflex_outcomes):
    paths = [
        write_remark1_figure(run_remark1(duration=30.0), tmp_path / "remark1.png"),
        write_proposition1_figure(prop1, tmp_path / "prop1.png"),
        write_activating_feedback_figure(
            [run_activating_feedback("both"), run_activating_feedback("e")],
            tmp_path / "sub" / "appendix_b.png",
        ),
        write_reflex_cases_figure(list(reflex_outcomes.values()), tmp_path / "reflex.png"),
    ]
    for path in paths:
        width, height, size = _png_size(path)
        assert width > 400 and height > 300
        assert size > 20_000  # real plots with curves and text, not an empty canvas
