"""The evaluations' statistics: Wilson intervals and McNemar's exact test."""

from __future__ import annotations

import math

import pytest

from snake.analysis.stats import mcnemar_exact, wilson_interval


def test_wilson_interval_known_values():
    # 156 / 200: the interval docs/results.md reports for C1 on the gates' test seeds
    low, high = wilson_interval(156, 200)
    assert (round(100 * low, 1), round(100 * high, 1)) == (71.8, 83.2)
    # no success: the lower bound is 0, the upper z^2 / (n + z^2) (closed form at p = 0)
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(1.959964 ** 2 / (10 + 1.959964 ** 2))
    with pytest.raises(ValueError, match="successes <= trials"):
        wilson_interval(3, 2)


def test_mcnemar_exact_is_the_two_sided_binomial_tail():
    # 0 : 5 -> 2 * (1/2)^5; a tie or no discordant trial -> 1
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32, rel=1e-12)
    assert mcnemar_exact(5, 0) == mcnemar_exact(0, 5)
    assert mcnemar_exact(5, 5) == 1.0 and mcnemar_exact(0, 0) == 1.0
    # 21 : 41, AF-local against C1 on the gates' test seeds (docs/results.md: p = 0.015)
    expected = 2 * sum(math.comb(62, i) for i in range(22)) / 2 ** 62
    assert mcnemar_exact(21, 41) == pytest.approx(expected, rel=1e-12)
    assert round(mcnemar_exact(21, 41), 3) == 0.015
    # thousands of discordant trials: exact integers, no float overflow of 2^n
    assert 0.0 <= mcnemar_exact(900, 1300) < 1e-15
    assert mcnemar_exact(1100, 1100) == 1.0
    with pytest.raises(ValueError, match=">= 0"):
        mcnemar_exact(-1, 3)
