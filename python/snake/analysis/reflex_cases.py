"""Local reflex cases of the paper's "Local Reflexive Control" section.

Every contact pattern the paper enumerates for the CPG nodes L1..L4 is listed
in :data:`REFLEX_CASES` with the behaviour the text prescribes:

* Case I: feedback on one side only (only ``p_e`` or only ``p_f`` of the link
  is nonzero). In the AF network the adaptation state on that side is
  inhibited, the same-side neuron wins and the link output is held biased
  towards that side: ``z > 0`` (left/extensor chamber) for ``p_e``, ``z < 0``
  for ``p_f``.
* Case II: feedback on both sides; both adaptation states are inhibited and
  the link keeps oscillating (with a larger amplitude).

Sides follow the paper's text: L1 and L4 actuate the chamber ipsilateral to
the contact (left contact -> ``p_e``); on L2, B2 connects to the same side and
B3 to the opposite side; on L3, B3 and B4 connect to the opposite side and B5
to the same side. Bodies and links are numbered 1..5 and 1..4 as in the paper.
The contact vector has ``N_k > 0`` for a left contact on body k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import snake
from snake.analysis.signals import oscillation_amplitude, time_grid, upward_zero_crossings


@dataclass(frozen=True)
class ReflexCase:
    """One contact pattern and the reflex the paper prescribes for one link.

    Attributes
    ----------
    name : str
        Short label, e.g. ``"L2: B2 L + B3 R"``.
    link : int
        CPG node 1..4 under test.
    contacts : tuple of (int, str, float)
        ``(body 1..5, "L" | "R", normalized force magnitude)`` per touched body.
    expected_case : str
        ``"I"`` or ``"II"``.
    expected_side : str or None
        For Case I, the side receiving feedback: ``"e"`` (extensor, z > 0)
        or ``"f"`` (flexor, z < 0); ``None`` for Case II.
    """

    name: str
    link: int
    contacts: tuple[tuple[int, str, float], ...]
    expected_case: str
    expected_side: str | None

    def contact_vector(self) -> np.ndarray:
        """Contact vector N, shape (5,): ``+force`` for left, ``-force`` for right."""
        n = np.zeros(snake.NUM_BODIES)
        for body, side, force in self.contacts:
            n[body - 1] += force if side == "L" else -force
        return n


def _case(name, link, contacts, case, side=None):
    return ReflexCase(f"L{link}: {name}", link, tuple(contacts), case, side)


#: Every case the paper lists, plus mirrored and unequal-force variants.
REFLEX_CASES: tuple[ReflexCase, ...] = (
    _case("B1 L", 1, [(1, "L", 1.0)], "I", "e"),
    _case("B1 R", 1, [(1, "R", 0.7)], "I", "f"),
    _case("B2 L", 2, [(2, "L", 1.0)], "I", "e"),
    _case("B3 L", 2, [(3, "L", 1.0)], "I", "f"),
    _case("B2 L + B3 R (opposite)", 2, [(2, "L", 1.0), (3, "R", 0.6)], "I", "e"),
    _case("B2 R + B3 L (opposite)", 2, [(2, "R", 1.0), (3, "L", 1.0)], "I", "f"),
    _case("B2 L + B3 L (same)", 2, [(2, "L", 1.0), (3, "L", 1.0)], "II"),
    _case("B2 R + B3 R (same)", 2, [(2, "R", 0.8), (3, "R", 0.5)], "II"),
    _case("B3 L", 3, [(3, "L", 1.0)], "I", "f"),
    _case("B4 L", 3, [(4, "L", 1.0)], "I", "f"),
    _case("B5 L", 3, [(5, "L", 1.0)], "I", "e"),
    _case("B3 L + B4 L (same)", 3, [(3, "L", 1.0), (4, "L", 1.0)], "I", "f"),
    _case("B3 L + B5 R (opposite)", 3, [(3, "L", 1.0), (5, "R", 1.0)], "I", "f"),
    _case("B4 R + B5 L (opposite)", 3, [(4, "R", 1.0), (5, "L", 0.6)], "I", "e"),
    _case("B3 L + B4 R (opposite)", 3, [(3, "L", 1.0), (4, "R", 1.0)], "II"),
    _case("B3 L + B5 L (same)", 3, [(3, "L", 1.0), (5, "L", 1.0)], "II"),
    _case("B4 L + B5 L (same)", 3, [(4, "L", 1.0), (5, "L", 1.0)], "II"),
    _case("B3 L + B4 L + B5 R", 3, [(3, "L", 1.0), (4, "L", 1.0), (5, "R", 1.0)], "I", "f"),
    _case("B3 R + B4 R + B5 L", 3, [(3, "R", 1.0), (4, "R", 1.0), (5, "L", 1.0)], "I", "e"),
    _case("B3 L + B4 R + B5 R", 3, [(3, "L", 1.0), (4, "R", 1.0), (5, "R", 1.0)], "II"),
    _case("B3 L + B4 L + B5 L", 3, [(3, "L", 1.0), (4, "L", 1.0), (5, "L", 1.0)], "II"),
    _case("B5 L", 4, [(5, "L", 1.0)], "I", "e"),
    _case("B5 R", 4, [(5, "R", 1.0)], "I", "f"),
)


@dataclass(frozen=True)
class ReflexOutcome:
    """Reflex feedback and simulated link behaviour of one case.

    Attributes
    ----------
    case : ReflexCase
        The case.
    p_e, p_f : numpy.ndarray
        Feedback of all links from :func:`snake.local_reflex`, shape (4,).
    observed_case : str
        ``"I"`` if exactly one of the link's ``p_e``, ``p_f`` is nonzero,
        ``"II"`` if both are, ``"none"`` otherwise.
    observed_side : str or None
        ``"e"`` or ``"f"`` for Case I.
    mean_z : float
        Mean link output over the measurement window (last half of the hold).
    amplitude : float
        Half peak-to-peak of the link output over that window.
    n_cycles : int
        Upward zero crossings of the link output in that window.
    z : numpy.ndarray
        Link output over the whole hold, shape (n,).
    """

    case: ReflexCase
    p_e: np.ndarray
    p_f: np.ndarray
    observed_case: str
    observed_side: str | None
    mean_z: float
    amplitude: float
    n_cycles: int
    z: np.ndarray

    @property
    def oscillating(self) -> bool:
        """At least two oscillation cycles in the measurement window."""
        return self.n_cycles >= 2


def classify(p_e: float, p_f: float) -> tuple[str, str | None]:
    """Reflex case from one link's feedback pair.

    Returns
    -------
    case, side : str, str or None
        ``("I", "e")``, ``("I", "f")``, ``("II", None)`` or ``("none", None)``.
    """
    if p_e > 0 and p_f > 0:
        return "II", None
    if p_e > 0:
        return "I", "e"
    if p_f > 0:
        return "I", "f"
    return "none", None


def run_reflex_cases(
    cases: tuple[ReflexCase, ...] = REFLEX_CASES,
    *,
    hold: float = 30.0,
    dt: float = 0.01,
    u: float = 0.5,
    params: snake.MatsuokaParams | None = None,
) -> list[ReflexOutcome]:
    """Map each case's contacts through the local reflex and simulate the AF network.

    The 4-link AF network (default chain coupling) runs with constant tonic
    input ``u`` and the reflex feedback held constant for ``hold`` seconds;
    the link's output is measured over the last half of the hold.

    Parameters
    ----------
    cases : tuple of ReflexCase
        Cases to run (one network each, simulated as one batch).
    hold, dt : float
        Hold time and step [s].
    u : float
        Constant tonic input.
    params : snake.MatsuokaParams, optional
        Oscillator parameters (default Table I).

    Returns
    -------
    list of ReflexOutcome
        One per case, in order.
    """
    contact = np.array([c.contact_vector() for c in cases])
    p_e, p_f = snake.local_reflex(contact)
    batch = snake.MatsuokaBatch(len(cases), snake.NUM_LINKS, params, "af")
    t = time_grid(hold, dt)
    ones = np.full((len(cases), snake.NUM_LINKS), u)
    z = np.empty((t.size, len(cases), snake.NUM_LINKS))
    for n in range(t.size):
        z[n] = batch.step(dt, ones, ones, p_e, p_f)
    window = t >= 0.5 * hold
    outcomes = []
    for j, case in enumerate(cases):
        i = case.link - 1
        zi = z[:, j, i]
        observed_case, observed_side = classify(p_e[j, i], p_f[j, i])
        outcomes.append(
            ReflexOutcome(
                case=case,
                p_e=p_e[j].copy(),
                p_f=p_f[j].copy(),
                observed_case=observed_case,
                observed_side=observed_side,
                mean_z=float(np.mean(zi[window])),
                amplitude=oscillation_amplitude(zi[window]),
                n_cycles=int(upward_zero_crossings(t[window], zi[window]).size),
                z=zi,
            )
        )
    return outcomes
