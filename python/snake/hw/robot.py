"""The robot as the host loop sees it: the real robot over a link, or the PyBullet sim.

:class:`Robot` is what :mod:`snake.hw.loop` drives: send per-link valve duties, receive
the latest sensor frame set (:class:`~snake.hw.link.RobotState`), close in the safe state.
Every implementation goes through a :class:`~snake.hw.link.RobotLink`, i.e. through the
wire protocol of ``firmware/common/protocol.h``:

* :class:`LinkRobot` -- the real robot (or the firmware simulator) at ``udp://HOST:PORT``
  or ``can://INTERFACE/CHANNEL``;
* :class:`SimRobot` -- the PyBullet simulation (:class:`snake.sim.SnakeSimulator`) behind
  the same protocol. Its robot side, :class:`SimRobotNode`, receives UDP datagram *bytes*,
  decodes the valve-command frames with :mod:`snake.hw.protocol`, follows the head node's
  rules (sequence sync, 100 ms watchdog, ESTOP, safe state; ``firmware/head_node``), steps
  the physics, and encodes the tactile readings as MLX90393 raw-count ``SENSOR_DATA``
  frames through :class:`snake.tactile.DipoleTactileSensor` (force -> magnet displacement
  -> field -> chip words), exactly as the real chips report them. The host code path is
  therefore identical for sim and robot: any controller runs unchanged on both.

Duty <-> actuation: duty ``d`` per-mille (+ = left chamber) is applied to the simulated
chambers as ``psi = d / 1000 * psi_full`` (``snake.sim.pneumatics``), so the valve duty the
sim applies is exactly ``|d| / 1000``.

Sim modes: ``"lockstep"`` advances the physics by one control period (1/30 s) for every
accepted valve command (deterministic, independent of host scheduling); ``"realtime"``
advances it to the wall clock in whole periods whenever the transport is used. The head's
watchdog and idle reports always run on the wall clock (they guard host silence).
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import logging
import time
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from snake.actuation import duty_to_psi
from snake.hw import fwsim, secoc
from snake.hw import protocol as p
from snake.hw.link import LinkError, LinkStats, RobotLink, RobotState, open_link

log = logging.getLogger(__name__)

#: Head-node watchdog: no valid valve command for this long -> safe state [s] (SNK_WATCHDOG_MS).
WATCHDOG_S = 0.100
#: Head-node report period without commands [s] (SNK_IDLE_REPORT_MS).
IDLE_REPORT_S = 0.100
#: Host-loop period of the paper's hardware set-up [s] (30 Hz).
DEFAULT_PERIOD_S = 1.0 / 30.0


class Robot(ABC):
    """What the host loop drives: valve duties out, sensor frame sets in.

    Attributes
    ----------
    link : RobotLink
        The protocol endpoint (sequence numbers, decoding, statistics).
    """

    link: RobotLink

    @property
    def state(self) -> RobotState:
        """Latest robot state (raw counts, applied duty, head flags)."""
        return self.link.state

    @property
    def stats(self) -> LinkStats:
        """Link counters and latency samples."""
        return self.link.stats

    def send(self, duty: Sequence[int] | np.ndarray) -> int:
        """Send one valve command; ``duty`` per link in per-mille (+ left). Returns its seq."""
        return self.link.send_command(duty)

    def wait_reply(self, seq: int, timeout: float) -> bool:
        """Receive until the echo of command ``seq`` arrived or ``timeout`` [s] passed."""
        deadline = time.monotonic() + max(timeout, 0.0)
        while self.link.awaiting(seq):
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.link.poll(min(left, 0.005))
        return True

    def poll(self, timeout: float = 0.0) -> int:
        """Receive for up to ``timeout`` [s]; returns the number of valid frames."""
        return self.link.poll(timeout)

    def shutdown(self, observe_s: float = 0.5) -> dict[str, bool]:
        """Vent every chamber, then listen for the head's safe state; close the link.

        Sends the all-vent command three times, then stays silent and receives for up
        to ``observe_s`` [s] until the head reports ``STATUS_SAFE`` (its watchdog
        trips 100 ms after the last command and latches the safe state).

        Returns
        -------
        dict
            ``{"safe": head reported SAFE, "watchdog": head reported WDT_TRIPPED,
            "vented": head applied all-zero duty}``.
        """
        link = self.link
        try:
            for _ in range(3):
                link.send_command(np.zeros(p.NUM_LINKS, int))
                link.poll(0.005)
        except LinkError as err:  # the head's watchdog vents by itself 100 ms after the last
            log.error("could not send the safe state: %s", err)
        end = time.monotonic() + observe_s
        while time.monotonic() < end and not link.state.safe:
            link.poll(0.01)
        st = link.state
        out = {"safe": bool(st.safe),
               "watchdog": bool(st.head_flags & p.STATUS_WDT_TRIPPED),
               "vented": bool(np.all(st.applied_duty == 0))}
        link.close(safe_repeats=0)
        return out

    def close(self) -> None:
        """Close the link (sends the all-vent command if not already shut down)."""
        self.link.close()

    @abstractmethod
    def describe(self) -> str:
        """Human-readable name of the robot."""

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LinkRobot(Robot):
    """The real robot (or the firmware simulator) through :func:`snake.hw.link.open_link`.

    Parameters
    ----------
    url : str
        ``udp://HOST[:PORT]`` or ``can://INTERFACE/CHANNEL``.
    rate_hz : float
        Control rate [Hz].
    key, bind, insecure, takeover
        Passed to :func:`snake.hw.link.open_link` (UDP: link key, local address,
        plain datagrams for local simulators, replace another host session).
    """

    def __init__(self, url: str, rate_hz: float = 30.0, key: bytes | None = None,
                 bind: str | None = None, insecure: bool = False,
                 takeover: bool = False) -> None:
        self.url = url
        self.link = open_link(url, rate_hz, key=key, bind=bind, insecure=insecure,
                              takeover=takeover)

    def describe(self) -> str:
        return self.url


def counts_from_words(config, words: np.ndarray) -> np.ndarray:
    """Signed counts relative to zero field from MLX90393 output words, as the nodes send them.

    RES 0/1 words are two's complement; RES 2/3 words carry an offset of 32768 / 16384
    (``protocol.h``: "the node removes the RES=2/3 unsigned offsets").

    Parameters
    ----------
    config : snake.Mlx90393Config
        Chip settings (per-axis ``res_x``, ``res_y``, ``res_z``).
    words : ndarray, shape (m, 3)
        Output words 0..65535.

    Returns
    -------
    ndarray, shape (m, 3), int
    """
    w = np.asarray(words, dtype=np.int64)
    out = np.empty_like(w)
    for k, res in enumerate((config.res_x, config.res_y, config.res_z)):
        if res <= 1:
            out[:, k] = np.where(w[:, k] >= 32768, w[:, k] - 65536, w[:, k])
        else:
            out[:, k] = w[:, k] - (32768 if res == 2 else 16384)
    return out


class SimRobotNode:
    """Robot side of :class:`SimRobot`: head-node rules, PyBullet physics, MLX90393 chips.

    Parameters
    ----------
    period : float
        Physics advanced per control period [s] (30 Hz loop: 1/30).
    physics : snake.sim.PhysicsParams, optional
        Robot constants (nominal by default).
    obstacles : ndarray, shape (M, 2), optional
        Cylinder centres [m].
    head_xy : sequence of 2 float
        Initial head position [m].
    heading : float
        Initial heading [rad].
    mode : {"lockstep", "realtime"}
        See the module docstring.
    sensor : snake.DipoleTactileSensor, optional
        Chip + magnet model of every sensor (default parameters).
    max_force : float
        Normal force on a sensor is clipped to this [N] before the dipole model (the
        sim's two 1564 N/m fields give 19 N at full 6 mm compression, far past the chip's
        3.9 N saturation and the dipole elastomer's ~8.7 N linear range).
    seed : int
        Seed of the chip noise.
    gui : bool
        Show the simulation in the PyBullet GUI (``snake run --gui``; needs a display).
    physics_substeps : int, optional
        Physics steps per control period; default: the envs' physics step
        (``SimConfig().physics_dt``, 2.5 ms) rounded to whole steps per period (13 at
        30 Hz, 8 at 50 Hz).
    """

    def __init__(self, period: float = DEFAULT_PERIOD_S, physics=None, obstacles=None,
                 head_xy: Sequence[float] = (0.0, 0.0), heading: float = 0.0,
                 mode: str = "lockstep", sensor=None, max_force: float = 5.0, seed: int = 0,
                 physics_substeps: int | None = None, gui: bool = False) -> None:
        from snake.sim import PhysicsParams, SimConfig, SnakeSimulator
        from snake.tactile import DipoleTactileSensor

        if mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
        self.mode = mode
        self.period = float(period)
        self.physics = physics or PhysicsParams()
        if physics_substeps is None:
            physics_substeps = max(1, round(self.period / SimConfig().physics_dt))
        self.sim = SnakeSimulator(SimConfig(control_dt=self.period,
                                            physics_substeps=int(physics_substeps)), gui=gui)
        obstacles = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles, float)
        self.sim.reset(self.physics, obstacles, np.asarray(head_xy, float), float(heading))
        base = sensor or DipoleTactileSensor()
        # one sample per frame: the elastomer's creep (10 ms) is far below the 33 ms frame
        # period, so each frame uses the static displacement
        self.sensor = dataclasses.replace(base, creep_tau=0.0)
        self.max_force = float(max_force)
        self.rng = np.random.default_rng(seed)
        self.psi_full = self.physics.pneumatics.psi_full
        # head-node state (firmware/head_node/head_node.c)
        self.applied = np.zeros(p.NUM_LINKS, int)
        self.safe = True
        self.synced = False
        self.estop = False
        self.estop_seq = 0  # seq of the ESTOP engage that latched the stop
        self.wdt_tripped = False
        self.last_seq = 0
        self.last_cmd_t = -np.inf
        self.last_report_t = -np.inf
        self.counters: Counter[str] = Counter()
        self.status_seq = 0
        self.sensor_seq = 0
        self.commands: list[tuple[int, ...]] = []  # accepted duties, for inspection
        self._out: list[bytes] = []
        self._t0 = time.monotonic()
        self._clock_t0: float | None = None
        self.last_com = np.asarray(self.sim.robot.com()[0], float).copy()
        self.last_time = 0.0

    # ---- clock / physics ----
    def _now(self) -> float:
        return time.monotonic()

    def _advance_physics(self, n_periods: int) -> None:
        psi = duty_to_psi(self.applied, self.psi_full)
        for _ in range(n_periods):
            self.sim.step(psi)
            self.counters["physics_periods"] += 1

    def _sync_realtime(self, now: float) -> None:
        if self.mode != "realtime":
            return
        if self._clock_t0 is None:
            self._clock_t0 = now
        due = int((now - self._clock_t0) / self.period) - self.counters["physics_periods"]
        if due > 0:
            # bounded catch-up: a host that stalled for seconds does not freeze us here
            if due > 30:
                self.counters["realtime_skipped_periods"] += due - 30
                self._clock_t0 += (due - 30) * self.period
                due = 30
            self._advance_physics(due)

    def _enter_safe(self) -> None:
        self.applied[:] = 0
        self.safe = True

    # ---- bytes in ----
    def receive(self, datagram: bytes) -> None:
        """Handle one UDP datagram from the host (bad input is counted, never raised)."""
        now = self._now()
        self._sync_realtime(now)
        try:
            frames = p.udp_unpack(datagram)
        except p.FrameError:
            self.counters["bad_frames"] += 1
            return
        for f in frames:
            try:
                msg = p.decode_frame(f)
            except p.FrameError:
                self.counters["bad_frames"] += 1
                continue
            if isinstance(msg, p.ValveCommand):
                self._handle_valve(msg, now)
            elif isinstance(msg, p.Estop):
                # as firmware/head_node: engage always; release only newer than the engage
                if msg.engage:
                    self.estop = True
                    self.estop_seq = msg.seq
                    self._enter_safe()
                elif self.estop:
                    if p.seq_advances(self.estop_seq, msg.seq):
                        self.estop = False
                        self.synced = False
                    else:
                        self.counters["estop_rejects"] += 1
                self._report(now)
            elif isinstance(msg, p.SensorConfig):
                self.counters["sensor_configs"] += 1
        self.poll(now)

    def _handle_valve(self, msg: p.ValveCommand, now: float) -> None:
        if not self.synced:
            self.synced = True
            self.last_seq = msg.seq
            self._report(now)
            return
        if not p.seq_advances(self.last_seq, msg.seq):
            self.counters["seq_rejects"] += 1
            return
        self.last_seq = msg.seq
        self.last_cmd_t = now
        self.counters["accepted"] += 1
        if not self.estop:
            self.wdt_tripped = False
            self.applied[:] = np.clip(msg.duty, -p.DUTY_MAX, p.DUTY_MAX)
            self.safe = False
            self.commands.append(tuple(int(d) for d in msg.duty))
        if self.mode == "lockstep":
            # the command holds for the period that follows it (as on the robot, whose
            # state evolves while the host waits): the next frame set shows its effect
            self._advance_physics(1)
        self._report(now)

    def poll(self, now: float | None = None) -> None:
        """Watchdog, real-time physics and idle reports (call often)."""
        now = self._now() if now is None else now
        self._sync_realtime(now)
        if not self.safe and now - self.last_cmd_t > WATCHDOG_S:
            self._enter_safe()
            self.wdt_tripped = True
            self.synced = False
            self.counters["wdt_trips"] += 1
            self._report(now)
        if now - self.last_report_t >= IDLE_REPORT_S:
            self._report(now)

    # ---- bytes out ----
    def sensor_counts(self) -> tuple[np.ndarray, np.ndarray]:
        """Counts (12, 3) and SENSOR_DATA flags (12,) of the 12 chips, as the nodes send them.

        As in ``mlx90393_driver.c``: an axis beyond the chip's usable range is
        clipped to it and the sample flagged ``SENSOR_FLAG_SATURATED``.
        """
        force = np.zeros((p.NUM_SENSORS, 3))
        # readings (2, 6): rows left/right, protocol index = side * 6 + pos
        force[:, 2] = np.clip(self.sim.tactile.readings.reshape(-1), 0.0, self.max_force)
        cfg = self.sensor.config
        words, _ = self.sensor.measure(np.zeros(p.NUM_SENSORS), force, self.rng)
        limit = np.asarray(cfg.word_range()) / np.asarray(cfg.sensitivity())
        counts = np.clip(counts_from_words(cfg, words), -np.rint(limit), np.rint(limit))
        flags = np.where(cfg.saturated(words), p.SENSOR_FLAG_SATURATED, 0)
        return counts.astype(int), flags.astype(int)

    def _report(self, now: float) -> None:
        frames = [p.encode(p.ValveState(tuple(int(d) for d in self.applied), self.last_seq))]
        flags = ((p.STATUS_SAFE if self.safe else 0) | (p.STATUS_WDT_TRIPPED if self.wdt_tripped
                 else 0) | (p.STATUS_ESTOP if self.estop else 0))
        bad = min(self.counters["bad_frames"] + self.counters["seq_rejects"], 0xFFFF)
        frames.append(p.encode(p.Status(1, flags, self.last_seq, bad,
                                        min(self.counters["wdt_trips"], 0xFFFF),
                                        self.status_seq)))
        self.status_seq = (self.status_seq + 1) & 0xFF
        counts, sensor_flags = self.sensor_counts()
        seq = self.sensor_seq
        self.sensor_seq = (self.sensor_seq + 1) % p.SENSOR_SEQ_MOD
        for i in range(p.NUM_SENSORS):
            x, y, z = (int(v) for v in counts[i])
            frames.append(p.encode(p.SensorData(i, x, y, z, seq, int(sensor_flags[i]))))
        self._out.append(p.udp_pack(frames))
        self.last_report_t = now
        self.counters["reports_sent"] += 1

    def take(self) -> list[bytes]:
        """Datagrams produced since the last call."""
        out, self._out = self._out, []
        return out

    def close(self) -> None:
        """Disconnect the physics; the last COM and sim time stay in ``last_com``, ``last_time``."""
        if self.sim.client is not None:
            self.last_com = np.asarray(self.sim.robot.com()[0], float).copy()
            self.last_time = float(self.sim.time)
            self.sim.close()


class SimTransport:
    """In-process transport to a :class:`SimRobotNode`, through UDP datagram bytes.

    Same interface as :class:`snake.hw.link.UdpTransport` (``send``, ``recv``, ``bad``,
    ``close``): frames are packed with :func:`snake.hw.protocol.udp_pack`, handed to the
    node as bytes, and the node's datagrams are split with
    :func:`snake.hw.protocol.udp_unpack`.
    """

    def __init__(self, node: SimRobotNode) -> None:
        self.node = node
        self.bad: Counter[str] = Counter()

    def send(self, frames: Sequence[p.Frame]) -> None:
        """Deliver frames to the node (32 frames per datagram)."""
        for i in range(0, len(frames), p.UDP_MAX_FRAMES):
            self.node.receive(p.udp_pack(frames[i : i + p.UDP_MAX_FRAMES]))

    def recv(self, timeout: float) -> list[p.Frame]:
        """Frames the node sent within ``timeout`` [s] (returns early once any arrive)."""
        deadline = time.monotonic() + max(timeout, 0.0)
        out: list[p.Frame] = []
        for _ in range(10_000):  # bounded: 1 ms sleeps, timeouts are <= a few seconds
            self.node.poll()
            for buf in self.node.take():
                try:
                    out.extend(p.udp_unpack(buf))
                except p.FrameError as err:
                    self.bad[p.ERROR_NAMES[err.code]] += 1
            left = deadline - time.monotonic()
            if out or left <= 0:
                break
            time.sleep(min(left, 0.001))
        return out

    def close(self) -> None:
        """Nothing to release (the node is closed by :class:`SimRobot`)."""


class SimRobot(Robot):
    """The PyBullet simulation behind the robot protocol.

    Parameters
    ----------
    rate_hz : float
        Control rate [Hz]; the physics advances ``1 / rate_hz`` per period.
    mode : {"lockstep", "realtime"}
    **node_kwargs
        Passed to :class:`SimRobotNode` (``obstacles``, ``head_xy``, ``heading``, ``seed``...).
    """

    def __init__(self, rate_hz: float = 30.0, mode: str = "lockstep", **node_kwargs) -> None:
        self.node = SimRobotNode(period=1.0 / rate_hz, mode=mode, **node_kwargs)
        self.link = RobotLink(SimTransport(self.node), rate_hz)

    def describe(self) -> str:
        return f"sim ({self.node.mode})"

    @property
    def sim(self):
        """The :class:`snake.sim.SnakeSimulator` (ground truth for tests and observations)."""
        return self.node.sim

    def com(self) -> np.ndarray:
        """Ground-truth COM of the rigid bodies [m], shape (2,)."""
        return np.asarray(self.node.sim.robot.com()[0], float).copy()

    def shutdown(self, observe_s: float = 0.5) -> dict[str, bool]:
        try:
            return super().shutdown(observe_s)
        finally:
            self.node.close()

    def close(self) -> None:
        try:
            super().close()
        finally:
            self.node.close()


class FirmwareSimRobot(LinkRobot):
    """The firmware simulator (``snk_fw_sim``, the real C firmware logic) on loopback.

    Started with a fresh link key of its own (only this process knows it), so the
    chain is the robot's: authenticated UDP, batched head reports, watchdog.

    Parameters
    ----------
    rate_hz : float
        Control rate [Hz].
    max_seconds : float
        The simulator process exits by itself after this long [s].
    """

    def __init__(self, rate_hz: float = 30.0, max_seconds: float = 3600.0) -> None:
        import tempfile

        key = secoc.new_key()
        with tempfile.TemporaryDirectory(prefix="snake-fwsim-") as tmp:
            path = Path(tmp) / "link.key"
            secoc.write_key(path, key)
            # not `sim`: HostLoop takes a robot's `sim` for the PyBullet ground truth
            self.process = fwsim.UdpFirmwareSim(max_seconds=max_seconds, key_file=path)
        try:
            super().__init__(self.process.url, rate_hz, key=key)
        except BaseException:
            self.process.stop()
            raise
        self.url = f"fwsim ({self.process.url})"

    def close(self) -> None:
        """Close the link, then stop the simulator process."""
        try:
            super().close()
        finally:
            self.process.stop()


#: Robots :func:`open_robot` opens without a URL.
NAMED_ROBOTS = ("sim", "sim:lockstep", "sim:realtime", "fwsim")
#: The robot URLs of :func:`open_robot`, for help texts and errors.
ROBOT_URLS = "sim, sim:realtime, fwsim, udp://HOST[:PORT] or can://INTERFACE/CHANNEL"


def check_robot_url(url: str) -> str:
    """``url`` if :func:`open_robot` takes it, else a ``ValueError`` naming the choices."""
    if url in NAMED_ROBOTS or url.startswith(("udp://", "can://")):
        return url
    close = difflib.get_close_matches(url, NAMED_ROBOTS, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ValueError(f"unknown robot {url!r}: choose {ROBOT_URLS}{hint}")


def robot_url(text: str) -> str:
    """argparse type of ``--robot`` (:func:`check_robot_url`)."""
    try:
        return check_robot_url(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def open_robot(url: str, rate_hz: float = 30.0, key: bytes | None = None,
               bind: str | None = None, insecure: bool = False, takeover: bool = False,
               **sim_kwargs) -> Robot:
    """Open a robot from a URL.

    Parameters
    ----------
    url : str
        ``sim`` (lockstep), ``sim:realtime``, ``fwsim`` (the firmware simulator on
        loopback, started here), ``udp://HOST[:PORT]`` or ``can://INTERFACE/CHANNEL``.
    rate_hz : float
        Control rate [Hz].
    key, bind, insecure, takeover
        UDP link key (bytes), local address, plain datagrams (local simulators only),
        replace another host session driving the robot with the same key.
    **sim_kwargs
        For ``sim``: passed to :class:`SimRobotNode`.
    """
    check_robot_url(url)
    if url in ("sim", "sim:lockstep", "sim:realtime"):
        mode = "realtime" if url.endswith("realtime") else "lockstep"
        return SimRobot(rate_hz, mode=mode, **sim_kwargs)
    if url == "fwsim":
        return FirmwareSimRobot(rate_hz)
    return LinkRobot(url, rate_hz, key=key, bind=bind, insecure=insecure, takeover=takeover)
