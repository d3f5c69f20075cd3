"""Input signal generators and measurement helpers for CPG output analysis.

Generators build the sensory pulse trains and square waves fed to the
Matsuoka networks; measurement helpers estimate oscillation period, amplitude,
bias and phase from sampled outputs. All times are in seconds, all signals are
sampled on a uniform grid ``t`` of step ``dt``.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def time_grid(duration: float, dt: float) -> np.ndarray:
    """Sample times of a rollout.

    ``MatsuokaNetwork.rollout`` returns the state *after* each step, so the
    k-th sample belongs to ``t = (k + 1) * dt``.

    Parameters
    ----------
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step [s], > 0.

    Returns
    -------
    numpy.ndarray
        Times, shape (n_steps,) [s], with ``n_steps = round(duration / dt)``.
    """
    if duration <= 0 or dt <= 0:
        raise ValueError(f"duration and dt must be > 0, got {duration}, {dt}")
    n_steps = round(duration / dt)
    return (np.arange(n_steps) + 1.0) * dt


def smooth_pulse_train(
    t: np.ndarray,
    onsets: np.ndarray,
    width: float | np.ndarray,
    amplitude: float | np.ndarray = 1.0,
    rise: float = 0.1,
) -> np.ndarray:
    """Train of contact pulses with raised-cosine edges.

    A pulse starting at ``onset`` rises from 0 to ``amplitude`` in ``rise``
    seconds, holds, and falls back to 0 in ``rise`` seconds, ending at
    ``onset + width``. Smooth edges mimic the normalized force of a tactile
    scale pressed against an obstacle; ``rise = 0`` gives square pulses.
    Overlapping pulses add.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    onsets : numpy.ndarray
        Pulse start times, shape (k,) [s].
    width : float or numpy.ndarray
        Total pulse duration including both edges, scalar or (k,) [s];
        must be >= 2 * rise.
    amplitude : float or numpy.ndarray
        Plateau height, scalar or (k,) [dimensionless].
    rise : float
        Edge duration [s], >= 0.

    Returns
    -------
    numpy.ndarray
        Pulse train, shape (n,).
    """
    t = np.asarray(t, dtype=float)
    onsets = np.atleast_1d(np.asarray(onsets, dtype=float))
    widths = np.broadcast_to(np.asarray(width, dtype=float), onsets.shape)
    amps = np.broadcast_to(np.asarray(amplitude, dtype=float), onsets.shape)
    if rise < 0 or np.any(widths < 2 * rise):
        raise ValueError("need rise >= 0 and width >= 2 * rise")
    out = np.zeros_like(t)
    for onset, w, amp in zip(onsets, widths, amps, strict=True):
        s = t - onset
        if rise > 0:
            up = 0.5 - 0.5 * np.cos(np.pi * np.clip(s / rise, 0.0, 1.0))
            down = 0.5 - 0.5 * np.cos(np.pi * np.clip((w - s) / rise, 0.0, 1.0))
            shape = np.minimum(up, down)
        else:
            shape = ((s >= 0) & (s < w)).astype(float)
        out += amp * shape
    return out


def random_pulse_onsets(
    rng: np.random.Generator,
    duration: float,
    width: float,
    min_gap: float,
    max_gap: float,
    start: float,
) -> np.ndarray:
    """Random, non-overlapping pulse start times.

    The first pulse starts at ``start``; each gap between the end of one pulse
    and the start of the next is uniform in ``[min_gap, max_gap]``. Pulses
    that would not end before ``duration`` are dropped.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random source.
    duration : float
        Length of the signal [s].
    width : float
        Pulse duration [s].
    min_gap, max_gap : float
        Bounds of the quiet time between pulses [s], 0 < min_gap <= max_gap.
    start : float
        Onset of the first pulse [s].

    Returns
    -------
    numpy.ndarray
        Onsets, shape (k,) [s], increasing.
    """
    if not 0 < min_gap <= max_gap:
        raise ValueError(f"need 0 < min_gap <= max_gap, got {min_gap}, {max_gap}")
    onsets = []
    onset = start
    while onset + width <= duration:
        onsets.append(onset)
        onset += width + rng.uniform(min_gap, max_gap)
    return np.asarray(onsets, dtype=float)


def square_wave(phase: np.ndarray, duty: float | np.ndarray, centre: float | np.ndarray = 0.25):
    """Unit square wave of a given duty cycle, as a function of cycle phase.

    Parameters
    ----------
    phase : numpy.ndarray
        Phase in cycles (1.0 = one period), any shape.
    duty : float or numpy.ndarray
        Fraction of the period the wave is high, in [0, 1], broadcast with
        ``phase``.
    centre : float or numpy.ndarray
        Phase (cycles) at the middle of the high part, broadcast with ``phase``.

    Returns
    -------
    numpy.ndarray
        1.0 where high, 0.0 elsewhere, broadcast shape.
    """
    dist = np.abs((np.asarray(phase) - centre + 0.5) % 1.0 - 0.5)
    return (dist < 0.5 * np.asarray(duty)).astype(float)


def upward_zero_crossings(t: np.ndarray, z: np.ndarray, level: float = 0.0) -> np.ndarray:
    """Times at which ``z`` crosses ``level`` upwards, linearly interpolated.

    A crossing is counted between samples k and k+1 when ``z[k] < level`` and
    ``z[k+1] >= level``.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    z : numpy.ndarray
        Signal, shape (n,).
    level : float
        Crossing level.

    Returns
    -------
    numpy.ndarray
        Crossing times, shape (k,) [s].
    """
    z = np.asarray(z, dtype=float) - level
    k = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    frac = -z[k] / (z[k + 1] - z[k])
    return t[k] + frac * (t[k + 1] - t[k])


def oscillation_period(t: np.ndarray, z: np.ndarray) -> float:
    """Oscillation period as the median spacing of upward zero crossings.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    z : numpy.ndarray
        Signal, shape (n,).

    Returns
    -------
    float
        Period [s]; ``nan`` with fewer than two crossings (no oscillation).
    """
    ups = upward_zero_crossings(t, z)
    return float(np.median(np.diff(ups))) if ups.size >= 2 else float("nan")


def oscillation_amplitude(z: np.ndarray) -> float:
    """Half the peak-to-peak excursion of ``z``, shape (n,) -> float."""
    z = np.asarray(z, dtype=float)
    return 0.5 * float(z.max() - z.min())


def whole_period_window(t: np.ndarray, z: np.ndarray, t_min: float = 0.0) -> np.ndarray:
    """Boolean mask of the samples between the first and last upward zero crossing.

    Averages over this window cover an integer number of oscillation periods,
    so the fundamental and its harmonics cancel and only the bias remains.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    z : numpy.ndarray
        Signal whose zero crossings delimit the periods, shape (n,).
    t_min : float
        Ignore crossings before this time (transient) [s].

    Returns
    -------
    numpy.ndarray
        Mask, shape (n,); all False when fewer than two crossings follow ``t_min``.
    """
    ups = upward_zero_crossings(t, z)
    ups = ups[ups >= t_min]
    if ups.size < 2:
        return np.zeros(t.shape, dtype=bool)
    return (t >= ups[0]) & (t < ups[-1])


def windowed_amplitude_and_mean(z: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Half peak-to-peak and mean of ``z`` over forward windows.

    Parameters
    ----------
    z : numpy.ndarray
        Signal, shape (n,).
    window : int
        Window length in samples (one oscillation period in practice), 1 <= window <= n.

    Returns
    -------
    amplitude, mean : numpy.ndarray
        Both shape (n - window + 1,); entry k covers samples ``k .. k + window - 1``.
    """
    view = sliding_window_view(np.asarray(z, dtype=float), window)
    return 0.5 * (view.max(axis=1) - view.min(axis=1)), view.mean(axis=1)


def fundamental_amplitude(t: np.ndarray, signal: np.ndarray, period: float) -> float:
    """Amplitude of the first Fourier harmonic of ``signal`` at ``period``.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times covering whole periods, shape (n,) [s].
    signal : numpy.ndarray
        Samples, shape (n,).
    period : float
        Fundamental period [s].

    Returns
    -------
    float
        ``|2/n * sum(signal * exp(-i w t))|``, in the units of ``signal``.
    """
    w = 2.0 * np.pi / period
    coeff = 2.0 * np.mean(np.asarray(signal) * np.exp(-1j * w * np.asarray(t)))
    return float(np.abs(coeff))
