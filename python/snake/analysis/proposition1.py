"""Proposition 1: output bias of the AF oscillator versus tonic and feedback bias.

The paper's Proposition 1 states that for a harmonic primitive AF oscillator
driven by complementary square waves ``u_e + u_f = 1`` and ``p_e + p_f = 1``
entrained with the oscillator,

    bias(z) = (1 + 2 m) / (b - a + 2) * bias(u) + b / (b - a + 2) * bias(p),

with ``m = (1/pi) / (2 K_n - 1 + (2/pi) (a + b) asin(K_n))`` and
``bias(w) = 2 D(w_e) - 1`` for a unit square wave of duty cycle ``D``.

Here the claim is tested by simulation over a grid of duty cycles:

* oscillator: one AF oscillator (``n_links=1``, zero coupling), the paper's
  "primitive" oscillator, Table I parameters unless told otherwise;
* entrainment: ``u_e`` and ``p_e`` are square waves with the oscillator's own
  measured free period ``T0`` (constant inputs do not change the period of
  this oscillator, so ``T0`` is also its period under any held ``u``, ``p``),
  centred on the same phase; ``u_f = 1 - u_e``, ``p_f = 1 - p_e``. The
  oscillator phase-locks to the forcing. The locked period and the alignment
  of ``u_e`` with the active phase of ``z_e`` are measured and reported.
  (A closed loop on the online zero-crossing phase was tried first: the
  strong square-wave feedback then moves the zero crossings it is timed
  from, and the loop wandered between 3.5 s and 11 s periods, so it was
  dropped.);
* bias: means of ``z``, ``u = u_e - u_f`` and ``p = p_e - p_f`` over whole
  forcing periods after a transient (so ``bias(u) = 2 D(u_e) - 1`` up to one
  sample per switch);
* K_n: the harmonic condition of Appendix B, ``K_n = (tau_r + tau_a) /
  (tau_a a)``. For comparison ``K`` is also estimated from the free
  oscillation as the ratio of the fundamental amplitudes of ``z_e`` and
  ``x_e`` (the describing-function gain of ``max(0, x)``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

import snake
from snake.analysis.signals import (
    fundamental_amplitude,
    oscillation_period,
    square_wave,
    time_grid,
    whole_period_window,
)

log = logging.getLogger(__name__)


def harmonic_kn(params: snake.MatsuokaParams) -> float:
    """Harmonic gain ``K_n = (tau_r + tau_a) / (tau_a a)`` (Appendix B) [dimensionless]."""
    return (params.tau_r + params.tau_a) / (params.tau_a * params.a)


def m_coefficient(params: snake.MatsuokaParams, kn: float) -> float:
    """``m = (1/pi) / (2 K_n - 1 + (2/pi)(a + b) asin(K_n))`` of Proposition 1."""
    denom = 2.0 * kn - 1.0 + (2.0 / np.pi) * (params.a + params.b) * np.arcsin(kn)
    return float(1.0 / (np.pi * denom))


def theoretical_coefficients(
    params: snake.MatsuokaParams, kn: float | None = None
) -> tuple[float, float]:
    """Proposition 1 slopes of bias(z) against bias(u) and bias(p).

    Parameters
    ----------
    params : snake.MatsuokaParams
        Oscillator parameters.
    kn : float, optional
        Harmonic gain; default :func:`harmonic_kn`.

    Returns
    -------
    coef_u, coef_p : float
        ``(1 + 2m) / (b - a + 2)`` and ``b / (b - a + 2)``.
    """
    kn = harmonic_kn(params) if kn is None else kn
    m = m_coefficient(params, kn)
    denom = params.b - params.a + 2.0
    return (1.0 + 2.0 * m) / denom, params.b / denom


@dataclass(frozen=True)
class Proposition1Result:
    """Simulated bias relation of the primitive AF oscillator.

    Attributes
    ----------
    duty_u, duty_p : numpy.ndarray
        Duty cycles of ``u_e`` and ``p_e`` per simulation, shape (k,).
    bias_u, bias_p, bias_z : numpy.ndarray
        Realised whole-period means of ``u``, ``p`` and ``z``, shape (k,).
    bias_x : numpy.ndarray
        Whole-period mean of ``x = x_e - x_f``, shape (k,).
    period : numpy.ndarray
        Oscillation period per simulation, shape (k,) [s]; ``nan`` if the
        oscillation died.
    amplitude : numpy.ndarray
        Half peak-to-peak of ``z`` after the transient, shape (k,).
    alignment : numpy.ndarray
        Fraction of the ``u_e``-high time with ``z > 0``, shape (k,).
    forcing_period : float
        Period of the square waves [s].
    fit_u, fit_p, fit_0 : float
        Least-squares fit ``bias_z = fit_u bias_u + fit_p bias_p + fit_0``.
    r_squared : float
        Coefficient of determination of that fit.
    theory_u, theory_p : float
        Proposition 1 coefficients with ``K_n`` from the harmonic condition.
    kn : float
        Harmonic ``K_n`` used for ``theory_*``.
    kn_measured : float
        ``K`` estimated from the free oscillation (fundamental of z_e / x_e).
    theory_u_measured_kn : float
        ``(1 + 2m) / (b - a + 2)`` with ``kn_measured``.
    x_slope, m_fit : float
        Least-squares fit ``bias_z = x_slope bias_x + m_fit bias_u``: the one
        approximate step of the proof, which predicts ``x_slope = 1/2`` and
        ``m_fit = m_theory``.
    m_theory : float
        ``m`` from ``kn``.
    identity_residual : float
        Largest ``|bias_x - (a bias_z - b (bias_z - bias_p) + bias_u)|``: the
        exact time-average of the merged AF equations, zero up to numerics.
    """

    duty_u: np.ndarray
    duty_p: np.ndarray
    bias_u: np.ndarray
    bias_p: np.ndarray
    bias_z: np.ndarray
    bias_x: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    alignment: np.ndarray
    forcing_period: float
    fit_u: float
    fit_p: float
    fit_0: float
    r_squared: float
    theory_u: float
    theory_p: float
    kn: float
    kn_measured: float
    theory_u_measured_kn: float
    x_slope: float
    m_fit: float
    m_theory: float
    identity_residual: float

    @property
    def rel_error_u(self) -> float:
        """``fit_u / theory_u - 1``."""
        return self.fit_u / self.theory_u - 1.0

    @property
    def rel_error_p(self) -> float:
        """``fit_p / theory_p - 1``."""
        return self.fit_p / self.theory_p - 1.0

    def summary(self) -> dict[str, float]:
        """Fitted and theoretical coefficients, errors and K values."""
        return {
            "fit_u": self.fit_u,
            "fit_p": self.fit_p,
            "fit_0": self.fit_0,
            "r_squared": self.r_squared,
            "theory_u": self.theory_u,
            "theory_p": self.theory_p,
            "rel_error_u": self.rel_error_u,
            "rel_error_p": self.rel_error_p,
            "kn": self.kn,
            "kn_measured": self.kn_measured,
            "theory_u_measured_kn": self.theory_u_measured_kn,
            "m_theory": self.m_theory,
            "x_slope": self.x_slope,
            "m_fit": self.m_fit,
            "identity_residual": self.identity_residual,
        }


def measured_gain(
    params: snake.MatsuokaParams, dt: float = 0.01, duration: float = 40.0, u: float = 0.5
) -> float:
    """Describing-function gain ``K`` of the free primitive oscillator.

    Ratio of the fundamental amplitudes of ``z_e = max(0, x_e)`` and ``x_e``
    over whole periods after a 10 s transient.

    Parameters
    ----------
    params : snake.MatsuokaParams
        Oscillator parameters.
    dt, duration : float
        Step and simulated time [s].
    u : float
        Constant tonic input.

    Returns
    -------
    float
        ``K`` [dimensionless].
    """
    net = snake.MatsuokaNetwork(1, params, "none", np.zeros((1, 1)))
    t = time_grid(duration, dt)
    x_e = np.empty(t.size)
    for k in range(t.size):
        net.step(dt, u, u)
        x_e[k] = net.state[0, 0]
    z_e = np.maximum(0.0, x_e)
    win = whole_period_window(t, x_e - np.mean(x_e[t > 10.0]), t_min=10.0)
    period = oscillation_period(t[win], x_e[win] - np.mean(x_e[win]))
    return fundamental_amplitude(t[win], z_e[win], period) / fundamental_amplitude(
        t[win], x_e[win], period
    )


def free_period(params: snake.MatsuokaParams | None = None, dt: float = 0.01) -> float:
    """Period of the free primitive oscillator (``u_e = u_f = 0.5``, no feedback) [s]."""
    net = snake.MatsuokaNetwork(1, params, "none", np.zeros((1, 1)))
    t = time_grid(60.0, dt)
    z = net.rollout(dt, t.size, 0.5, 0.5)[:, 0]
    return oscillation_period(t[t > 20.0], z[t > 20.0])


def simulate_entrained(
    duty_u: np.ndarray,
    duty_p: np.ndarray,
    *,
    params: snake.MatsuokaParams | None = None,
    dt: float = 0.01,
    duration: float = 60.0,
    transient: float = 20.0,
    period: float | None = None,
) -> dict[str, np.ndarray]:
    """Run one primitive AF oscillator per duty pair under entrained square waves.

    ``u_e`` and ``p_e`` are unit square waves of period ``period`` (the
    oscillator's own free period), both high for their duty fraction centred
    on the same phase; ``u_f = 1 - u_e`` and ``p_f = 1 - p_e``. The
    oscillator phase-locks to this forcing (its period does not depend on
    constant inputs, see :func:`free_period`), so ``u_e`` and ``p_e`` switch
    in phase with ``z_e``/``z_f``. Locking and alignment are measured, not
    assumed.

    Parameters
    ----------
    duty_u, duty_p : numpy.ndarray
        Duty cycles of ``u_e`` and ``p_e``, shape (k,), in [0, 1].
    params : snake.MatsuokaParams, optional
        Oscillator parameters (default Table I).
    dt, duration, transient : float
        Step, simulated time and discarded start [s].
    period : float, optional
        Forcing period [s]; default :func:`free_period`.

    Returns
    -------
    dict of numpy.ndarray
        Each shape (k,): ``bias_u``, ``bias_p``, ``bias_z``, ``bias_x`` (means
        over whole forcing periods after the transient), ``period`` (measured
        period of ``z`` [s], ``nan`` if it stopped oscillating),
        ``amplitude`` (half peak-to-peak of ``z``) and ``alignment`` (fraction
        of the ``u_e``-high time during which ``z_e > 0``, i.e. ``z > 0``).
    """
    duty_u = np.asarray(duty_u, dtype=float)
    duty_p = np.asarray(duty_p, dtype=float)
    period = free_period(params, dt) if period is None else period
    k = duty_u.size
    batch = snake.MatsuokaBatch(k, 1, params, "af", np.zeros((1, 1)))
    t = time_grid(duration, dt)
    phase = t / period
    u_e = square_wave(phase[:, None], duty_u[None, :])
    p_e = square_wave(phase[:, None], duty_p[None, :])
    z = np.empty((t.size, k))
    x = np.empty((t.size, k))
    for n in range(t.size):
        z[n] = batch.step(
            dt, u_e[n, :, None], 1.0 - u_e[n, :, None], p_e[n, :, None], 1.0 - p_e[n, :, None]
        )[:, 0]
        state = batch.state
        x[n] = state[:, 0, 0] - state[:, 1, 0]
    # Whole forcing periods after the transient, so square-wave means are exact.
    first = np.ceil(transient / period)
    n_periods = np.floor(t[-1] / period) - first
    win = (t > first * period) & (t <= (first + n_periods) * period)
    out = {
        "bias_u": np.mean(2.0 * u_e[win] - 1.0, axis=0),
        "bias_p": np.mean(2.0 * p_e[win] - 1.0, axis=0),
        "bias_z": np.mean(z[win], axis=0),
        "bias_x": np.mean(x[win], axis=0),
        "period": np.array([oscillation_period(t[win], z[win, j]) for j in range(k)]),
        "amplitude": 0.5 * (z[win].max(axis=0) - z[win].min(axis=0)),
    }
    high = u_e[win] > 0
    out["alignment"] = np.sum(high & (z[win] > 0), axis=0) / np.maximum(1, high.sum(axis=0))
    dead = ~np.isfinite(out["period"])
    for key in ("bias_u", "bias_p", "bias_z", "bias_x"):
        out[key][dead] = np.nan
    return out


def run_proposition1(
    duties: np.ndarray | None = None,
    *,
    params: snake.MatsuokaParams | None = None,
    dt: float = 0.01,
    duration: float = 60.0,
    transient: float = 20.0,
) -> Proposition1Result:
    """Simulate a duty-cycle grid and fit Proposition 1's linear relation.

    Parameters
    ----------
    duties : numpy.ndarray, optional
        Duty cycles used for both ``u_e`` and ``p_e`` (full grid of pairs),
        shape (d,); default ``0.3, 0.4, ..., 0.7``.
    params : snake.MatsuokaParams, optional
        Oscillator parameters (default Table I).
    dt, duration, transient : float
        Step, simulated time per run and discarded start [s].

    Returns
    -------
    Proposition1Result
        Simulations where the oscillation died are kept in the arrays (with
        ``nan`` biases) and left out of the fit.
    """
    params = snake.MatsuokaParams() if params is None else params
    duties = np.linspace(0.3, 0.7, 5) if duties is None else np.asarray(duties, dtype=float)
    du, dp = (g.ravel() for g in np.meshgrid(duties, duties, indexing="ij"))
    period = free_period(params, dt)
    sim = simulate_entrained(
        du, dp, params=params, dt=dt, duration=duration, transient=transient, period=period
    )
    ok = np.isfinite(sim["bias_z"])
    if np.count_nonzero(ok) < 4:
        raise ValueError("fewer than 4 duty pairs kept oscillating; cannot fit")
    design = np.column_stack([sim["bias_u"][ok], sim["bias_p"][ok], np.ones(np.count_nonzero(ok))])
    coef, *_ = np.linalg.lstsq(design, sim["bias_z"][ok], rcond=None)
    resid = sim["bias_z"][ok] - design @ coef
    spread = sim["bias_z"][ok] - np.mean(sim["bias_z"][ok])
    r_squared = 1.0 - float(resid @ resid) / float(spread @ spread)
    kn = harmonic_kn(params)
    theory_u, theory_p = theoretical_coefficients(params, kn)
    kn_measured = measured_gain(params, dt)
    theory_u_meas, _ = theoretical_coefficients(params, kn_measured)
    bx, bz, bu, bp = (sim[key][ok] for key in ("bias_x", "bias_z", "bias_u", "bias_p"))
    (x_slope, m_fit), *_ = np.linalg.lstsq(np.column_stack([bx, bu]), bz, rcond=None)
    identity = bx - (params.a * bz - params.b * (bz - bp) + bu)
    result = Proposition1Result(
        duty_u=du,
        duty_p=dp,
        bias_u=sim["bias_u"],
        bias_p=sim["bias_p"],
        bias_z=sim["bias_z"],
        bias_x=sim["bias_x"],
        period=sim["period"],
        amplitude=sim["amplitude"],
        alignment=sim["alignment"],
        forcing_period=period,
        fit_u=float(coef[0]),
        fit_p=float(coef[1]),
        fit_0=float(coef[2]),
        r_squared=r_squared,
        theory_u=theory_u,
        theory_p=theory_p,
        kn=kn,
        kn_measured=kn_measured,
        theory_u_measured_kn=theory_u_meas,
        x_slope=float(x_slope),
        m_fit=float(m_fit),
        m_theory=m_coefficient(params, kn),
        identity_residual=float(np.abs(identity).max()),
    )
    log.info("proposition 1: %s", result.summary())
    return result
