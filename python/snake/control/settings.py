"""Controller settings: what a policy was trained with, recorded with the policy.

A learned controller only behaves as trained if it runs with the same K_f options, tonic
map, feedback gain, event trigger, control period and observation scaling. These are one
:class:`ControllerSettings`, written as the ``settings`` object of every shipped policy's
metadata JSON (``snake/policies/<name>.json``) and of every training run's
``recipe.json`` (next to its ``checkpoints/``), and read back by :func:`policy_settings`.
``snake eval``, ``snake run``, the experiments and the demo build their envs and the host
loop from the policy's settings, never from the current training recipe.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from snake.actuation import COUPLINGS, ActuationConfig
from snake.sim.simulator import SimConfig
from snake.tactile.contact_signals import CONTACT_OFF_FORCE, CONTACT_ON_FORCE

log = logging.getLogger(__name__)

__all__ = [
    "DEFAULT_C1_OBS_SCALE",
    "LEGACY_CONTROL_DT",
    "REGULATOR_ACTIONS",
    "TRIGGERS",
    "ControllerSettings",
    "policy_records",
    "policy_settings",
]

#: Values of ``trigger`` (``EnvConfig.regulator_trigger``, :func:`snake.regulator_feedback`).
TRIGGERS = ("global", "link")
#: Values of ``regulator_action`` (``EnvConfig.regulator_action``, ``mapping`` of
#: :func:`snake.regulator_feedback`).
REGULATOR_ACTIONS = ("paper", "independent")
#: R2's action scale of the paper's mapping (every policy recorded before
#: ``regulator_action`` existed was trained with it).
PAPER_REGULATOR_SCALE = 6.0
#: Control period of the policies trained before settings were recorded (50 Hz) [s].
LEGACY_CONTROL_DT = 0.02
#: Divisors of C1's 13 observation entries: rho_g [m], v_g [m/s], theta_g [rad],
#: d theta_g/dt [rad/s], 4 curvatures [rad/m] (measured std 9-23 rad/m in free
#: serpentine motion, |max| <~ 100), previous tonic action (already in [-1, 1]),
#: previous K_f (options 0.5-1.5). The maze's 19 entries add the termination
#: probability and the 5 contact entries N (normalized, |N_1| < 2, |N_2..5| < 1), divisor 1.
DEFAULT_C1_OBS_SCALE = (1.5, 0.1, 1.0, 10.0, 30.0, 30.0, 30.0, 30.0, 1.0, 1.0, 1.0, 1.0, 1.5)


@dataclass(frozen=True)
class ControllerSettings:
    """How a learned controller maps observations to actuation; travels with its policy.

    Defaults are the settings new policies are trained with (``snake train``).

    Attributes
    ----------
    control_dt : float
        Control period [s]: the env step and the host loop period (1/30 s: the robot's
        30 Hz link).
    kf_options : tuple of float
        K_f value of each option (``EnvConfig.options``). 0.5, 0.6 and 0.75: the K_f at
        which the model's free gait lies in the robot's reported speed band 0.12-0.14 m/s
        +-15 % (0.10-0.16 m/s; ``snake envelope`` speed_vs_kf, docs/controllers.md "C1's
        options"). (0.25-0.75, five options, for the C1 shipped before.)
    alpha_scale : float
        Tonic map ``alpha = alpha_scale * action`` (FOC bound ``u_max tanh(alpha_scale/2)``).
        2: along the steering pattern the CPG still oscillates at alpha 4 (``snake
        envelope``); one bias of 2 on every link stops it, so C1's actions take the pattern's
        shape from its teacher. (0.5 for the policies of the model before identification.)
    feedback_gain : float
        The CPG receives ``feedback_gain * p`` (the paper: 1). 0.2: the gain of the grid
        (0.1, 0.2, 0.5, 1) whose local reflex reaches the most validation goals in closed
        loop (``snake experiment feedback-scale``, docs/controllers.md "Feedback scale").
    trigger : {"global", "link"}
        Event trigger of R2's feedback (``EnvConfig.regulator_trigger``).
    jam_grace : float
        No jam failure before this time after reset [s] (``EnvConfig.jam_grace``).
    coupling : {"head_leading", "core"}
        CPG coupling.
    c1_obs_scale : tuple of float
        Divisors of C1's 13 observation entries (the maze's 6 extra entries use 1).
    contact_on_force, contact_off_force : float
        Contact gate of every tactile sensor before the normalization [N]
        (:class:`snake.ContactGate`, :mod:`snake.tactile.contact_signals`).
    contact_eps : float
        Event-trigger threshold on the normalized readings.
    regulator_scale : float
        R2 action scale before the decoder: ``a = regulator_scale * action``. 2 with the
        independent mapping: ``p = 1`` at action 0.5, inside the squashed Gaussian's range
        (``atanh(0.5) = 0.55``), ``p = 0`` for every action <= 0. (6 with the paper's
        mapping, the shipped R2 policies.)
    regulator_action : {"paper", "independent"}
        How R2's action becomes p (``EnvConfig.regulator_action``). ``"independent"``: 8
        actions, ``p_e, p_f = clip(a, 0, 1)`` per link, so R2 can choose no feedback, the
        reflex or a graded bend; ``"paper"``: 4 actions, ``p_e = sigmoid(a) = 1 - p_f``. A
        record without the key is the paper's (it predates the choice).
    u_max, c : float
        Tonic input scale and the CPG's free-response input.
    force_gain : float
        Gain of ``snake.normalize_force`` [1/N].
    """

    control_dt: float = 1.0 / 30.0
    kf_options: tuple[float, ...] = (0.5, 0.6, 0.75)
    alpha_scale: float = 2.0
    feedback_gain: float = 0.2
    trigger: str = "link"
    jam_grace: float = 3.0
    coupling: str = "head_leading"
    c1_obs_scale: tuple[float, ...] = DEFAULT_C1_OBS_SCALE
    contact_on_force: float = CONTACT_ON_FORCE
    contact_off_force: float = CONTACT_OFF_FORCE
    contact_eps: float = 0.05
    regulator_scale: float = 2.0
    regulator_action: str = "independent"
    u_max: float = 2.0
    c: float = 0.5
    force_gain: float = 4.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kf_options", tuple(float(k) for k in self.kf_options))
        object.__setattr__(self, "c1_obs_scale", tuple(float(k) for k in self.c1_obs_scale))
        for name in ("control_dt", "alpha_scale", "contact_eps", "regulator_scale", "u_max",
                     "force_gain"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"settings.{name} must be a finite number > 0, got {v!r}")
        if not (math.isfinite(self.contact_on_force)
                and 0 <= self.contact_off_force <= self.contact_on_force):
            raise ValueError("settings need 0 <= contact_off_force <= contact_on_force, got "
                             f"{self.contact_off_force}, {self.contact_on_force}")
        for name in ("feedback_gain", "jam_grace"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"settings.{name} must be a finite number >= 0, got {v!r}")
        if not (isinstance(self.c, int | float) and math.isfinite(self.c)):
            raise ValueError(f"settings.c must be finite, got {self.c!r}")
        if not self.kf_options or not all(math.isfinite(k) and k > 0 for k in self.kf_options):
            raise ValueError(f"settings.kf_options must be positive K_f values, "
                             f"got {self.kf_options}")
        if len(self.c1_obs_scale) != 13 or not all(math.isfinite(s) and s > 0
                                                   for s in self.c1_obs_scale):
            raise ValueError("settings.c1_obs_scale must be 13 positive divisors")
        if self.regulator_action not in REGULATOR_ACTIONS:
            raise ValueError(f"settings.regulator_action must be one of {REGULATOR_ACTIONS}, "
                             f"got {self.regulator_action!r}")
        if self.trigger not in TRIGGERS:
            raise ValueError(f"settings.trigger must be one of {TRIGGERS}, got {self.trigger!r}")
        if self.coupling not in COUPLINGS:
            raise ValueError(f"settings.coupling must be one of {COUPLINGS}, "
                             f"got {self.coupling!r}")

    # ------------------------------------------------------------ views
    @property
    def rate_hz(self) -> float:
        """Control rate ``1 / control_dt`` [Hz]."""
        return 1.0 / self.control_dt

    @property
    def initial_kf(self) -> float:
        """K_f before the first option is chosen (the middle option, as the envs start)."""
        return self.kf_options[len(self.kf_options) // 2]

    def obs_scale(self, n: int):
        """Divisors (n,) float32 of an n-entry observation (13: C1, 19: the maze)."""
        if n == 13:
            return np.asarray(self.c1_obs_scale, np.float32)
        if n == 19:
            return np.concatenate([np.asarray(self.c1_obs_scale, np.float32),
                                   np.ones(6, np.float32)])
        raise ValueError(f"no observation scale for {n} entries (13 or 19)")

    def actuation(self, feedback: str) -> ActuationConfig:
        """The :class:`snake.actuation.ActuationConfig` of these settings and a feedback form."""
        return ActuationConfig(feedback=feedback, coupling=self.coupling, c=self.c,
                               u_max=self.u_max, alpha_scale=self.alpha_scale,
                               feedback_gain=self.feedback_gain)

    def env_overrides(self) -> dict[str, Any]:
        """``EnvConfig`` fields (keyword arguments of the snake envs) of these settings."""
        return {"alpha_scale": self.alpha_scale, "options": self.kf_options,
                "jam_grace": self.jam_grace, "feedback_gain": self.feedback_gain,
                "regulator_trigger": self.trigger, "coupling": self.coupling,
                "contact_eps": self.contact_eps, "contact_on_force": self.contact_on_force,
                "contact_off_force": self.contact_off_force,
                "regulator_scale": self.regulator_scale,
                "regulator_action": self.regulator_action,
                "u_max": self.u_max, "c": self.c, "force_gain": self.force_gain,
                "sim": self.sim_config()}

    def sim_config(self) -> SimConfig:
        """The simulator's :class:`~snake.sim.simulator.SimConfig` at this control period.

        The physics step stays the simulator's default (``SimConfig().physics_dt``): the
        substeps per control step scale with the period (8 at 0.02 s give 13 at 1/30 s).
        """
        base = SimConfig()
        substeps = max(1, round(base.physics_substeps * self.control_dt / base.control_dt))
        return dataclasses.replace(base, control_dt=self.control_dt, physics_substeps=substeps)

    # ------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (the ``settings`` object of the metadata)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        d["kf_options"] = list(self.kf_options)
        d["c1_obs_scale"] = list(self.c1_obs_scale)
        return d

    @classmethod
    def from_dict(cls, data: Any) -> ControllerSettings:
        """Strict inverse of :meth:`to_dict`: unknown keys and bad values raise ValueError.

        ``control_dt``, ``kf_options``, ``alpha_scale``, ``feedback_gain`` and ``trigger`` are
        required (a policy's behaviour depends on them); other fields default, except that a
        record without ``regulator_action`` is the paper's mapping (with its action scale 6
        unless recorded): it was written before the choice existed.
        """
        if not isinstance(data, dict):
            raise ValueError(f"settings must be a JSON object, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"unknown settings keys {sorted(unknown)}")
        required = {"control_dt", "kf_options", "alpha_scale", "feedback_gain", "trigger"}
        missing = required - set(data)
        if missing:
            raise ValueError(f"settings lack {sorted(missing)}")
        for key in ("kf_options", "c1_obs_scale"):
            if key in data and not (isinstance(data[key], list | tuple)
                                    and all(isinstance(v, int | float) and not isinstance(v, bool)
                                            for v in data[key])):
                raise ValueError(f"settings.{key} must be a list of numbers")
        if "regulator_action" not in data:
            data = {"regulator_scale": PAPER_REGULATOR_SCALE, **data,
                    "regulator_action": "paper"}
        for key in names - {"kf_options", "c1_obs_scale", "trigger", "coupling",
                            "regulator_action"}:
            if key in data and (isinstance(data[key], bool)
                                or not isinstance(data[key], int | float)):
                raise ValueError(f"settings.{key} must be a number, got {data[key]!r}")
        return cls(**data)

    @classmethod
    def from_env_overrides(cls, overrides: dict, control_dt: float = LEGACY_CONTROL_DT
                           ) -> ControllerSettings:
        """Settings of a run recorded before ``settings`` existed (its ``env_overrides``).

        Fields the record lacks take the ``EnvConfig`` defaults of that time (trigger
        ``"global"``, K_f options 0.5-1.5, alpha_scale 4, feedback gain 1, no jam grace, no
        contact gate).
        """
        return cls(control_dt=control_dt,
                   kf_options=tuple(overrides.get("options", (0.5, 0.75, 1.0, 1.25, 1.5))),
                   alpha_scale=float(overrides.get("alpha_scale", 4.0)),
                   feedback_gain=float(overrides.get("feedback_gain", 1.0)),
                   trigger=str(overrides.get("regulator_trigger", "global")),
                   jam_grace=float(overrides.get("jam_grace", 0.0)),
                   coupling=str(overrides.get("coupling", "head_leading")),
                   contact_eps=float(overrides.get("contact_eps", 0.05)),
                   contact_on_force=0.0, contact_off_force=0.0,  # no gate then
                   regulator_scale=float(overrides.get("regulator_scale",
                                                       PAPER_REGULATOR_SCALE)),
                   regulator_action=str(overrides.get("regulator_action", "paper")),
                   u_max=float(overrides.get("u_max", 2.0)),
                   c=float(overrides.get("c", 0.5)),
                   force_gain=float(overrides.get("force_gain", 4.0)))


def policy_records(model_path: str | Path) -> tuple[tuple[Path, str, str | None], ...]:
    """Metadata files of a policy file, with their settings key and the key of the training
    recipe inside them (None: the file is the recipe): ``<stem>.json`` (shipped or exported),
    ``recipe.json`` of its run (a run's ``final_model.zip``) and ``../recipe.json``
    (``checkpoints/ckpt_<N>.zip``)."""
    model_path = Path(model_path)
    return ((model_path.with_suffix(".json"), "settings", "recipe"),
            (model_path.parent / "recipe.json", "settings", None),
            (model_path.parent.parent / "recipe.json", "settings", None))


def policy_settings(model_path: str | Path) -> ControllerSettings:
    """The :class:`ControllerSettings` a policy file (``.safetensors``, ``.zip``) was trained with.

    Reads the ``settings`` object of its shipped metadata (``<stem>.json``) or of its run's
    ``recipe.json`` (next to ``final_model.zip``, one folder up from
    ``checkpoints/ckpt_<N>.zip``); a record of a run
    without ``settings`` gives :meth:`ControllerSettings.from_env_overrides` of its
    ``env_overrides`` at the 50 Hz period of that time. A zip without any record gets the
    defaults, with a warning.

    Raises
    ------
    ValueError
        If a record exists but its settings are malformed.
    """
    path = Path(model_path)
    for meta, key, legacy_key in policy_records(path):
        if not meta.is_file():
            continue
        try:
            data = json.loads(meta.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ValueError(f"cannot read the policy metadata {meta}: {err}") from err
        if not isinstance(data, dict):
            raise ValueError(f"{meta}: expected a JSON object")
        if key in data:
            try:
                return ControllerSettings.from_dict(data[key])
            except (TypeError, ValueError) as err:
                raise ValueError(f"{meta}: bad settings: {err}") from err
        recipe = data.get(legacy_key, {}) if legacy_key else data
        if isinstance(recipe, dict) and isinstance(recipe.get("env_overrides"), dict):
            return ControllerSettings.from_env_overrides(recipe["env_overrides"])
    log.warning("no recorded settings for %s (no %s next to it, no recipe.json of a run): "
                "using the ControllerSettings defaults", path, path.with_suffix(".json").name)
    return ControllerSettings()
