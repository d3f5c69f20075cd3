"""FOC action map alpha -> (u_e, u_f): bounds and effect on the Matsuoka CPG."""

from __future__ import annotations

import numpy as np
import pytest

import snake
from snake.learning.foc import FocActionMap, foc_tonic_inputs


def _peak_to_peak(u_e: np.ndarray, u_f: np.ndarray, c: float) -> np.ndarray:
    """Per-link peak-to-peak CPG output over the last 20 s of a 40 s rollout (dt = 0.01 s)."""
    net = snake.MatsuokaNetwork(feedback="none", params=snake.MatsuokaParams(c=c))
    out = net.rollout(0.01, 4000, u_e, u_f)[2000:]
    return out.max(axis=0) - out.min(axis=0)


def test_published_sigmoid_map_and_bounds() -> None:
    alpha = np.array([-np.inf, -50.0, -3.0, -0.5, 0.0, 0.5, 3.0, 50.0, np.inf])
    u_e, u_f = foc_tonic_inputs(alpha, u_max=1.0)
    finite = np.isfinite(alpha)
    np.testing.assert_allclose(u_e[finite], 1.0 / (1.0 + np.exp(-alpha[finite])), atol=1e-15)
    np.testing.assert_allclose(u_f[finite], 1.0 / (1.0 + np.exp(alpha[finite])), atol=1e-15)
    np.testing.assert_array_equal(u_e + u_f, 1.0)
    assert np.all((u_e >= 0) & (u_e <= 1)) and np.all(np.diff(u_e) >= 0)


def test_max_bias_and_scale() -> None:
    rng = np.random.default_rng(0)
    alpha = rng.normal(0.0, 10.0, size=(100, 4))
    fmap = FocActionMap(u_max=2.0, c=0.5, max_bias=0.6)
    u_e, u_f = fmap(alpha)
    assert u_e.shape == (100, 4)
    np.testing.assert_allclose(u_e + u_f, 2.0, rtol=0, atol=1e-12)
    assert np.abs(u_e - u_f).max() <= 0.6
    lo, hi = fmap.bounds
    assert (lo, hi) == (0.7, 1.3)
    assert u_e.min() >= lo and u_e.max() <= hi


@pytest.mark.parametrize(
    "kwargs", [{"c": 0.0}, {"c": -0.1}, {"u_max": 0.0}, {"max_bias": 0.0}, {"max_bias": 1.5}]
)
def test_invalid_configuration_rejected(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        FocActionMap(**kwargs)


def test_nan_rejected() -> None:
    with pytest.raises(ValueError):
        foc_tonic_inputs([0.0, np.nan])


def test_bias_bound_keeps_cpg_oscillating() -> None:
    # Extreme primitive actions (|alpha| = 20, alternating signs over links) mapped with
    # max_bias = 0.3: the measured peak-to-peak with zero bias is 0.35..0.48 per link, and
    # biases up to 0.3 kept >= 0.30 in a sweep (foc module docstring); 0.2 is the margin.
    fmap = FocActionMap(u_max=1.0, c=0.5, max_bias=0.3)
    for signs in ([1, -1, 1, -1], [1, 1, 1, 1], [-1, 1, 1, -1]):
        u_e, u_f = fmap(20.0 * np.asarray(signs, dtype=float))
        assert np.all(_peak_to_peak(u_e, u_f, c=0.5) > 0.2), signs


def test_unbounded_sigmoid_can_stop_oscillation() -> None:
    # Why max_bias exists: the plain map with a large alpha (u_e ~ 0.95, bias 0.9) stops
    # at least one link (peak-to-peak < 0.05, vs > 0.3 when oscillating) at c = 0.5.
    u_e, u_f = foc_tonic_inputs(np.full(4, 3.0))
    assert _peak_to_peak(u_e, u_f, c=0.5).min() < 0.05
