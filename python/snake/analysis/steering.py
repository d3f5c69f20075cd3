"""How the coupled CPG turns tonic biases into link-output biases, and the steering pattern.

In the chain of coupled Matsuoka oscillators a tonic bias on one link shifts its
neighbours' outputs the other way (same-side inhibition through the coupling). The
same bias on every link therefore gives alternating link offsets, and the robot's body
takes a zig-zag mean shape instead of an arc (docs/sim.md; the numbers:
docs/history/measurements-in-docstrings.md).
:func:`bias_gain_matrix` measures the small-signal map ``mean z = G alpha`` on the compiled
network; :func:`steering_pattern` is the bias direction ``G^-1 t`` whose output shifts follow a
chosen profile ``t`` along the body, so that a steering command bends the body into an arc.
"""

from __future__ import annotations

import numpy as np

import snake

#: Control step of the measurement [s] and its length: 60 s settled after 20 s.
_DT = 0.02
_SETTLE_STEPS = 1000
_STEPS = 4000


def _mean_output(network_factory, alpha: np.ndarray, u_max: float, kf: float) -> np.ndarray:
    net = network_factory()
    u_e = u_max / (1.0 + np.exp(-alpha))
    z = np.asarray(net.rollout(_DT, _STEPS, u_e, u_max - u_e, None, None, kf))[_SETTLE_STEPS:]
    # average over whole periods of L1 (upward crossings of its own mean): a window with a
    # fractional period biases the mean by up to amplitude / (periods * pi)
    x = z[:, 0] - z[:, 0].mean()
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if len(up) >= 3:
        z = z[up[0]:up[-1]]
    return z.mean(axis=0)


def bias_gain_matrix(coupling: np.ndarray, c: float = 0.5, u_max: float = 2.0,
                     kf: float = 0.5, probe: float = 0.3) -> np.ndarray:
    """Small-signal gain of the mean link outputs on the tonic biases.

    Parameters
    ----------
    coupling : ndarray, shape (n, n)
        Coupling matrix of the network (as passed to :class:`snake.MatsuokaNetwork`).
    c : float
        Free-response input.
    u_max : float
        Tonic map ``u_e = u_max sigmoid(alpha)``, ``u_f = u_max - u_e``.
    kf : float
        Frequency ratio (the bias gains depend on it only weakly).
    probe : float
        Bias on one link at a time [-] (small: the map saturates near alpha ~ 1.5).

    Returns
    -------
    ndarray, shape (n, n)
        ``G[i, j]`` = d mean(z_i) / d alpha_j.
    """
    w = np.ascontiguousarray(np.asarray(coupling, dtype=float))
    n = w.shape[0]
    params = snake.MatsuokaParams(c=c)

    def factory():
        return snake.MatsuokaNetwork(n_links=n, params=params, feedback="none", coupling=w)

    base = _mean_output(factory, np.zeros(n), u_max, kf)
    gain = np.empty((n, n))
    for j in range(n):
        alpha = np.zeros(n)
        alpha[j] = probe
        gain[:, j] = (_mean_output(factory, alpha, u_max, kf) - base) / probe
    return gain


#: Mean-output profile of a steering command, head to tail: the front links bend fully, L3
#: half, the tail link not. Measured open loop (``snake envelope``, K_f 0.5, nominal
#: physics): this profile turns on a 0.25 m circle at 0.10 m/s where the uniform profile
#: (1, 1, 1, 1) gives 0.57 m: the wheeled body follows its head, and a bent tail link only
#: drags the tail sideways.
STEERING_PROFILE = (1.0, 1.0, 0.5, 0.0)


def steering_pattern(coupling: np.ndarray, profile=STEERING_PROFILE, **kwargs) -> np.ndarray:
    """Unit-peak bias direction whose mean link outputs follow ``profile``.

    ``g = G^-1 t / max|G^-1 t|`` with ``G`` from :func:`bias_gain_matrix` (same keyword
    arguments) and ``t`` the profile. A steering command ``s`` then sets ``alpha = s g``.

    Parameters
    ----------
    coupling : ndarray, shape (n, n)
    profile : sequence of float, length n
        Wanted mean-output shift per link (relative).

    Returns
    -------
    ndarray, shape (n,)
    """
    gain = bias_gain_matrix(coupling, **kwargs)
    t = np.asarray(profile, dtype=float)
    if t.shape != (gain.shape[0],) or not np.any(t):
        raise ValueError(f"profile must be {gain.shape[0]} values, not all 0, got {profile!r}")
    g = np.linalg.solve(gain, t)
    return g / np.max(np.abs(g))
