"""Host-side controller loop: sensor frames -> contact -> CPG -> valve duties, at 30 Hz.

One period of :class:`HostLoop` (paper: the PC runs the controllers and the CPG at 30 Hz):

1. latest sensor frame set of the robot (:class:`~snake.hw.link.RobotState`, raw MLX90393
   counts) -> uT (``counts * Mlx90393Config.sensitivity()``) -> force magnitude per sensor
   (:class:`snake.TactileModel`, one per sensor or one for all) -> ``snake.normalize_force``
   -> ``snake.contact_vector`` N (5,);
2. observation: the camera tracker's C1 vector (used only while ``ChainState.valid`` and
   fresh), or the simulator's ground truth for ``--robot sim`` without a camera;
3. tonic inputs from a policy (``alpha`` in [-1, 1] per link and ``K_f``):
   ``u_e = u_max sigmoid(alpha_scale alpha)``, ``u_f = u_max - u_e`` (as the envs);
4. sensory feedback ``p_e, p_f``: ``snake.local_reflex(N)`` or zero;
5. one ``snake.MatsuokaNetwork`` step of ``dt = 1 / rate`` (feedback form AF / MPF / none,
   head-leading coupling as the envs) -> ``psi = a_psi z``;
6. valve duty per link ``round(1000 clip(psi / psi_full, -1, 1))`` per-mille, + = left
   chamber (the sim's valve map, ``snake.sim.pneumatics``) -> ``VALVE_CMD``.

Without a tactile calibration the force model is :func:`default_tactile_model`: the
paper's polynomial (order 3) fitted to the synthetic dipole sensor
(:class:`snake.DipoleTactileSensor`, default parameters; 60 presses up to 2.5 N with
shear up to 0.3 F_z). On normal presses it reads 0.045 / 0.28 / 1.02 / 1.99 N for
0.05 / 0.3 / 1 / 2 N. It matches the sim's chips exactly and real chips only roughly:
calibrate real sensors (``snake calibrate``) and pass the model files.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

import snake
from snake.hw import protocol as p
from snake.hw.link import RobotState

log = logging.getLogger(__name__)


# ---------------------------------------------------------------------------- tactile
@functools.lru_cache(maxsize=4)
def default_tactile_model(seed: int = 0):
    """The documented default force model: fitted to the default dipole sensor.

    Parameters
    ----------
    seed : int
        Seed of the synthetic calibration run (deterministic).

    Returns
    -------
    snake.TactileModel
        Order-3 global polynomial; see the module docstring for its accuracy.
    """
    from snake.tactile import DipoleTactileSensor, TactileModel, press_sequence

    sensor = DipoleTactileSensor()
    rng = np.random.default_rng(seed)
    t, force = press_sequence(60, rng, rate_hz=100.0, fz_max=2.5, friction=0.3)
    _, field_ut = sensor.measure(t, force, rng)
    return TactileModel.fit(field_ut, force, order=3, method="poly", sensor=sensor.config)


def same_sensor_config(a, b) -> bool:
    """True when two ``Mlx90393Config`` convert counts identically (all fields but TREF)."""
    fields = ("gain_sel", "res_x", "res_y", "res_z", "hallconf", "osr", "dig_filt", "osr2",
              "burst_data_rate")
    return all(getattr(a, f) == getattr(b, f) for f in fields)


class TactileFrontEnd:
    """Raw counts of the 12 sensors -> forces [N] -> normalized signals -> contact vector.

    Parameters
    ----------
    models : TactileModel or sequence of 12 TactileModel, optional
        Force models (one for all sensors, or one per sensor in protocol order);
        :func:`default_tactile_model` when None.
    chip : snake.Mlx90393Config, optional
        Chip settings the counts are taken with: the robot's one configuration
        (``Mlx90393Config()``, firmware/common/sensor_config.h) unless given. A
        model fitted under other settings raises ValueError. A SATURATED sample
        gives the force of the clipped field: a lower bound of the true force.
    force_gain : float
        Gain ``a`` of ``snake.normalize_force`` [1/N] (envs: 4).
    max_age : float
        A sensor whose last frame is older than this [s], never seen, or flagged FAULT
        reads zero force.
    """

    def __init__(self, models=None, chip=None, force_gain: float = 4.0,
                 max_age: float = 0.5) -> None:
        if models is None:
            models = default_tactile_model()
        self.models = list(models) if isinstance(models, Sequence) else [models]
        if len(self.models) not in (1, p.NUM_SENSORS):
            raise ValueError(f"need 1 or {p.NUM_SENSORS} tactile models, got {len(self.models)}")
        if chip is None:
            chip = snake.Mlx90393Config()
        for i, m in enumerate(self.models):
            if m.sensor is not None and not same_sensor_config(m.sensor, chip):
                raise ValueError(f"tactile model {i} was fitted under {m.sensor!r}, but the "
                                 f"sensors run with {chip!r}: recalibrate")
        self.chip = chip
        self.sensitivity = np.asarray(chip.sensitivity(), float)
        self.force_gain = float(force_gain)
        self.max_age = float(max_age)
        self.faults = 0

    def forces(self, state: RobotState, now: float | None = None) -> np.ndarray:
        """Force magnitude per sensor [N], shape (12,), protocol order (left 0..5, right)."""
        now = time.monotonic() if now is None else now
        field_ut = state.counts.astype(float) * self.sensitivity
        if len(self.models) == 1:
            f = np.asarray(self.models[0].magnitude(field_ut), float)
        else:
            f = np.array([float(m.magnitude(field_ut[i])) for i, m in enumerate(self.models)])
        ok = (np.isfinite(state.sensor_stamp) & (now - state.sensor_stamp <= self.max_age)
              & ((state.sensor_flags & p.SENSOR_FLAG_FAULT) == 0))
        self.faults += int(np.count_nonzero(~ok & np.isfinite(state.sensor_stamp)))
        return np.where(ok & np.isfinite(f), f, 0.0)

    def contact(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(sigma_left (6,), sigma_right (6,), N (5,))`` of forces (12,) [N]."""
        sigma = np.asarray(snake.normalize_force(forces, self.force_gain), float)
        left, right = sigma[: p.SENSORS_PER_SIDE], sigma[p.SENSORS_PER_SIDE :]
        return left, right, np.asarray(snake.contact_vector(left, right), float)


# ---------------------------------------------------------------------------- policies
@dataclass
class Observation:
    """What a tonic policy sees at one host period.

    Attributes
    ----------
    c1 : ndarray, shape (8,) or None
        ``[rho_g, v_g, theta_g, dtheta_g/dt, kappa_1..4]`` (m, m/s, rad, rad/s, rad/m), None
        when no valid observation is available (camera invalid / stale, no camera).
    contact : ndarray, shape (5,)
        Contact vector N.
    source : str
        ``"camera"``, ``"sim"`` or ``"none"``.
    """

    c1: np.ndarray | None
    contact: np.ndarray
    source: str = "none"


class OpenLoopGait:
    """Straight serpentine gait: ``alpha = 0`` on every link, constant ``K_f``.

    Parameters
    ----------
    kf : float
        CPG frequency ratio.
    """

    def __init__(self, kf: float = 1.0) -> None:
        self.kf = float(kf)

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)``."""
        return np.zeros(p.NUM_LINKS), self.kf


class HeadingController:
    """Steer towards the goal: ``alpha_i = clip(-gain theta_g, -1, 1)``, constant ``K_f``.

    The envs' stand-in C1 (``snake.envs.tonic.HeadingTonicPolicy``): ``theta_g > 0`` (goal
    on the left) gives a negative bias (``u_f > u_e``), which turns the robot left. Without
    a valid observation it falls back to the straight gait.

    Parameters
    ----------
    gain : float
        Steering gain [1/rad].
    kf : float
        CPG frequency ratio.
    """

    def __init__(self, gain: float = 2.0, kf: float = 1.0) -> None:
        self.gain = float(gain)
        self.kf = float(kf)

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)``."""
        if obs.c1 is None or not np.isfinite(obs.c1[2]):
            return np.zeros(p.NUM_LINKS), self.kf
        a = float(np.clip(-self.gain * obs.c1[2], -1.0, 1.0))
        return np.full(p.NUM_LINKS, a), self.kf


#: K_f of the envs' options (``EnvConfig.options``): a learned policy's option index -> K_f.
KF_OPTIONS = (0.5, 0.75, 1.0, 1.25, 1.5)


class LearnedTonicPolicy:
    """A trained tonic controller of :mod:`snake.control` (C1, AF-/MPF-local, C1+).

    Builds the env observation the policy was trained on from the host's observation:
    GoalTracking's 13 values ``[c1 (8), previous tonic action (4), previous K_f]`` or the
    maze's 19 ``[..., termination probability, contact N (5)]``, and maps the chosen option
    to ``K_f`` (:data:`KF_OPTIONS`). Without a valid observation it sends the straight
    gait (``alpha = 0``, ``K_f = 1``) and the learned policy restarts its option.

    Parameters
    ----------
    controller : snake.control.TonicController
        From ``snake.control.load_controller(method)``.
    kf_options : sequence of float
        The K_f value of each option, as in the policy's training env.
    """

    def __init__(self, controller, kf_options: Sequence[float] = KF_OPTIONS) -> None:
        self.controller = controller
        self.kf_options = tuple(kf_options)
        self.obs_dim = int(controller.policy.obs_dim)
        self.prev_alpha = np.zeros(p.NUM_LINKS)
        self.prev_kf = 1.0
        self.prev_term = 0.0
        self._active = False

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)``."""
        if obs.c1 is None:
            self._active = False
            return np.zeros(p.NUM_LINKS), 1.0
        if not self._active:
            self.controller.reset()
            self._active = True
        x = np.r_[obs.c1, self.prev_alpha, self.prev_kf]
        if self.obs_dim > x.size:
            x = np.r_[x, self.prev_term, obs.contact]
        action = self.controller.act(x)
        alpha = np.clip(np.asarray(action["tonic"], float), -1.0, 1.0)
        kf = self.kf_options[int(action["option"])]
        self.prev_alpha, self.prev_kf = alpha, kf
        self.prev_term = float(np.asarray(action.get("termination", [0.0])).ravel()[0])
        return alpha, kf


class LearnedRegulatorPolicy:
    """AF-/MPF-learning on the host: frozen C1 on the tonic inputs, R2 on ``p`` while contact fires.

    Mirrors ``snake/ContactMaze-v0`` with ``feedback_owner="regulator"``: C1 sees its 13
    values ``[c1 (8), previous tonic action (4), previous K_f]``, R2 the maze's 19
    ``[..., C1's termination probability, contact N (5)]``; R2's action reaches the CPG
    as ``snake.regulator_feedback(regulator_scale * action, ...)``: decoded, where the
    event trigger fires on the normalized readings.

    Parameters
    ----------
    controller : snake.control.controllers.LearnedRegulatorController
        From ``snake.control.load_controller("af-learning" | "mpf-learning")``.
    kf_options : sequence of float
        K_f of C1's options, as in its training env.
    contact_eps : float
        Event-trigger threshold on the norm of the normalized readings.
    regulator_scale : float
        R2 action scale before the decoder.
    trigger : {"global", "link"}
        The event trigger R2 was trained with (``EnvConfig.regulator_trigger``).
    """

    def __init__(self, controller, kf_options: Sequence[float], contact_eps: float,
                 regulator_scale: float, trigger: str = "global") -> None:
        self.controller = controller
        self.kf_options = tuple(kf_options)
        self.contact_eps = float(contact_eps)
        self.regulator_scale = float(regulator_scale)
        from snake.envs.base import REGULATOR_TRIGGERS

        if trigger not in REGULATOR_TRIGGERS:
            raise ValueError(f"trigger must be one of {REGULATOR_TRIGGERS}, got {trigger!r}")
        self.trigger = str(trigger)
        self.prev_alpha = np.zeros(p.NUM_LINKS)
        self.prev_kf = self.kf_options[len(self.kf_options) // 2]
        self.prev_term = 0.0
        self.r2_action: np.ndarray | None = None
        self._active = False

    def __call__(self, obs: Observation) -> tuple[np.ndarray, float]:
        """``(alpha (4,) in [-1, 1], K_f)`` from C1; R2's action is kept for :meth:`feedback`."""
        if obs.c1 is None:
            self._active = False
            self.r2_action = None
            return np.zeros(p.NUM_LINKS), 1.0
        if not self._active:
            self.controller.reset()
            self._active = True
        c1_obs = np.r_[obs.c1, self.prev_alpha, self.prev_kf]
        # R2 sees the previous step's action and C1's termination, as in the env
        self.r2_action = np.asarray(
            self.controller.act(np.r_[c1_obs, self.prev_term, obs.contact]), float
        )
        action, option, beta = self.controller.tonic(c1_obs)
        alpha = np.clip(np.asarray(action, float), -1.0, 1.0)
        kf = self.kf_options[int(option)]
        self.prev_alpha, self.prev_kf, self.prev_term = alpha, kf, float(beta)
        return alpha, kf

    def feedback(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p_e, p_f)`` (4,) each: R2's decoded action where contact fires, else zero.

        ``sigma``: the 12 normalized readings ``[left (6), right (6)]``.
        """
        if self.r2_action is None:
            return np.zeros(p.NUM_LINKS), np.zeros(p.NUM_LINKS)
        sigma = np.asarray(sigma, float)
        a = self.regulator_scale * np.clip(self.r2_action, -1.0, 1.0)
        p_e, p_f = snake.regulator_feedback(a, sigma[: p.SENSORS_PER_SIDE],
                                            sigma[p.SENSORS_PER_SIDE:], self.contact_eps,
                                            self.trigger)
        return np.asarray(p_e, float), np.asarray(p_f, float)


METHODS = ("heading", "open_loop")
#: snake.control methods usable here (the agent owns the tonic inputs); feedback form and
#: reflex of each (``snake.control.controllers`` table).
LEARNED_METHODS = {"c1": ("af", "none"), "af-local": ("af", "local"),
                   "mpf-local": ("mpf", "local"), "c1+": ("none", "none"),
                   "af-learning": ("af", "regulator"), "mpf-learning": ("mpf", "regulator")}


def make_policy(method: str, kf: float = 1.0) -> Callable[[Observation], tuple[np.ndarray, float]]:
    """Tonic policy by name.

    ``heading`` (:class:`HeadingController`) and ``open_loop`` (:class:`OpenLoopGait`) are
    built in; the keys of :data:`LEARNED_METHODS` load the shipped policies through
    ``snake.control.load_controller``: :class:`LearnedTonicPolicy`, or for the
    learned-regulator methods (``af-learning``, ``mpf-learning``: R2 sets ``p``)
    :class:`LearnedRegulatorPolicy`. Learned policies use the K_f options of their
    training (``snake.learning.train_tasks.C1_OPTIONS``).
    """
    if method == "heading":
        return HeadingController(kf=kf)
    if method == "open_loop":
        return OpenLoopGait(kf=kf)
    if method not in LEARNED_METHODS:
        raise ValueError(f"unknown method {method!r}: use one of "
                         f"{', '.join((*METHODS, *LEARNED_METHODS))}")
    try:
        from snake.control import load_controller
        from snake.envs.base import EnvConfig
        from snake.learning.train_tasks import C1_OPTIONS
    except ImportError as err:
        raise ValueError(f"method {method!r} needs snake.control: {err}") from err
    controller = load_controller(method)
    if LEARNED_METHODS[method][1] == "regulator":
        env = EnvConfig()
        # the trigger R2 was trained with (its policy metadata), as snake eval uses it
        return LearnedRegulatorPolicy(controller, C1_OPTIONS, env.contact_eps,
                                      env.regulator_scale, controller.trigger)
    return LearnedTonicPolicy(controller, C1_OPTIONS)


# ---------------------------------------------------------------------------- CPG
@dataclass
class CpgConfig:
    """CPG and valve-map settings (defaults: the envs' ``EnvConfig``).

    Attributes
    ----------
    feedback : {"af", "mpf", "none"}
        Feedback form of the Matsuoka network.
    reflex : {"local", "none", "regulator"}
        Source of ``p_e, p_f``: ``snake.local_reflex(N)``, zero, or given per step (R2).
    c : float
        Free-response tonic input.
    u_max : float
        Tonic scale: ``u_e + u_f = u_max``.
    alpha_scale : float
        ``alpha = alpha_scale * action``.
    coupling : {"head_leading", "core"}
        Head-leading (transpose of ``snake.default_coupling``) as the envs, or the core's.
    psi_full : float
        ``|psi|`` giving 100 % valve duty (``snake.sim.PneumaticParams.psi_full``).
    feedback_gain : float
        The network receives ``feedback_gain * (p_e, p_f)`` (``EnvConfig.feedback_gain``).
    """

    feedback: str = "af"
    reflex: str = "local"
    c: float = 0.5
    u_max: float = 2.0
    alpha_scale: float = 4.0
    coupling: str = "head_leading"
    psi_full: float = 0.5
    feedback_gain: float = 1.0

    def __post_init__(self) -> None:
        if self.feedback not in ("af", "mpf", "none"):
            raise ValueError(f"feedback must be af, mpf or none, got {self.feedback!r}")
        if self.reflex not in ("local", "none", "regulator"):
            raise ValueError(f"reflex must be local, none or regulator, got {self.reflex!r}")
        if self.coupling not in ("head_leading", "core"):
            raise ValueError(f"coupling must be head_leading or core, got {self.coupling!r}")
        if not (np.isfinite(self.feedback_gain) and self.feedback_gain >= 0):
            raise ValueError(f"feedback_gain must be finite and >= 0, got {self.feedback_gain}")


class CpgDriver:
    """Tonic inputs + feedback -> Matsuoka network -> per-link valve duty [per-mille]."""

    def __init__(self, config: CpgConfig | None = None) -> None:
        self.config = cfg = config or CpgConfig()
        params = snake.MatsuokaParams(c=cfg.c)
        self.a_psi = params.a_psi
        coupling = np.asarray(snake.default_coupling(snake.NUM_LINKS, params))
        if cfg.coupling == "head_leading":
            coupling = np.ascontiguousarray(coupling.T)
        self.cpg = snake.MatsuokaNetwork(n_links=snake.NUM_LINKS, params=params,
                                         feedback=cfg.feedback, coupling=coupling)
        self.z = np.zeros(snake.NUM_LINKS)

    def step(self, dt: float, alpha: np.ndarray, kf: float, contact: np.ndarray,
             feedback: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """One CPG step of ``dt`` [s]; returns the duty (4,) int per-mille.

        ``feedback``: ``(p_e, p_f)`` of this step, required with ``reflex="regulator"``.
        """
        cfg = self.config
        a = cfg.alpha_scale * np.clip(np.asarray(alpha, float), -1.0, 1.0)
        u_e = cfg.u_max / (1.0 + np.exp(-a))
        u_f = cfg.u_max - u_e
        if cfg.reflex == "local":
            p_e, p_f = (np.asarray(v, float) for v in snake.local_reflex(contact))
        elif cfg.reflex == "regulator":
            if feedback is None:
                raise ValueError("reflex='regulator' needs the step's (p_e, p_f)")
            p_e, p_f = feedback
        else:
            p_e = p_f = np.zeros(snake.NUM_LINKS)
        g = cfg.feedback_gain
        self.z = np.asarray(self.cpg.step(dt, u_e, u_f, g * np.asarray(p_e, float),
                                          g * np.asarray(p_f, float), float(kf)), float)
        psi = self.a_psi * self.z
        return np.rint(p.DUTY_MAX * np.clip(psi / cfg.psi_full, -1.0, 1.0)).astype(int)


# ---------------------------------------------------------------------------- observations
class SimObserver:
    """C1 observation from the simulator's ground truth, as ``snake.envs.base`` builds it.

    Parameters
    ----------
    sim : snake.sim.SnakeSimulator
    goal : sequence of 2 float
        Goal position [m].
    """

    def __init__(self, sim, goal: Sequence[float]) -> None:
        self.sim = sim
        self.goal = np.asarray(goal, float)
        self._theta: float | None = None
        self._t: float | None = None

    def observe(self) -> np.ndarray:
        """``[rho_g, v_g, theta_g, dtheta_g/dt, kappa_1..4]``; the rate is differenced."""
        robot = self.sim.robot
        head = robot.state.pos[0]
        com, com_vel = robot.com()
        to_goal = self.goal - head
        rho = float(np.hypot(*to_goal))
        hv = head - com
        heading = float(np.arctan2(hv[1], hv[0]))
        theta = _wrap(float(np.arctan2(to_goal[1], to_goal[0])) - heading)
        t = float(self.sim.time)
        rate = 0.0
        if self._theta is not None and t > self._t:
            rate = _wrap(theta - self._theta) / (t - self._t)
        self._theta, self._t = theta, t
        v_g = float(com_vel @ to_goal) / max(rho, 1e-9)
        return np.r_[rho, v_g, theta, rate, robot.curvatures()]


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


class CameraObserver:
    """Runs the tracker on camera frames in a thread, as fast as frames come.

    Parameters
    ----------
    source : int or str
        Camera index / device or a video file (played back at its own frame rate when
        ``pace`` is True).
    projector : snake.hw.tracking.FloorProjector
    layout : snake.hw.tracking.MarkerLayout
    pace : bool
        For video files: release frames at their timestamps (real-time playback); False
        processes them as fast as possible.
    max_age : float
        An observation older than this (wall clock) [s] is not used.
    max_seconds : float
        The thread stops by itself after this long [s].
    """

    def __init__(self, source, projector, layout, pace: bool = True, max_age: float = 0.5,
                 max_seconds: float = 3600.0) -> None:
        from snake.hw.tracking import CameraSource, Tracker

        self.camera = CameraSource(source)
        self.tracker = Tracker(projector, layout)
        self.pace = pace and self.camera.is_file
        self.max_age = float(max_age)
        self.max_seconds = float(max_seconds)
        self.frames = 0
        self.valid_frames = 0
        self.errors = 0
        self.proc_s = 0.0
        self.first_t: float | None = None
        self.last_t: float | None = None
        self.ended = False
        self._lock = threading.Lock()
        self._latest: tuple[float, object] | None = None  # (wall time, ChainState)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)

    def start(self) -> CameraObserver:
        """Start the capture thread."""
        self._thread.start()
        return self

    def _run(self) -> None:
        t0 = time.monotonic()
        video_t0: float | None = None
        while not self._stop.is_set() and time.monotonic() - t0 < self.max_seconds:
            frame, ts = self.camera.read()
            if frame is None:
                self.ended = True
                break
            if self.pace:
                video_t0 = ts if video_t0 is None else video_t0
                wait = (ts - video_t0) - (time.monotonic() - t0)
                if wait > 0 and self._stop.wait(wait):
                    break
            start = time.monotonic()
            try:
                res = self.tracker.process(frame, ts)
            except Exception as err:  # a broken frame must not kill the loop
                self.errors += 1
                log.debug("tracker failed on a frame: %s", err)
                continue
            now = time.monotonic()
            self.proc_s += now - start
            with self._lock:
                self.frames += 1
                self.valid_frames += int(res.state.valid)
                self._latest = (now, res.state)
                self.first_t = now if self.first_t is None else self.first_t
                self.last_t = now

    def observation(self) -> np.ndarray | None:
        """Latest C1 vector if its state is valid and fresh, else None."""
        with self._lock:
            latest = self._latest
        if latest is None:
            return None
        wall, state = latest
        if not state.valid or time.monotonic() - wall > self.max_age:
            return None
        obs = self.tracker.c1_observation(state)
        return obs if np.all(np.isfinite(obs)) else None

    def stats(self) -> dict:
        """Frames, valid frames, achieved rate [Hz] and mean processing time [ms]."""
        span = (self.last_t - self.first_t) if self.frames > 1 else float("nan")
        return {"frames": self.frames, "valid_frames": self.valid_frames,
                "rate_hz": (self.frames - 1) / span if self.frames > 1 and span > 0
                else float("nan"),
                "proc_ms": 1e3 * self.proc_s / self.frames if self.frames else float("nan"),
                "errors": self.errors, "ended": self.ended}

    def close(self) -> None:
        """Stop the thread and release the camera."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self.camera.close()


def load_camera(source, calib_path, floor_pose_path, layout_path=None, **kwargs) -> CameraObserver:
    """A :class:`CameraObserver` from the calibration files of ``docs/tracking.md``.

    Parameters
    ----------
    source : str
        Camera index (``"0"``), device path or video file.
    calib_path, floor_pose_path : path
        ``CameraCalibration.to_json`` and ``FloorProjector.to_json`` files.
    layout_path : path, optional
        ``MarkerLayout.to_json`` file (default layout otherwise).
    """
    from snake.hw.tracking import CameraCalibration, FloorProjector, MarkerLayout

    calib = CameraCalibration.from_json(calib_path)
    projector = FloorProjector.from_json(floor_pose_path, calib)
    layout = MarkerLayout.from_json(layout_path) if layout_path else MarkerLayout()
    src: int | str = int(source) if str(source).isdigit() else str(source)
    return CameraObserver(src, projector, layout, **kwargs)


# ---------------------------------------------------------------------------- loop
@dataclass
class RunStats:
    """Statistics of one :meth:`HostLoop.run` (printed by ``snake run``).

    Latency is send -> ``VALVE_STATE`` echo [ms]; drops are commands without an echo
    before the next command; bad frames are rejected frames/datagrams by reason.
    """

    robot: str
    steps: int = 0
    elapsed_s: float = 0.0
    rate_hz: float = float("nan")
    latency_p50_ms: float = float("nan")
    latency_p99_ms: float = float("nan")
    replies: int = 0
    drops: int = 0
    bad_frames: int = 0
    bad_by_reason: dict = field(default_factory=dict)
    deadline_misses: int = 0
    obs_steps: dict = field(default_factory=dict)
    mean_alpha: float = 0.0
    contact_steps: int = 0
    regulator_steps: int = 0  # steps on which R2's feedback was applied (learned regulators)
    max_force_n: float = 0.0
    duty_rms: float = 0.0
    shutdown: dict = field(default_factory=dict)
    camera: dict | None = None
    sim: dict | None = None

    def lines(self) -> list[str]:
        """Human-readable summary."""
        out = [
            f"robot {self.robot}: {self.steps} steps in {self.elapsed_s:.2f} s "
            f"= {self.rate_hz:.2f} Hz, deadline misses {self.deadline_misses}",
            f"latency p50 {self.latency_p50_ms:.3f} ms, p99 {self.latency_p99_ms:.3f} ms; "
            f"replies {self.replies}, drops {self.drops}, bad frames {self.bad_frames} "
            f"{self.bad_by_reason or ''}",
            f"observation per step {self.obs_steps}; mean alpha {self.mean_alpha:+.3f}; "
            f"duty rms {self.duty_rms:.0f} per-mille; contact steps {self.contact_steps}, "
            f"max force {self.max_force_n:.3f} N",
            f"shutdown {self.shutdown}",
        ]
        if self.camera is not None:
            out.append(f"camera {self.camera}")
        if self.sim is not None:
            out.append(f"sim {self.sim}")
        return out

    def as_dict(self) -> dict:
        """JSON-able dict."""
        import dataclasses

        return dataclasses.asdict(self)


class HostLoop:
    """The 30 Hz loop of the PC: robot link, tactile front end, observation, policy, CPG.

    Parameters
    ----------
    robot : snake.hw.robot.Robot
    policy : callable
        ``f(Observation) -> (alpha (4,), K_f)``.
    cpg : CpgDriver, optional
    tactile : TactileFrontEnd, optional
    camera : CameraObserver, optional
        Observation source (started by :meth:`run`).
    sim_goal : sequence of 2 float, optional
        For a :class:`~snake.hw.robot.SimRobot` without camera: goal of the ground-truth
        observation [m].
    """

    def __init__(self, robot, policy, cpg: CpgDriver | None = None,
                 tactile: TactileFrontEnd | None = None, camera: CameraObserver | None = None,
                 sim_goal: Sequence[float] | None = None) -> None:
        self.robot = robot
        self.policy = policy
        self.cpg = cpg or CpgDriver()
        self.tactile = tactile or TactileFrontEnd()
        self.camera = camera
        sim = getattr(robot, "sim", None)
        self.sim_observer = (SimObserver(sim, sim_goal) if camera is None and sim is not None
                             and sim_goal is not None else None)
        self.log: list[dict] = []

    def _observation(self, contact: np.ndarray) -> Observation:
        if self.camera is not None:
            c1 = self.camera.observation()
            return Observation(c1, contact, "camera" if c1 is not None else "none")
        if self.sim_observer is not None:
            return Observation(self.sim_observer.observe(), contact, "sim")
        return Observation(None, contact, "none")

    def run(self, duration_s: float, record: bool = False) -> RunStats:
        """Run for ``duration_s`` [s] (``round(duration_s * rate)`` periods), then shut down.

        The robot is always left in the safe state (all chambers vented), also on error
        or Ctrl-C. Returns the loop statistics.
        """
        robot = self.robot
        rate = robot.link.rate_hz
        period = 1.0 / rate
        n_steps = max(0, round(duration_s * rate))
        stats = RunStats(robot=robot.describe())
        com0 = robot.com() if hasattr(robot, "com") else None
        alphas, duties = [], []
        sources: dict[str, int] = {}
        if self.camera is not None:
            self.camera.start()
        t0 = time.monotonic()
        next_t = t0
        try:
            for k in range(n_steps):
                now = time.monotonic()
                forces = self.tactile.forces(robot.state, now)
                left, right, contact = self.tactile.contact(forces)
                obs = self._observation(contact)
                sources[obs.source] = sources.get(obs.source, 0) + 1
                alpha, kf = self.policy(obs)
                feedback = None
                if self.cpg.config.reflex == "regulator":
                    feedback = self.policy.feedback(np.r_[left, right])
                    stats.regulator_steps += int(np.any(feedback[0] + feedback[1] > 0))
                duty = self.cpg.step(period, alpha, kf, contact, feedback)
                seq = robot.send(duty)
                robot.wait_reply(seq, 0.9 * period)
                alphas.append(float(np.mean(alpha)))
                duties.append(duty)
                stats.contact_steps += int(np.any(np.abs(contact) > 0.05))
                stats.max_force_n = max(stats.max_force_n, float(forces.max()))
                if record:
                    self.log.append({"t": now - t0, "duty": duty.tolist(), "alpha": list(alpha),
                                     "kf": kf, "contact": contact.tolist(),
                                     "obs": None if obs.c1 is None else obs.c1.tolist(),
                                     "source": obs.source})
                stats.steps = k + 1
                next_t += period
                if time.monotonic() > next_t:
                    stats.deadline_misses += 1
                    next_t = time.monotonic()
                while (left := next_t - time.monotonic()) > 0:
                    robot.poll(min(left, 0.005))
        finally:
            stats.elapsed_s = time.monotonic() - t0
            if self.camera is not None:
                self.camera.close()
                stats.camera = self.camera.stats()
            stats.shutdown = robot.shutdown()
        ls = robot.stats
        lat = ls.latency_percentiles((50, 99))
        stats.rate_hz = stats.steps / stats.elapsed_s if stats.elapsed_s > 0 else float("nan")
        stats.latency_p50_ms, stats.latency_p99_ms = lat[50], lat[99]
        stats.replies = ls.replies
        stats.drops = ls.reply_timeouts + len(robot.link._pending)
        stats.bad_frames = ls.bad_total
        stats.bad_by_reason = dict(ls.bad)
        stats.obs_steps = sources
        stats.mean_alpha = float(np.mean(alphas)) if alphas else 0.0
        stats.duty_rms = float(np.sqrt(np.mean(np.square(duties)))) if duties else 0.0
        if com0 is not None:
            node = robot.node
            com1 = np.asarray(node.last_com, float)
            stats.sim = {"com_start": com0.tolist(), "com_end": com1.tolist(),
                         "displacement_m": float(np.hypot(*(com1 - com0))),
                         "sim_time_s": node.last_time, "accepted": node.counters["accepted"],
                         "last_command": list(node.commands[-1]) if node.commands else None,
                         "wdt_trips": node.counters["wdt_trips"]}
        return stats
