"""The host's control loop: sensor frames -> contact -> observation -> policy -> CPG -> valves.

One period of :class:`HostLoop` (paper: the PC runs the controllers and the CPG at 30 Hz):

1. latest sensor frame set of the robot -> forces and contact vector N
   (:class:`snake.hw.tactile_frontend.TactileFrontEnd`);
2. observation: the camera tracker's C1 vector, or the simulator's ground truth for
   ``--robot sim`` without a camera (:mod:`snake.hw.observers`);
3. tonic action and ``K_f`` from a policy (:mod:`snake.hw.policies`);
4. sensory feedback ``p_e, p_f``: ``snake.local_reflex(N)``, R2's decoded action, or zero;
5. :class:`snake.actuation.Actuator` -- the envs' own tonic map, feedback gain and CPG step
   (``dt = 1 / rate``) -> ``psi`` -> valve duty per-mille (+ = left chamber) -> ``VALVE_CMD``.

A learned policy runs at the control period it was trained with (its settings'
``control_dt``): :class:`HostLoop` refuses another link rate unless
``allow_period_mismatch`` is set.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

import snake
from snake.actuation import ActuationConfig, Actuator
from snake.control.settings import ControllerSettings
from snake.hw import protocol as p
from snake.hw.observers import CameraObserver, SimObserver
from snake.hw.policies import Observation
from snake.hw.protocol import NUM_SENSORS
from snake.hw.recording import RunRecorder
from snake.hw.supervisor import HEAD_WATCHDOG_S, LinkSupervisor
from snake.hw.tactile_frontend import TactileFrontEnd

log = logging.getLogger(__name__)

__all__ = ["REFLEXES", "CpgDriver", "HostLoop", "RunStats", "check_period"]

#: Sources of the sensory feedback p: the local reflex of N, zero, or given per step (R2).
REFLEXES = ("local", "none", "regulator")


class CpgDriver:
    """Tonic action + feedback -> :class:`snake.actuation.Actuator` -> valve duty [per-mille].

    Parameters
    ----------
    config : snake.actuation.ActuationConfig, optional
        Feedback form, coupling, tonic map, feedback gain, ``psi_full`` (defaults: the envs').
    reflex : {"local", "none", "regulator"}
        Source of ``p_e, p_f``: ``snake.local_reflex(N)``, zero, or given per step (R2).
    """

    def __init__(self, config: ActuationConfig | None = None, reflex: str = "local") -> None:
        if reflex not in REFLEXES:
            raise ValueError(f"reflex must be one of {REFLEXES}, got {reflex!r}")
        self.actuator = Actuator(config)
        self.reflex = reflex
        self.z = np.zeros(snake.NUM_LINKS)

    @property
    def config(self) -> ActuationConfig:
        """The actuator's settings."""
        return self.actuator.config

    def step(self, dt: float, alpha: np.ndarray, kf: float, contact: np.ndarray,
             feedback: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """One CPG step of ``dt`` [s]; returns the duty (4,) int per-mille.

        ``feedback``: ``(p_e, p_f)`` of this step, required with ``reflex="regulator"``.
        """
        if self.reflex == "local":
            p_e, p_f = (np.asarray(v, float) for v in snake.local_reflex(contact))
        elif self.reflex == "regulator":
            if feedback is None:
                raise ValueError("reflex='regulator' needs the step's (p_e, p_f)")
            p_e, p_f = feedback
        else:
            p_e = p_f = None
        psi = self.actuator.step(dt, alpha, kf, p_e, p_f)
        self.z = self.actuator.z
        return self.actuator.duty(psi)


def check_period(settings: ControllerSettings | None, rate_hz: float,
                 allow_mismatch: bool = False) -> None:
    """Refuse to run a policy at another control period than its training one.

    Parameters
    ----------
    settings : ControllerSettings or None
        The policy's settings (None: a built-in policy, any rate).
    rate_hz : float
        The host loop's rate [Hz].
    allow_mismatch : bool
        Only log a warning.

    Raises
    ------
    ValueError
        If the periods differ by more than 1 us and ``allow_mismatch`` is False.
    """
    if settings is None:
        return
    period = 1.0 / rate_hz
    if math.isclose(period, settings.control_dt, rel_tol=0.0, abs_tol=1e-6):
        return
    msg = (f"the policy was trained at a control period of {settings.control_dt:.4f} s "
           f"({settings.rate_hz:.4g} Hz) but the loop runs at {rate_hz:.4g} Hz: its CPG and "
           f"observation rates would differ from training")
    if not allow_mismatch:
        raise ValueError(msg + f"; run at --rate {settings.rate_hz:.4g} or pass "
                               "--allow-rate-mismatch")
    log.warning("%s (allowed)", msg)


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
    drop_reasons: dict = field(default_factory=dict)  # no_reply / no_echo / stale (LinkStats)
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
    safe_steps: int = 0  # periods the supervisor sent the safe state instead of the policy's
    link: dict = field(default_factory=dict)  # snake.hw.supervisor.SupervisionStats
    stopped: str = ""  # why the run ended early ("" = it ran its duration)
    camera: dict | None = None
    sim: dict | None = None

    def lines(self) -> list[str]:
        """Human-readable summary."""
        lk = self.link
        out = [
            f"robot {self.robot}: {self.steps} steps in {self.elapsed_s:.2f} s "
            f"= {self.rate_hz:.2f} Hz, deadline misses {self.deadline_misses}",
            f"latency p50 {self.latency_p50_ms:.3f} ms, p99 {self.latency_p99_ms:.3f} ms; "
            f"replies {self.replies}, drops {self.drops} {self.drop_reasons or ''}, "
            f"bad frames {self.bad_frames} "
            f"{self.bad_by_reason or ''}",
            f"observation per step {self.obs_steps}; mean alpha {self.mean_alpha:+.3f}; "
            f"duty rms {self.duty_rms:.0f} per-mille; contact steps {self.contact_steps}, "
            f"max force {self.max_force_n:.3f} N",
            f"link: loss periods {lk.get('loss_periods', 0)} ({lk.get('lost_s', 0.0):.2f} s, "
            f"longest {lk.get('longest_loss_s', 0.0):.2f} s), "
            f"stale sensors {lk.get('stale_sensor_s', 0.0):.2f} s, "
            f"vented {lk.get('vented_s', 0.0):.2f} s, "
            f"watchdog trips {lk.get('watchdog_trips', 0)}, safe steps {self.safe_steps}",
            f"shutdown {self.shutdown}",
        ]
        if self.stopped:
            out.append(f"STOPPED: {self.stopped}")
        if self.camera is not None:
            out.append(f"camera {self.camera}")
        if self.sim is not None:
            out.append(f"sim {self.sim}")
        return out

    def as_dict(self) -> dict:
        """JSON-able dict."""
        return dataclasses.asdict(self)


class HostLoop:
    """The loop of the PC: robot link, tactile front end, observation, policy, CPG.

    Parameters
    ----------
    robot : snake.hw.robot.Robot
    policy : callable
        ``f(Observation) -> (alpha (4,), K_f)``; a learned policy's ``settings`` fix the
        control period (:func:`check_period`) and the contact threshold.
    cpg : CpgDriver, optional
    tactile : TactileFrontEnd, optional
    camera : CameraObserver, optional
        Observation source (started by :meth:`run`).
    sim_goal : sequence of 2 float, optional
        For a :class:`~snake.hw.robot.SimRobot` without camera: goal of the ground-truth
        observation [m].
    allow_period_mismatch : bool
        Run a learned policy at a link rate other than its training period (warns).
    supervisor : snake.hw.supervisor.LinkSupervisor, optional
        Link supervision (default timeouts: 0.2 s stale, 2 s loss, 1 s first reply).
    """

    def __init__(self, robot, policy, cpg: CpgDriver | None = None,
                 tactile: TactileFrontEnd | None = None, camera: CameraObserver | None = None,
                 sim_goal: Sequence[float] | None = None,
                 allow_period_mismatch: bool = False,
                 supervisor: LinkSupervisor | None = None) -> None:
        settings = getattr(policy, "settings", None)
        check_period(settings, robot.link.rate_hz, allow_period_mismatch)
        if 1.0 / robot.link.rate_hz >= HEAD_WATCHDOG_S:
            raise ValueError(f"a control rate of {robot.link.rate_hz:g} Hz is too slow: the "
                             f"head vents every chamber {HEAD_WATCHDOG_S * 1e3:.0f} ms after "
                             "a command, so run above 10 Hz")
        self.supervisor = supervisor or LinkSupervisor()
        self.robot = robot
        self.policy = policy
        self.cpg = cpg or CpgDriver()
        self.tactile = tactile or TactileFrontEnd()
        self.camera = camera
        # the envs' event-trigger threshold on the normalized readings
        self.contact_eps = (settings or ControllerSettings()).contact_eps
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

    def collect_rest(self, n_frames: int = 15) -> tuple[np.ndarray, np.ndarray]:
        """Frame sets at rest: ``n_frames`` all-vent commands at the loop rate.

        Returns the counts (k, 12, 3) and flags (k, 12) of each period by which all 12
        sensors were refreshed since the previous set (k <= n_frames; at most
        2 n_frames periods plus 1 s); the robot stays vented throughout.
        Frame sets with a FAULT before the first good one are skipped (the nodes flag
        their sensors FAULT until their first sample after boot), for at most 1 s.
        """
        robot = self.robot
        period = 1.0 / robot.link.rate_hz
        counts, flags = [], []
        # bounded: n_frames periods plus at most 1 s of boot faults or incomplete sets
        last = np.nan_to_num(robot.state.sensor_stamp, nan=-np.inf)
        for _ in range(2 * int(n_frames) + max(1, round(1.0 / period))):
            if len(counts) >= n_frames:
                break
            robot.wait_reply(robot.send(np.zeros(snake.NUM_LINKS, int)), period)
            st = robot.state
            robot.poll(max(0.0, period * 0.1))
            # a set: every sensor refreshed since the last set (on CAN they come one by one)
            if not np.all(st.sensor_stamp > last):
                continue
            last = st.sensor_stamp.copy()
            if not counts and np.any(st.sensor_flags & p.SENSOR_FLAG_FAULT):
                continue
            counts.append(st.counts.copy())
            flags.append(st.sensor_flags.copy())
        return (np.asarray(counts).reshape(-1, NUM_SENSORS, 3),
                np.asarray(flags).reshape(-1, NUM_SENSORS))

    def tare(self, n_frames: int = 15) -> np.ndarray:
        """Re-zero the tactile baselines from ``n_frames`` periods at rest (vented).

        Raises :class:`snake.hw.tactile_frontend.TareError` (a ValueError) when the
        readings vary as in contact or fewer than 3 complete frame sets arrived.
        Returns the largest rest force per sensor after the re-zero [N].
        """
        counts, flags = self.collect_rest(n_frames)
        worst = self.tactile.tare(counts, flags)
        log.info("tactile baselines re-zeroed from %d frame sets at rest (max %.3f N after)",
                 len(counts), float(worst.max()))
        return worst

    def run(self, duration_s: float, record: bool = False,
            recorder: RunRecorder | None = None) -> RunStats:
        """Run for ``duration_s`` [s] (``round(duration_s * rate)`` periods), then shut down.

        The robot is always left in the safe state (all chambers vented), also on error
        or Ctrl-C. Returns the loop statistics. ``recorder`` (a
        :class:`snake.hw.recording.RunRecorder`) gets every frame and period; the caller
        closes it.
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
        if recorder is not None:
            robot.link.recorder = recorder
        t0 = time.monotonic()
        next_t = t0
        try:
            # the head node uses its first command only to sync the sequence counter: an
            # all-vent one, so that the policy's first command is applied
            robot.wait_reply(robot.send(np.zeros(snake.NUM_LINKS, int)), period)
            t0 = next_t = time.monotonic()
            for k in range(n_steps):
                now = time.monotonic()
                forces = self.tactile.forces(robot.state, now)
                left, right, contact = self.tactile.contact(forces)
                obs = self._observation(contact)
                sources[obs.source] = sources.get(obs.source, 0) + 1
                alpha, kf = self.policy(obs)
                feedback = None
                if self.cpg.reflex == "regulator":
                    feedback = self.policy.feedback(np.r_[left, right])
                    stats.regulator_steps += int(np.any(feedback[0] + feedback[1] > 0))
                duty = self.cpg.step(period, alpha, kf, contact, feedback)
                drive = self.supervisor.check(robot.state, now)
                if not drive:
                    if self.supervisor.stats.stopped:
                        log.error("stopping: %s", self.supervisor.stats.stopped)
                        break
                    duty = np.zeros(snake.NUM_LINKS, int)  # stale link: the safe state
                    stats.safe_steps += 1
                if recorder is not None:
                    sim = getattr(robot, "sim", None)
                    recorder.step(now, duty, alpha, kf, contact, forces, drive, obs.source,
                                  None if sim is None else sim.robot.state.pos)
                seq = robot.send(duty)
                robot.wait_reply(seq, 0.9 * period)
                alphas.append(float(np.mean(alpha)))
                duties.append(duty)
                stats.contact_steps += int(snake.contact_triggered(np.r_[left, right],
                                                                   self.contact_eps))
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
                while (remaining := next_t - time.monotonic()) > 0:
                    robot.poll(min(remaining, 0.005))
        finally:
            stats.elapsed_s = time.monotonic() - t0
            if self.camera is not None:
                self.camera.close()
                stats.camera = self.camera.stats()
            stats.shutdown = robot.shutdown()
            stats.link = dataclasses.asdict(self.supervisor.stats)
            stats.stopped = self.supervisor.stats.stopped
        ls = robot.stats
        lat = ls.latency_percentiles((50, 99))
        stats.rate_hz = stats.steps / stats.elapsed_s if stats.elapsed_s > 0 else float("nan")
        stats.latency_p50_ms, stats.latency_p99_ms = lat[50], lat[99]
        stats.replies = ls.replies
        stats.drops = ls.reply_timeouts + robot.link.unanswered
        stats.drop_reasons = {k: getattr(ls, k) for k in ("no_reply", "no_echo", "stale")}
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
