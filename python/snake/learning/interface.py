"""Action/option interface between the PPOC learner and an environment (torch-free).

The PPO option-critic learner (:class:`snake.learning.ppoc.PPOC`) emits **one flat
``gymnasium.spaces.Box`` action per step**::

    action = [a_1, ..., a_n, o]      shape (n + 1,), dtype float32

* ``a_1 .. a_n`` -- the primitive action of the active option's intra-option policy,
  clipped by the learner to ``[low[:n], high[:n]]`` of the env's action space
  (for the C1 controller: the 4 tonic actions that :func:`snake.actuation.tonic_inputs`
  maps to tonic inputs).
* ``o`` -- the index of the active option, an exact integer stored as float
  (``0.0, 1.0, ..., n_options - 1``).

An environment that accepts options therefore declares

``action_space = option_action_space(primitive_low, primitive_high, n_options)``

i.e. a Box whose last component has ``low = 0`` and ``high = n_options - 1``. The
learner reads ``n_options`` from that last bound. Inside ``step`` the env calls
:func:`split_option_action` which rounds and clips the last entry, so random actions
drawn by ``gymnasium.utils.env_checker.check_env`` (non-integer floats) are valid too.

A flat Box (instead of a ``Dict`` or ``Tuple``) is used because SB3's ``DummyVecEnv``
and ``SubprocVecEnv`` index actions as one array per env and because it passes
``check_env`` unchanged.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

__all__ = [
    "n_options_of",
    "option_action_space",
    "primitive_space_of",
    "split_option_action",
]

def option_action_space(
    primitive_low: npt.ArrayLike, primitive_high: npt.ArrayLike, n_options: int
) -> spaces.Box:
    """Build the flat Box action space ``[primitive..., option_index]``.

    Parameters
    ----------
    primitive_low, primitive_high : array_like, shape (n,)
        Finite bounds of the primitive action (env units, e.g. ``alpha`` is unitless).
    n_options : int
        Number of options, at least 1.

    Returns
    -------
    gymnasium.spaces.Box
        Shape ``(n + 1,)``, float32; the last component spans ``[0, n_options - 1]``.
    """
    if n_options < 1:
        raise ValueError(f"n_options must be >= 1, got {n_options}")
    low = np.asarray(primitive_low, dtype=np.float32).reshape(-1)
    high = np.asarray(primitive_high, dtype=np.float32).reshape(-1)
    if low.shape != high.shape or low.size == 0:
        raise ValueError("primitive_low and primitive_high must be non-empty and of equal shape")
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
        raise ValueError("primitive bounds must be finite with low < high")
    return spaces.Box(
        low=np.append(low, np.float32(0.0)),
        high=np.append(high, np.float32(n_options - 1)),
        dtype=np.float32,
    )


def n_options_of(action_space: spaces.Space) -> int:
    """Number of options encoded in an option action space.

    Parameters
    ----------
    action_space : gymnasium.spaces.Box
        A space built like :func:`option_action_space` (1-D, at least 2 components).

    Returns
    -------
    int
        ``high[-1] + 1``.

    Raises
    ------
    ValueError
        If the space is not a 1-D Box whose last bounds are ``0`` and a non-negative integer.
    """
    if not isinstance(action_space, spaces.Box) or len(action_space.shape) != 1:
        raise ValueError(f"option action space must be a 1-D Box, got {action_space}")
    if action_space.shape[0] < 2:
        raise ValueError("option action space needs >= 1 primitive component plus the option")
    low, high = float(action_space.low[-1]), float(action_space.high[-1])
    if low != 0.0 or high < 0.0 or high != round(high):
        raise ValueError(
            "last action component must span [0, n_options - 1] with integer bounds, "
            f"got [{low}, {high}]"
        )
    return round(high) + 1


def primitive_space_of(action_space: spaces.Box) -> spaces.Box:
    """The primitive part ``[:-1]`` of an option action space.

    Parameters
    ----------
    action_space : gymnasium.spaces.Box
        Option action space, shape (n + 1,).

    Returns
    -------
    gymnasium.spaces.Box
        Shape (n,), same dtype.
    """
    n_options_of(action_space)
    return spaces.Box(
        low=action_space.low[:-1].copy(),
        high=action_space.high[:-1].copy(),
        dtype=action_space.dtype,
    )


def split_option_action(action: npt.ArrayLike, n_options: int) -> tuple[np.ndarray, int]:
    """Split a flat action into the primitive part and the option index.

    Parameters
    ----------
    action : array_like, shape (n + 1,)
        ``[a_1, ..., a_n, o]`` as emitted by the learner (or sampled by a checker).
    n_options : int
        Number of options.

    Returns
    -------
    primitive : numpy.ndarray, shape (n,)
        A float64 copy of ``action[:-1]`` (not clipped: clip to your own bounds if needed).
    option : int
        ``round(action[-1])`` clipped to ``[0, n_options - 1]``.
    """
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.size < 2:
        raise ValueError("action must hold at least one primitive component and the option")
    option = int(np.clip(np.rint(a[-1]), 0, n_options - 1))
    return a[:-1].copy(), option
