"""The actuation half of one control step, shared by the envs and the robot host.

One step, in order (paper Sec. II; the same code runs in :class:`snake.envs.base.SnakeEnv`
and in the host loop :mod:`snake.hw.loop`):

1. tonic action ``a`` in [-1, 1] per link -> ``alpha = alpha_scale a`` ->
   ``u_e = u_max sigmoid(alpha)``, ``u_f = u_max - u_e`` (:func:`tonic_inputs`); the
   frequency-oscillation constraint (FOC) then bounds the per-link bias by
   ``|u_e - u_f| <= u_max tanh(alpha_scale / 2)`` (:func:`foc_bound`);
2. sensory feedback ``p`` (reflex or R2's decoder, in [0, 1]) -> ``feedback_gain p``;
3. one Matsuoka network step of the compiled core (head-leading coupling,
   :func:`snake.head_leading_coupling`) -> ``z`` -> actuation ``psi = a_psi z``;
4. on the robot: ``psi`` -> signed valve duty ``round(DUTY_MAX clip(psi / psi_full, -1, 1))``
   per-mille, + = left chamber (:func:`psi_to_duty`); the simulated chambers take the same
   ``psi`` (``snake.sim.pneumatics``: duty ``min(1, |psi| / psi_full)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake._core import (
    NUM_LINKS,
    MatsuokaNetwork,
    MatsuokaParams,
    default_coupling,
    head_leading_coupling,
)

__all__ = [
    "COUPLINGS",
    "DUTY_MAX",
    "FEEDBACK_FORMS",
    "ActuationConfig",
    "Actuator",
    "coupling_matrix",
    "duty_to_psi",
    "foc_bound",
    "psi_to_duty",
    "tonic_inputs",
]

#: Inter-oscillator couplings: head-leading (head-to-tail wave, forward serpentine motion)
#: or the core's default chain (tail-to-head wave; the one-way wheels block it).
COUPLINGS = ("head_leading", "core")
#: Feedback forms of the Matsuoka network.
FEEDBACK_FORMS = ("af", "mpf", "none")
#: Full valve duty [per-mille] (``VALVE_CMD`` range, ``firmware/common``; checked against
#: :data:`snake.hw.protocol.DUTY_MAX` by the tests).
DUTY_MAX = 1000
#: ``|psi|`` at which the valves reach 100 % duty: 75 % of the free CPG peak (psi ~ 0.8), so
#: a tonic bias shifts the mean chamber pressure (identified, docs/sim.md). The one value;
#: the simulator's pneumatics take it as their default.
PSI_FULL = 0.6


def coupling_matrix(coupling: str, params: MatsuokaParams, n_links: int = NUM_LINKS) -> np.ndarray:
    """Coupling matrix W (n_links, n_links) of ``coupling`` (one of :data:`COUPLINGS`)."""
    if coupling == "head_leading":
        return np.asarray(head_leading_coupling(n_links, params))
    if coupling == "core":
        return np.asarray(default_coupling(n_links, params))
    raise ValueError(f"coupling must be one of {COUPLINGS}, got {coupling!r}")


def tonic_inputs(action: np.ndarray, alpha_scale: float, u_max: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Tonic inputs ``(u_e, u_f)`` (4,) each of a tonic action in [-1, 1] (4,).

    ``alpha = alpha_scale clip(action, -1, 1)``, ``u_e = u_max sigmoid(alpha)``,
    ``u_f = u_max - u_e``.
    """
    alpha = alpha_scale * np.clip(np.asarray(action, float), -1.0, 1.0)
    u_e = u_max / (1.0 + np.exp(-alpha))
    return u_e, u_max - u_e


def foc_bound(alpha_scale: float, u_max: float) -> float:
    """Largest per-link bias ``|u_e - u_f|`` of the tonic map: ``u_max tanh(alpha_scale / 2)``."""
    return float(u_max * np.tanh(0.5 * alpha_scale))


def psi_to_duty(psi: np.ndarray, psi_full: float) -> np.ndarray:
    """Signed valve duty (4,) int per-mille of the actuation ``psi`` (4,); + = left chamber."""
    return np.rint(DUTY_MAX * np.clip(np.asarray(psi, float) / psi_full, -1.0, 1.0)).astype(int)


def duty_to_psi(duty: np.ndarray, psi_full: float) -> np.ndarray:
    """Actuation ``psi`` (4,) that a valve duty (4,) per-mille applies to the chambers."""
    return np.asarray(duty, float) / DUTY_MAX * psi_full


@dataclass(frozen=True)
class ActuationConfig:
    """Settings of the actuation pipeline (defaults: the paper's map with ``EnvConfig``'s values).

    Attributes
    ----------
    feedback : {"af", "mpf", "none"}
        Feedback form of the Matsuoka network.
    coupling : {"head_leading", "core"}
        See :data:`COUPLINGS`.
    c : float
        Free-response tonic input of the CPG.
    u_max : float
        Tonic input scale: ``u_e + u_f = u_max``.
    alpha_scale : float
        ``alpha = alpha_scale * action``.
    feedback_gain : float
        The network receives ``feedback_gain * p``.
    psi_full : float
        ``|psi|`` giving 100 % valve duty (``snake.sim.PneumaticParams.psi_full``).
    """

    feedback: str = "af"
    coupling: str = "head_leading"
    c: float = 0.5
    u_max: float = 2.0
    alpha_scale: float = 4.0
    feedback_gain: float = 1.0
    psi_full: float = PSI_FULL

    def __post_init__(self) -> None:
        if self.feedback not in FEEDBACK_FORMS:
            raise ValueError(f"feedback must be one of {FEEDBACK_FORMS}, got {self.feedback!r}")
        if self.coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {self.coupling!r}")
        for name in ("u_max", "alpha_scale", "psi_full"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        if not (np.isfinite(self.feedback_gain) and self.feedback_gain >= 0):
            raise ValueError(f"feedback_gain must be finite and >= 0, got {self.feedback_gain}")


class Actuator:
    """Tonic action + K_f + feedback p -> one CPG step -> actuation psi (and valve duty).

    Parameters
    ----------
    config : ActuationConfig, optional
    """

    def __init__(self, config: ActuationConfig | None = None) -> None:
        self.config = cfg = config or ActuationConfig()
        params = MatsuokaParams(c=cfg.c)
        self.a_psi = params.a_psi
        self.cpg = MatsuokaNetwork(n_links=NUM_LINKS, params=params, feedback=cfg.feedback,
                                   coupling=coupling_matrix(cfg.coupling, params))
        self._zero_p = np.zeros(NUM_LINKS)
        self.z = np.zeros(NUM_LINKS)
        #: Tonic inputs (4,) of the last step (for viewers and logs).
        self.u_e = self.u_f = np.zeros(NUM_LINKS)

    def reset(self) -> None:
        """CPG back to its initial state."""
        self.cpg.reset()
        self.z = np.zeros(NUM_LINKS)
        self.u_e = self.u_f = np.zeros(NUM_LINKS)

    def step(self, dt: float, action: np.ndarray, kf: float, p_e: np.ndarray | None = None,
             p_f: np.ndarray | None = None) -> np.ndarray:
        """One step of ``dt`` [s]; returns ``psi`` (4,) (``z`` is kept in :attr:`z`).

        Parameters
        ----------
        dt : float
            Control period [s].
        action : numpy.ndarray, shape (4,)
            Tonic action in [-1, 1] (clipped).
        kf : float
            CPG frequency ratio K_f.
        p_e, p_f : numpy.ndarray, shape (4,), optional
            Sensory feedback in [0, 1] before :attr:`ActuationConfig.feedback_gain`; None = 0.
        """
        cfg = self.config
        u_e, u_f = tonic_inputs(action, cfg.alpha_scale, cfg.u_max)
        self.u_e, self.u_f = u_e, u_f
        gain = cfg.feedback_gain
        # explicit zeros rather than None: one code path into the core
        p_e = self._zero_p if p_e is None else gain * np.asarray(p_e, float)
        p_f = self._zero_p if p_f is None else gain * np.asarray(p_f, float)
        self.z = np.asarray(self.cpg.step(dt, u_e, u_f, p_e, p_f, float(kf)), float)
        return self.a_psi * self.z

    def duty(self, psi: np.ndarray) -> np.ndarray:
        """Valve duty (4,) int per-mille of ``psi`` (:func:`psi_to_duty`)."""
        return psi_to_duty(psi, self.config.psi_full)
