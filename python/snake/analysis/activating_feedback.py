"""Appendix B: why AF feedback must inhibit, not activate, the adaptation state.

In the AF form the feedback enters ``K_f tau_a dy/dt = z - y - p``, i.e. it
*inhibits* the adaptation state. The paper's Appendix B argues that the
opposite sign (``+ p``, "activating") drives the membrane potential
consistently negative during a contact, so both neurons fall silent and the
oscillator stalls, the more so when the oscillation is slow (jammed robot,
large ``K_f``). The C++ core implements the inhibiting form only; the
activating form is obtained exactly by passing ``-p``.

Measures
--------
silent
    Both neurons off: ``x_e <= 0`` and ``x_f <= 0`` (then ``z_e = z_f = 0``).
stall time
    Length of the longest silent run that overlaps the contact interval
    (samples where the contact pulse is nonzero) [s]. The free oscillation
    with ``c = 0.5`` has short silent phases of its own near each switch; the
    stall time of the unperturbed run over the same interval is reported as
    the baseline.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

import snake
from snake.analysis.signals import oscillation_period, smooth_pulse_train, time_grid

log = logging.getLogger(__name__)

VARIANTS = ("free", "inhibiting", "activating")


@dataclass(frozen=True)
class StallResult:
    """Response of a primitive AF oscillator to one contact pulse.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times, shape (n,) [s].
    contact : numpy.ndarray
        Contact pulse (before any sign flip), shape (n,).
    sides : str
        ``"both"`` (``p_e = p_f = contact``) or ``"e"`` (``p_e = contact``).
    kf : float
        Frequency ratio ``K_f`` (> 1 slows the oscillation).
    z : dict[str, numpy.ndarray]
        Output per variant (``"free"``, ``"inhibiting"``, ``"activating"``),
        shape (n,).
    silent : dict[str, numpy.ndarray]
        Both-neurons-silent mask per variant, shape (n,).
    stall_time : dict[str, float]
        Longest silent run overlapping the contact, per variant [s].
    contact_mean_z : dict[str, float]
        Mean of ``z`` during the contact, per variant.
    free_period : float
        Period of the free oscillation at this ``K_f`` [s].
    """

    t: np.ndarray
    contact: np.ndarray
    sides: str
    kf: float
    z: dict[str, np.ndarray]
    silent: dict[str, np.ndarray]
    stall_time: dict[str, float]
    contact_mean_z: dict[str, float]
    free_period: float


def _stall_time(silent: np.ndarray, in_contact: np.ndarray, dt: float) -> float:
    """Longest run of ``silent`` that shares a sample with ``in_contact`` [s]."""
    m = np.concatenate(([False], silent, [False]))
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    best = 0
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        if in_contact[start:end].any():
            best = max(best, end - start)
    return float(best * dt)


def run_activating_feedback(
    sides: str = "both",
    *,
    kf: float = 2.5,
    duration: float = 50.0,
    dt: float = 0.01,
    onset: float = 20.0,
    width: float = 6.0,
    amplitude: float = 1.0,
    u: float = 0.5,
    params: snake.MatsuokaParams | None = None,
) -> StallResult:
    """Compare inhibiting and activating AF feedback under the same contact.

    Parameters
    ----------
    sides : str
        ``"both"``: contact on both sides (``p_e = p_f``), which silences the
        activating oscillator completely; ``"e"``: one-sided contact.
    kf : float
        Frequency ratio ``K_f``; the default 2.5 gives a ~9 s period, the slow
        oscillation of a jammed robot.
    duration, dt : float
        Simulated time and step [s].
    onset, width : float
        Contact pulse start and duration [s] (0.1 s smooth edges).
    amplitude : float
        Contact pulse height (normalized force, 1 = saturated).
    u : float
        Constant tonic input on both neurons.
    params : snake.MatsuokaParams, optional
        Oscillator parameters (default Table I).

    Returns
    -------
    StallResult
    """
    if sides not in ("both", "e"):
        raise ValueError(f"sides must be 'both' or 'e', got {sides!r}")
    t = time_grid(duration, dt)
    contact = smooth_pulse_train(t, [onset], width, amplitude, rise=0.1)
    in_contact = contact > 0
    signs = {"free": 0.0, "inhibiting": 1.0, "activating": -1.0}
    z, silent, stall, mean_z = {}, {}, {}, {}
    for name, sign in signs.items():
        p_e = sign * contact
        p_f = p_e if sides == "both" else np.zeros_like(t)
        net = snake.MatsuokaNetwork(1, params, "af", np.zeros((1, 1)))
        zs = np.empty(t.size)
        quiet = np.empty(t.size, dtype=bool)
        for k in range(t.size):
            zs[k] = net.step(dt, u, u, p_e[k], p_f[k], kf)[0]
            state = net.state
            quiet[k] = state[0, 0] <= 0.0 and state[1, 0] <= 0.0
        z[name], silent[name] = zs, quiet
        stall[name] = _stall_time(quiet, in_contact, dt)
        mean_z[name] = float(np.mean(zs[in_contact]))
    before = t < onset
    result = StallResult(
        t=t,
        contact=contact,
        sides=sides,
        kf=kf,
        z=z,
        silent=silent,
        stall_time=stall,
        contact_mean_z=mean_z,
        free_period=oscillation_period(t[before], z["free"][before]),
    )
    log.info("appendix B (%s, kf=%.2f): stall %s", sides, kf, stall)
    return result
