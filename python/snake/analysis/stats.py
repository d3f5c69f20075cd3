"""Statistics of the evaluations: Wilson score intervals of success rates, McNemar's exact test."""

from __future__ import annotations

import math

__all__ = ["mcnemar_exact", "wilson_interval"]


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


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value of two methods run on the same trials.

    Only the discordant trials count: under the null hypothesis (both methods succeed
    equally often) each of them is the first method's with probability 1/2, so the
    p-value is the two-sided binomial tail of ``min(only_a, only_b)`` in
    ``only_a + only_b`` draws.

    Parameters
    ----------
    only_a, only_b : int
        Trials that only the first, resp. only the second method succeeded in (>= 0).

    Returns
    -------
    float
        p in (0, 1]; 1.0 when there is no discordant trial.
    """
    if only_a < 0 or only_b < 0:
        raise ValueError(f"need discordant counts >= 0, got {only_a} and {only_b}")
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / (1 << n)  # exact ints: no overflow
    return min(1.0, 2.0 * tail)
