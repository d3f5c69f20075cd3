"""Tonic-input policy used when the learning agent owns only the sensory feedback (R2).

In the paper's AF-/MPF-learning schemes R2 is trained while a pre-trained,
frozen C1 sets the tonic inputs. :class:`HeadingTonicPolicy` is the default
stand-in until a trained C1 is plugged in (any callable with the same
signature): a proportional steering law on the heading error, the classic
"oscillation bias steers" rule of the CPG, with constant K_f.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class HeadingTonicPolicy:
    """a_i = clip(-gain * theta_g, -1, 1) * pattern_i, constant option.

    Attributes
    ----------
    gain : float
        Steering gain [1/rad] on the heading error theta_g (obs[2]).
    option : int
        Index of the K_f option to use.
    pattern : tuple of float, optional
        Per-link direction of the steering action (peak 1), e.g.
        :func:`snake.analysis.steering.steering_pattern`; None: the same on every link.

    Notes
    -----
    theta_g > 0 means the goal is on the robot's left; a negative bias
    (u_f > u_e) curves the links with the right chamber, which turns the robot
    left (checked by ``test_biased_tonic_turns``).
    """

    gain: float = 2.0
    option: int = 2
    pattern: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.pattern is not None:
            g = np.asarray(self.pattern, dtype=float)
            if g.shape != (4,) or not np.isfinite(g).all() or np.abs(g).max() > 1.0:
                raise ValueError(f"pattern must be 4 finite values in [-1, 1], got {self.pattern}")
            self.pattern = tuple(float(v) for v in g)

    def __call__(self, c1_obs: np.ndarray) -> tuple[np.ndarray, int, float]:
        """``(action (4,) in [-1, 1], option index, termination probability)`` for C1's obs."""
        a = float(np.clip(-self.gain * c1_obs[2], -1.0, 1.0))
        if self.pattern is None:
            return np.full(4, a), self.option, 0.0
        return a * np.asarray(self.pattern), self.option, 0.0


class GivenTonic:
    """Tonic policy whose next answer is set from outside (a batched frozen C1).

    :class:`snake.training.batched_c1.ExternalTonicChannel` calls :meth:`set` with the
    tonic action, option and termination probability computed for this env in the main
    process, then steps the env, which asks this object for exactly those values.
    """

    def __init__(self) -> None:
        self._next: tuple[np.ndarray, int, float] | None = None

    def set(self, tonic: np.ndarray, option: int, beta: float) -> None:
        """The answer of the next call: tonic (4,) in [-1, 1], option index, beta."""
        self._next = (np.asarray(tonic, dtype=float), int(option), float(beta))

    def __call__(self, c1_obs: np.ndarray) -> tuple[np.ndarray, int, float]:
        if self._next is None:
            raise RuntimeError("GivenTonic was stepped without a tonic input set for the step")
        out, self._next = self._next, None
        return out
