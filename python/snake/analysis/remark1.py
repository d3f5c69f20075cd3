"""Remark 1: overshoot and recovery delay of AF versus MPF feedback.

The paper (Remark 1) argues that the MPF form receives an extra input
``tau_a * b * dp/dt`` that the AF form does not, so that a time-varying contact
signal causes a larger overshoot and a delayed return to the free oscillation
in MPF. This module feeds the same contact pulse train to an AF and an MPF
network (same parameters, constant tonic input) and measures both effects per
pulse.

Definitions (per pulse, per link)
---------------------------------
response window
    ``[onset, offset + T0 / 2]`` where ``onset``/``offset`` are the first and
    last sample with feedback ``p_e + p_f > 0`` and ``T0`` is the free period.
    The half period after the offset catches the peak that AF reaches after
    the contact has already gone (its adaptation state is slow).
settled level
    Peak ``|z|`` of the steady response when the pulse's plateau feedback is
    held constant (30 s hold, last 10 s measured). For one-sided feedback this
    is the constant biased output, for two-sided feedback the amplitude of
    the held oscillation. AF and MPF share the same equilibria, so both forms
    are compared against the same target.
overshoot
    ``max |z| over the response window / settled level - 1`` (dimensionless;
    0 means the output never exceeds where the feedback is driving it).
peak ratio
    ``max |z| over the response window / A0``, with ``A0`` the free
    oscillation amplitude (half peak-to-peak of the unperturbed run).
recovery delay
    With ``A(s)`` and ``m(s)`` the half peak-to-peak and the mean of ``z``
    over the forward window ``[s, s + T0]``, the output is *normal* at ``s``
    when ``|A(s) - A0| <= tol * A0`` and ``|m(s) - m0| <= tol * A0`` (``m0``
    the free bias). The recovery delay is ``s* - offset`` for the first
    ``s* >= offset`` from which the output stays normal for half a period
    more (all ``s`` in ``[s*, s* + T0 / 2]``). If that never happens before the next
    pulse starts (or the run ends) the delay is ``nan`` (not recovered).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

import snake
from snake.analysis.signals import (
    oscillation_amplitude,
    oscillation_period,
    random_pulse_onsets,
    smooth_pulse_train,
    time_grid,
    windowed_amplitude_and_mean,
)

log = logging.getLogger(__name__)

FORMS = ("af", "mpf")


@dataclass(frozen=True)
class PulseMetrics:
    """Per-pulse response measures of one link (see the module docstring).

    Attributes
    ----------
    onsets, offsets : numpy.ndarray
        First and last time with nonzero feedback, shape (k,) [s].
    peak : numpy.ndarray
        Peak ``|z|`` in the response window, shape (k,).
    settled : numpy.ndarray
        Settled ``|z|`` level for the held plateau feedback, shape (k,).
    overshoot : numpy.ndarray
        ``peak / settled - 1``, shape (k,) [dimensionless].
    peak_ratio : numpy.ndarray
        ``peak / A0``, shape (k,) [dimensionless].
    recovery_delay : numpy.ndarray
        Time from offset to the return to the free oscillation, shape (k,)
        [s]; ``nan`` where the output did not recover.
    """

    onsets: np.ndarray
    offsets: np.ndarray
    peak: np.ndarray
    settled: np.ndarray
    overshoot: np.ndarray
    peak_ratio: np.ndarray
    recovery_delay: np.ndarray

    @property
    def n_pulses(self) -> int:
        """Number of measured pulses."""
        return int(self.onsets.size)

    @property
    def n_recovered(self) -> int:
        """Number of pulses after which the free oscillation came back."""
        return int(np.count_nonzero(np.isfinite(self.recovery_delay)))

    @property
    def mean_overshoot(self) -> float:
        """Mean overshoot over pulses [dimensionless]."""
        return float(np.mean(self.overshoot)) if self.n_pulses else float("nan")

    @property
    def mean_peak_ratio(self) -> float:
        """Mean peak ratio over pulses [dimensionless]."""
        return float(np.mean(self.peak_ratio)) if self.n_pulses else float("nan")

    @property
    def mean_recovery_delay(self) -> float:
        """Mean recovery delay over the recovered pulses [s]."""
        if self.n_recovered == 0:
            return float("nan")
        return float(np.nanmean(self.recovery_delay))


def pulse_intervals(active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end sample indices of the runs where ``active`` is True.

    Parameters
    ----------
    active : numpy.ndarray
        Boolean samples, shape (n,).

    Returns
    -------
    first, last : numpy.ndarray
        Index of the first and of the last True sample of each run, shape (k,).
    """
    m = np.concatenate(([False], np.asarray(active, dtype=bool), [False]))
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return edges[::2], edges[1::2] - 1


def settled_levels(
    p_e_hold: np.ndarray,
    p_f_hold: np.ndarray,
    *,
    feedback: str,
    u_e: float | np.ndarray,
    u_f: float | np.ndarray,
    dt: float,
    params: snake.MatsuokaParams | None = None,
    coupling: np.ndarray | None = None,
    hold: float = 30.0,
) -> np.ndarray:
    """Steady peak ``|z|`` of networks driven by constant feedback.

    Parameters
    ----------
    p_e_hold, p_f_hold : numpy.ndarray
        Held feedback, shape (k, n_links), one network per row.
    feedback : str
        ``"af"`` or ``"mpf"``.
    u_e, u_f : float or numpy.ndarray
        Constant tonic inputs, scalar or (n_links,).
    dt : float
        Step [s].
    params : snake.MatsuokaParams, optional
        Oscillator parameters (default Table I).
    coupling : numpy.ndarray, optional
        Coupling matrix, shape (n_links, n_links) (default chain coupling).
    hold : float
        Hold time [s]; the peak is taken over its last third.

    Returns
    -------
    numpy.ndarray
        Peak ``|z|`` per network and link, shape (k, n_links).
    """
    p_e_hold = np.atleast_2d(np.asarray(p_e_hold, dtype=float))
    p_f_hold = np.atleast_2d(np.asarray(p_f_hold, dtype=float))
    k, n_links = p_e_hold.shape
    batch = snake.MatsuokaBatch(k, n_links, params, feedback, coupling)
    ue = np.broadcast_to(np.asarray(u_e, dtype=float), (k, n_links))
    uf = np.broadcast_to(np.asarray(u_f, dtype=float), (k, n_links))
    n_steps = round(hold / dt)
    peak = np.zeros((k, n_links))
    for step in range(n_steps):
        z = batch.step(dt, ue, uf, p_e_hold, p_f_hold)
        if step >= 2 * n_steps // 3:
            peak = np.maximum(peak, np.abs(z))
    return peak


def recovery_delays(
    t: np.ndarray,
    z: np.ndarray,
    offsets: np.ndarray,
    horizons: np.ndarray,
    free_amplitude: float,
    free_period: float,
    free_bias: float = 0.0,
    tol: float = 0.1,
) -> np.ndarray:
    """Time after each pulse until ``z`` is back to the free oscillation.

    See the module docstring for the criterion.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s], uniform step.
    z : numpy.ndarray
        Link output, shape (n,).
    offsets : numpy.ndarray
        Pulse end times, shape (k,) [s].
    horizons : numpy.ndarray
        Latest time the recovered window may reach (next onset or end of
        run), shape (k,) [s].
    free_amplitude : float
        Free oscillation amplitude ``A0``.
    free_period : float
        Free period ``T0`` [s].
    free_bias : float
        Free oscillation mean ``m0``.
    tol : float
        Relative tolerance on amplitude and bias (fraction of ``A0``).

    Returns
    -------
    numpy.ndarray
        Delays, shape (k,) [s]; ``nan`` where not recovered.
    """
    dt = float(t[1] - t[0])
    window = max(1, round(free_period / dt))
    amp, mean = windowed_amplitude_and_mean(z, window)
    normal = (np.abs(amp - free_amplitude) <= tol * free_amplitude) & (
        np.abs(mean - free_bias) <= tol * free_amplitude
    )
    out = np.full(len(offsets), np.nan)
    for j, (off, horizon) in enumerate(zip(offsets, horizons, strict=True)):
        first = int(np.searchsorted(t, off))
        # Normal must hold for window starts in [s, s + T0 / 2], so s + 1.5 T0 <= horizon.
        hold = window // 2
        last = min(int(np.searchsorted(t, horizon)) - window - hold, normal.size - hold - 1)
        for s in range(first, last + 1):
            if normal[s : s + hold + 1].all():
                out[j] = t[s] - off
                break
    return out


def measure_pulse_responses(
    t: np.ndarray,
    z: np.ndarray,
    active: np.ndarray,
    settled: np.ndarray,
    free_amplitude: float,
    free_period: float,
    free_bias: float = 0.0,
    tol: float = 0.1,
) -> PulseMetrics:
    """Overshoot, peak ratio and recovery delay of every pulse of one link.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    z : numpy.ndarray
        Link output, shape (n,).
    active : numpy.ndarray
        True where the link receives feedback, shape (n,).
    settled : numpy.ndarray
        Settled level of each pulse (see :func:`settled_levels`), shape (k,)
        with k the number of runs of ``active``.
    free_amplitude, free_period, free_bias : float
        ``A0``, ``T0`` [s] and ``m0`` of the unperturbed output.
    tol : float
        Recovery tolerance (fraction of ``A0``).

    Returns
    -------
    PulseMetrics
    """
    first, last = pulse_intervals(active)
    settled = np.asarray(settled, dtype=float)
    if settled.shape != first.shape:
        raise ValueError(f"settled has shape {settled.shape}, expected {first.shape}")
    onsets, offsets = t[first], t[last]
    horizons = np.append(onsets[1:], t[-1])
    peak = np.empty(first.size)
    for j, (on, off) in enumerate(zip(onsets, offsets, strict=True)):
        window = (t >= on) & (t <= min(off + 0.5 * free_period, horizons[j]))
        peak[j] = np.abs(z[window]).max()
    delays = recovery_delays(t, z, offsets, horizons, free_amplitude, free_period, free_bias, tol)
    return PulseMetrics(
        onsets=onsets,
        offsets=offsets,
        peak=peak,
        settled=settled,
        overshoot=peak / settled - 1.0,
        peak_ratio=peak / free_amplitude,
        recovery_delay=delays,
    )


def plateau_values(p: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Plateau (largest-magnitude) value of ``p`` in each run of ``active``.

    Parameters
    ----------
    p : numpy.ndarray
        Feedback samples, shape (n,) or (n, m).
    active : numpy.ndarray
        Run mask, shape (n,).

    Returns
    -------
    numpy.ndarray
        Shape (k,) or (k, m): the sample where ``sum |p|`` peaks in each run.
    """
    p = np.asarray(p, dtype=float)
    first, last = pulse_intervals(active)
    mag = np.abs(p) if p.ndim == 1 else np.abs(p).sum(axis=1)
    rows = [a + int(np.argmax(mag[a : b + 1])) for a, b in zip(first, last, strict=True)]
    return p[rows]


@dataclass(frozen=True)
class Remark1Result:
    """AF versus MPF response to one contact pulse train.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    p_e, p_f : numpy.ndarray
        Feedback given to both forms, shape (n,).
    z : dict[str, numpy.ndarray]
        Output of each form (``"af"``, ``"mpf"``) and of the unperturbed
        reference (``"free"``), shape (n,).
    free_amplitude, free_period, free_bias : float
        ``A0``, ``T0`` [s] and ``m0`` of the reference.
    metrics : dict[str, PulseMetrics]
        Per-pulse measures of each form.
    tol : float
        Recovery tolerance used.
    """

    t: np.ndarray
    p_e: np.ndarray
    p_f: np.ndarray
    z: dict[str, np.ndarray]
    free_amplitude: float
    free_period: float
    free_bias: float
    metrics: dict[str, PulseMetrics] = field(default_factory=dict)
    tol: float = 0.1

    def summary(self) -> dict[str, dict[str, float]]:
        """Means per form: overshoot, peak ratio, recovery delay [s], counts."""
        return {
            form: {
                "mean_overshoot": m.mean_overshoot,
                "mean_peak_ratio": m.mean_peak_ratio,
                "mean_recovery_delay_s": m.mean_recovery_delay,
                "n_pulses": m.n_pulses,
                "n_recovered": m.n_recovered,
            }
            for form, m in self.metrics.items()
        }


def remark1_pulse_train(
    t: np.ndarray,
    seed: int = 0,
    width: float = 1.0,
    rise: float = 0.1,
    amplitude_range: tuple[float, float] = (0.4, 0.9),
    gap_range: tuple[float, float] = (11.0, 14.0),
    start: float = 6.0,
) -> np.ndarray:
    """Seeded train of ~1 s smooth contact pulses with random heights and gaps.

    The gaps (11-14 s, about three free periods) leave even the slowly
    recovering MPF form time to return to the free oscillation, so that each
    pulse is measured on its own.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    seed : int
        Random seed.
    width, rise : float
        Pulse duration and edge time [s].
    amplitude_range : tuple of float
        Range of plateau heights (normalized contact force).
    gap_range : tuple of float
        Range of quiet time between pulses [s].
    start : float
        First onset [s] (after the start-up transient).

    Returns
    -------
    numpy.ndarray
        Pulse train, shape (n,).
    """
    rng = np.random.default_rng(seed)
    onsets = random_pulse_onsets(rng, float(t[-1]), width, *gap_range, start=start)
    amps = rng.uniform(*amplitude_range, size=onsets.size)
    return smooth_pulse_train(t, onsets, width, amps, rise)


def run_remark1(
    duration: float = 60.0,
    dt: float = 0.01,
    *,
    params: snake.MatsuokaParams | None = None,
    u: float = 0.5,
    side: str = "e",
    seed: int = 0,
    tol: float = 0.1,
    transient: float = 6.0,
) -> Remark1Result:
    """Feed one contact pulse train to a primitive AF and MPF oscillator.

    Both forms are single oscillators (``n_links=1``, as the paper's
    "primitive" oscillator) with constant tonic input ``u_e = u_f = u``.

    Parameters
    ----------
    duration, dt : float
        Simulated time and step [s].
    params : snake.MatsuokaParams, optional
        Oscillator parameters (default Table I).
    u : float
        Constant tonic input on both neurons.
    side : str
        ``"e"`` (left/extensor contact), ``"f"`` (right) or ``"both"``.
    seed : int
        Seed of the pulse train.
    tol : float
        Recovery tolerance (fraction of the free amplitude).
    transient : float
        Start-up time excluded from the free reference measures [s].

    Returns
    -------
    Remark1Result
    """
    if side not in ("e", "f", "both"):
        raise ValueError(f"side must be 'e', 'f' or 'both', got {side!r}")
    t = time_grid(duration, dt)
    pulses = remark1_pulse_train(t, seed)
    p_e = pulses if side in ("e", "both") else np.zeros_like(t)
    p_f = pulses if side in ("f", "both") else np.zeros_like(t)
    n = t.size
    free = snake.MatsuokaNetwork(1, params, "none").rollout(dt, n, u, u)[:, 0]
    ref = t >= transient
    free_amplitude = oscillation_amplitude(free[ref])
    free_period = oscillation_period(t[ref], free[ref])
    free_bias = float(np.mean(free[ref]))
    active = (p_e + p_f) > 0
    z = {"free": free}
    metrics = {}
    for form in FORMS:
        z[form] = snake.MatsuokaNetwork(1, params, form).rollout(
            dt, n, u, u, p_e[:, None], p_f[:, None]
        )[:, 0]
        hold_e = plateau_values(p_e, active)[:, None]
        hold_f = plateau_values(p_f, active)[:, None]
        settled = settled_levels(hold_e, hold_f, feedback=form, u_e=u, u_f=u, dt=dt, params=params)
        metrics[form] = measure_pulse_responses(
            t, z[form], active, settled[:, 0], free_amplitude, free_period, free_bias, tol
        )
        log.debug("remark1 %s: %s", form, metrics[form])
    return Remark1Result(t, p_e, p_f, z, free_amplitude, free_period, free_bias, metrics, tol)
