"""Free-response oscillation constrained (FOC) action map of the C1 controller (numpy only).

The C1 goal-tracking controller (FOC-PPOC-CPG) outputs one unbounded value ``alpha_i``
per link; it is mapped to the extensor/flexor tonic inputs of the Matsuoka CPG as

.. math::

    u_i^e = u_{max}\\,\\Big(\\tfrac12 + \\tfrac{\\rho}{2}\\tanh\\tfrac{\\alpha_i}{2}\\Big),
    \\qquad u_i^f = u_{max} - u_i^e,

with ``rho = max_bias / u_max`` in ``(0, 1]``. For ``rho = 1`` (the default) this is
exactly the published map ``u^e = u_max * sigmoid(alpha)``, ``u^f = u_max * sigmoid(-alpha)``
because ``sigmoid(x) = 1/2 + tanh(x/2)/2``.

Bounds guaranteed for every finite ``alpha`` (and ``+-inf``):

* ``u^e + u^f = u_max`` exactly (``u^f`` is computed as ``u_max - u^e``);
* ``u^e, u^f`` in ``[u_max (1 - rho)/2, u_max (1 + rho)/2]``, i.e. inside ``[0, u_max]``;
* the tonic bias ``|u^e - u^f| <= max_bias = rho * u_max``.

The free-response input ``c`` of the CPG (``snake.MatsuokaParams.c``) must be ``> 0``:
with ``c = 0`` and bounded tonic inputs the network can sit at a non-oscillating fixed
point. :class:`FocActionMap` refuses ``c <= 0``.

Measured with ``snake.MatsuokaNetwork(feedback="none")`` at the default parameters
(Table I of the paper, ``u_max = 1``, dt = 0.01 s, 40 s, amplitude = peak-to-peak of the
last 20 s): with ``c = 0.5`` every link keeps oscillating (peak-to-peak >= 0.30) for all
sampled per-link biases ``|u^e - u^f| <= 0.3``, whereas larger per-link biases (e.g.
``u^e = 0.9`` on all links, bias 0.8) stop the oscillation of some links. The unrestricted
sigmoid map therefore does *not* by itself guarantee oscillation; pass ``max_bias`` to
restrict the bias (see ``docs/learning.md`` and ``tests/python/test_foc.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["FocActionMap", "foc_tonic_inputs"]


def foc_tonic_inputs(
    alpha: npt.ArrayLike, u_max: float = 1.0, max_bias: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Map primitive actions ``alpha`` to complementary tonic inputs ``(u_e, u_f)``.

    Parameters
    ----------
    alpha : array_like, shape (...,)
        Unbounded primitive actions (dimensionless), typically shape (4,) or (n_envs, 4).
        ``+-inf`` is allowed; NaN raises.
    u_max : float, default 1.0
        Sum of the two tonic inputs (CPG input units), ``> 0``.
    max_bias : float or None, default None
        Upper bound of ``|u_e - u_f|`` in ``(0, u_max]``; ``None`` means ``u_max``
        (the plain sigmoid map).

    Returns
    -------
    u_e, u_f : numpy.ndarray, same shape as ``alpha``, float64
        Extensor (left) and flexor (right) tonic inputs with ``u_e + u_f = u_max``.
    """
    if not np.isfinite(u_max) or u_max <= 0.0:
        raise ValueError(f"u_max must be finite and > 0, got {u_max}")
    bias = u_max if max_bias is None else float(max_bias)
    if not (0.0 < bias <= u_max):
        raise ValueError(f"max_bias must be in (0, u_max={u_max}], got {max_bias}")
    a = np.asarray(alpha, dtype=np.float64)
    if np.isnan(a).any():
        raise ValueError("alpha contains NaN")
    rho = bias / u_max
    u_e = u_max * (0.5 + 0.5 * rho * np.tanh(0.5 * a))
    u_f = u_max - u_e
    return u_e, u_f


@dataclass(frozen=True)
class FocActionMap:
    """FOC action map bound to one CPG configuration.

    Parameters
    ----------
    u_max : float, default 1.0
        Sum ``u_e + u_f`` of the tonic inputs, ``> 0`` (the paper uses inputs in [0, 1]).
    c : float, default 0.5
        Free-response tonic input of the Matsuoka CPG (``MatsuokaParams.c``); must be
        ``> 0`` so the network oscillates without tonic bias.
    max_bias : float or None, default None
        Bound of ``|u_e - u_f|``; ``None`` = ``u_max`` (published sigmoid map).

    Raises
    ------
    ValueError
        If ``u_max <= 0``, ``c <= 0`` or ``max_bias`` is outside ``(0, u_max]``.
    """

    u_max: float = 1.0
    c: float = 0.5
    max_bias: float | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.c) or self.c <= 0.0:
            raise ValueError(f"free-response input c must be > 0, got {self.c}")
        # validates u_max and max_bias
        foc_tonic_inputs(np.zeros(1), self.u_max, self.max_bias)

    def __call__(self, alpha: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Map ``alpha`` (shape (...,)) to ``(u_e, u_f)``; see :func:`foc_tonic_inputs`."""
        return foc_tonic_inputs(alpha, self.u_max, self.max_bias)

    @property
    def bounds(self) -> tuple[float, float]:
        """Closed interval ``(lo, hi)`` that contains every ``u_e`` and ``u_f``."""
        bias = self.u_max if self.max_bias is None else self.max_bias
        return 0.5 * (self.u_max - bias), 0.5 * (self.u_max + bias)
