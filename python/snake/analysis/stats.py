"""Interval estimates for the evaluations: Wilson score intervals of success rates."""

from __future__ import annotations

import math

__all__ = ["wilson_interval"]


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial success rate.

    Parameters
    ----------
    successes, trials : int
        ``0 <= successes <= trials``; ``trials >= 1``.
    z : float
        Normal quantile (1.96: a 95 % interval).

    Returns
    -------
    (low, high) : tuple of float
        Bounds in [0, 1].
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got {successes}/{trials}")
    p = successes / trials
    z2 = z * z
    centre = (p + z2 / (2 * trials)) / (1 + z2 / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials)) / (1 + z2 / trials)
    return max(0.0, centre - half), min(1.0, centre + half)
