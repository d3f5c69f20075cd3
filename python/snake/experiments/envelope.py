"""``snake envelope``: the robot's locomotion envelope, measured open loop.

Scripted trials through the envs' control path (:class:`snake.envs.open_loop.OpenLoopEnv`),
scored by :mod:`snake.analysis.locomotion`:

* ``free_kf<K>``: no bias, no feedback, at each K_f: speed vs K_f, body wave;
* ``turn_s<S>``: steering command S along the steering pattern
  (:func:`snake.analysis.steering.steering_pattern`) at C1's gait: radius and speed vs bias;
* ``uturn``: each usable command, switched on after the straight gait has settled, until
  the heading has turned by 180 deg: the narrowest strip it needs;
* ``case1`` / ``case2``: the local reflex's Case I (p_e = 1 on L1) and Case II
  (p_e = p_f = 1 on L1) at the paper's feedback scale: speed over free speed and L1's bend;
  Case I also at smaller scales of p (``case1_vs_scale``);
* ``pegs`` / ``free_weak`` / ``pegs_weak``: open loop through a staggered peg row, on the
  nominal floor and on a weakly anisotropic one (within Table II): peg-row / free speed.

Every trial is recorded (``envelope_recording.csv``: trial, t, B1..B5 x/y and headings) and
the recording is what is scored: ``--from-recording FILE`` scores a file of that format, e.g.
a camera-tracked robot run of the same trials, with the same rules. "Usable" turn: the CPG
still oscillates (every link's bend, from the headings, has a std >= half its free value)
and the speed is >= 0.05 m/s; the turn sweep goes on past its listed commands until a command is not
usable, and the JSON says where it stopped. The gait period is the free trial's heading
period. The figure draws the robot's band of each quantity that has one, with a line of
text for a model value outside it.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import math
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import snake
from snake.analysis.locomotion import (
    Trajectory,
    body_wave,
    gait_period,
    mean_speed,
    turn_radius,
    uturn_width,
)
from snake.analysis.steering import steering_pattern
from snake.control.settings import ControllerSettings
from snake.envs.base import EnvConfig
from snake.envs.open_loop import OpenLoopEnv
from snake.progress import tick
from snake.sim.friction import FrictionParams
from snake.sim.randomization import PhysicsParams
from snake.sim.sensors import TactileParams
from snake.sim.world import OBSTACLE_DIAMETER

log = logging.getLogger(__name__)

__all__ = ["ENVELOPE_KEYS", "EnvelopeSettings", "band_verdicts", "envelope_from_recording",
           "json_safe", "measure_envelope", "plot_envelope", "read_recording", "write_recording"]

#: Keys of the envelope JSON (all floats; inf where a trial never reached the event).
ENVELOPE_KEYS = ("free_speed_mps", "min_turn_radius_m", "turn_speed_mps", "uturn_width_m",
                 "uturn_time_s", "case1_speed_ratio", "case1_l1_mean_deg", "case2_speed_ratio",
                 "peg_row_speed_ratio", "peg_row_speed_ratio_weak_floor",
                 "body_wave_amplitude_m", "body_wave_length_m", "gait_period_s")
#: Floor of weak anisotropy inside Table II: forward rolling 0.075, backward and lateral 0.1
#: (1 : 1.33 : 1.33, the order of real snakes' ratios, Hu et al. 2009).
WEAK_FLOOR = FrictionParams(ground_mu=0.1, wheel_mu=0.075, backward_mu=0.1)
RECORDING_COLUMNS = ("trial", "t", *(f"b{k}_{a}" for k in range(1, 6) for a in "xy"))
#: Optional columns after them: the bodies' headings [rad] (a camera's markers give them).
HEADING_COLUMNS = tuple(f"b{k}_yaw" for k in range(1, 6))
#: A turn is usable at this speed or more [m/s].
USABLE_SPEED_MPS = 0.05
#: Below this reference speed [m/s] a speed ratio is undefined (null).
MIN_SPEED_MPS = 1e-4
#: The robot's reported numbers and the task's targets, per envelope key:
#: (low, high, text); None is an open side.
ROBOT_BANDS = {
    "free_speed_mps": (0.12, 0.14, "robot 0.12-0.14 m/s (T-RO 2023)"),
    "min_turn_radius_m": (None, 0.35, "turn radius <= 0.35 m (goal tracking, U-turn)"),
    "turn_speed_mps": (USABLE_SPEED_MPS, None, "turning at >= 0.05 m/s"),
    "uturn_width_m": (None, 0.6, "U-turn inside a 0.6 m strip"),
    "case1_speed_ratio": (0.5, None, "Case I keeps >= 0.5 of the free speed"),
}
#: A plain decimal number (no "1_0", "0x1", "nan" or "inf", which float() would take).
_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


@dataclasses.dataclass(frozen=True)
class EnvelopeSettings:
    """What the envelope trials run.

    Attributes
    ----------
    gait_kf : float
        K_f of C1's gait (the middle of C1's options).
    kf_values : tuple of float
        K_f values of the speed sweep.
    steer_values : tuple of float
        Steering commands (peak |alpha|) the turn sweep starts with; it goes on in steps of
        ``steer_step`` until a command is not usable, at most to ``steer_limit``.
    steer_step, steer_limit : float
        Step and largest command of the sweep's continuation (the tonic map is flat past
        |alpha| = 12).
    duration_s, settle_s : float
        Length of a trial and the start cut off before scoring [s].
    uturn_limit_s : float
        Longest U-turn trial [s].
    case1_scales : tuple of float
        Scales of the one-sided feedback p_e of the Case I sweep (1 = the paper's).
    """

    gait_kf: float = 0.5
    kf_values: tuple[float, ...] = (0.25, 0.35, 0.5, 0.75, 1.0)
    steer_values: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0, 4.0)
    steer_step: float = 1.0
    steer_limit: float = 12.0
    duration_s: float = 24.0
    settle_s: float = 6.0
    uturn_limit_s: float = 40.0
    case1_scales: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0)

    @classmethod
    def quick(cls) -> EnvelopeSettings:
        """A few-second version for tests (fewer points, shorter trials)."""
        return cls(kf_values=(0.5,), steer_values=(3.0,), steer_limit=3.0, duration_s=12.0,
                   settle_s=4.0, uturn_limit_s=25.0, case1_scales=(1.0,))


def _peg_row(wavelength: float, amplitude: float, body_width: float, length: float = 3.0):
    """Staggered pegs on both sides of the +x axis, one per half wavelength.

    The pegs stand where the body's crests pass, their surfaces 1 cm inside the head's
    sway, so that the undulating body pushes on them; the row starts beside the tail of
    the robot at reset (head at the origin, facing +x), so that even a slow gait meets it.
    """
    r = OBSTACLE_DIAMETER / 2
    half = max(wavelength / 2, OBSTACLE_DIAMETER + 0.02)
    offset = amplitude + body_width / 2 + r - 0.01
    xs = np.arange(-0.45, length, half)
    ys = offset * np.where(np.arange(len(xs)) % 2 == 0, 1.0, -1.0)
    return np.stack([xs, ys], axis=1)


class _Trials:
    """Runs scripted trials in one env per physics parameter set."""

    def __init__(self, physics: PhysicsParams, gait_kf: float,
                 tactile: TactileParams | None = None):
        self.physics = physics
        self.gait_kf = gait_kf
        # the robot's control period (30 Hz), as the policies run
        self.config = EnvConfig(randomization=None, physics=physics, jam_time=1e9,
                                backward_steps=10**9, tactile=tactile or TactileParams(),
                                sim=ControllerSettings().sim_config())
        self.records: dict[str, Trajectory] = {}

    def run(self, name: str, alpha, kf: float, seconds: float, p_e=None, p_f=None,
            obstacles=None, friction: FrictionParams | None = None, stop_turned=None,
            straight_s: float = 0.0) -> Trajectory:
        """One trial, recorded as :attr:`records` ``[name]`` (positions and headings).

        ``straight_s``: first run the unbiased gait for this long [s]; the trial (and its
        trajectory) starts when the command switches on. ``stop_turned``: end once the
        heading has turned by this much [rad].
        """
        physics = self.physics if friction is None else dataclasses.replace(
            self.physics, friction=friction)
        config = dataclasses.replace(self.config, physics=physics)
        env = OpenLoopEnv(config, obstacles=obstacles)
        try:
            env.reset(seed=0)
            action = np.r_[np.broadcast_to(np.asarray(alpha, float), (4,)), kf,
                           np.zeros(4) if p_e is None else p_e,
                           np.zeros(4) if p_f is None else p_f]
            dt = config.sim.control_dt
            straight = np.r_[np.zeros(4), kf, np.zeros(8)]
            for _ in range(round(straight_s / dt)):
                env.step(straight)
            t, xy, yaw = [], [], []
            turned, h_prev = 0.0, None
            for k in range(round(seconds / dt)):
                obs, *_ = env.step(action)
                t.append((k + 1) * dt)
                xy.append(obs[:10].reshape(5, 2))
                fwd = env.sim.robot.state.fwd
                yaw.append(np.arctan2(fwd[:, 1], fwd[:, 0]))
                if stop_turned is not None:
                    d = xy[-1][0] - xy[-1].mean(axis=0)
                    h = math.atan2(d[1], d[0])
                    if h_prev is not None:
                        turned += math.remainder(h - h_prev, 2 * math.pi)
                    h_prev = h
                    if abs(turned) >= stop_turned:
                        break
        finally:
            env.close()
        traj = Trajectory(np.asarray(t), np.asarray(xy), np.asarray(yaw))
        self.records[name] = traj
        tick(text=f"envelope {name}")  # the command's progress bar, if open
        return traj


# ------------------------------------------------------------------ scoring
def _ratio(value: float, reference: float) -> float:
    """``value / reference``; nan (JSON null) when the reference speed is below 0.1 mm/s."""
    return value / reference if reference > MIN_SPEED_MPS else math.nan


class _Scorer:
    """The one set of rules that scores recorded trials (simulated or tracked on the robot).

    The gait period comes from the free trial's heading (COM -> head), shared by every
    trial scored against it; a turn is usable when the CPG still oscillates (every link's
    bend, from the bodies' headings, has a std >= half the free trial's) and the speed is
    >= 0.05 m/s. A recording without headings cannot show the oscillation: its turns are
    not usable (``oscillating`` null).
    """

    def __init__(self, records: dict[str, Trajectory], settle_s: float):
        if "free" not in records:
            raise ValueError("the recording needs a 'free' trial (straight gait)")
        self.records = records
        self.settle_s = settle_s
        self.free = records["free"].after(settle_s)
        self.dt = float(np.median(np.diff(self.free.t)))
        self.period = gait_period(self.free.heading, self.dt)
        self.free_speed = mean_speed(self.free, self.period)
        self.free_link_std = (None if self.free.body_yaw is None
                              else self.free.link_angles.std(axis=0))

    def part(self, name: str) -> Trajectory:
        return self.records[name].after(self.settle_s)

    def turn(self, name: str, steer: float) -> dict:
        """A ``turn_vs_bias`` row: radius, speed, whether it oscillates and is usable."""
        part = self.part(name)
        osc = None
        if self.free_link_std is not None and part.body_yaw is not None:
            osc = bool((part.link_angles.std(axis=0) >= 0.5 * self.free_link_std).all())
        speed = mean_speed(part, self.period)
        return {"steer": steer, "radius_m": turn_radius(part, self.period),
                "speed_mps": speed, "oscillating": osc,
                "usable": bool(osc) and speed >= USABLE_SPEED_MPS}

    def speed_ratio(self, name: str) -> float:
        return _ratio(mean_speed(self.part(name), self.period), self.free_speed)

    def l1_mean_deg(self, name: str) -> float | None:
        part = self.part(name)
        if part.body_yaw is None:
            return None
        return float(np.degrees(part.link_angles[:, 0].mean()))


def _trial_value(name: str, prefix: str) -> float:
    return float(name[len(prefix):])


def envelope_from_recording(records: dict[str, Trajectory], body_width: float = 0.05,
                            settle_s: float = 6.0) -> dict:
    """Score recorded trials: every envelope key and sweep the trials allow.

    Uses the trial names of :func:`measure_envelope`: ``free``, ``free_kf<K>``,
    ``turn_s<S>``, ``uturn``, ``case1``, ``case1_p<P>``, ``case2``, ``pegs``,
    ``free_weak``, ``pegs_weak``. Missing trials give no key; keys that need the bodies'
    headings (``case1_l1_mean_deg``) need a recording that has them.
    """
    sc = _Scorer(records, settle_s)
    out: dict = {"free_speed_mps": sc.free_speed, "gait_period_s": sc.period}
    out["body_wave_amplitude_m"], out["body_wave_length_m"] = body_wave(sc.free, sc.period)
    kf_names = sorted((n for n in records if n.startswith("free_kf")),
                      key=lambda n: _trial_value(n, "free_kf"))
    if kf_names:
        out["speed_vs_kf"] = []
        for name in kf_names:
            part = sc.part(name)
            period = gait_period(part.heading, sc.dt)
            out["speed_vs_kf"].append({"kf": _trial_value(name, "free_kf"),
                                       "speed_mps": mean_speed(part, period),
                                       "period_s": period})
    turn_names = sorted((n for n in records if n.startswith("turn_s")),
                        key=lambda n: _trial_value(n, "turn_s"))
    turns = [sc.turn(n, _trial_value(n, "turn_s")) for n in turn_names]
    if turns:
        out["turn_vs_bias"] = turns
        usable = [r for r in turns if r["usable"]]
        if usable:
            best = min(usable, key=lambda r: r["radius_m"])
            out["min_turn_radius_m"], out["turn_speed_mps"] = best["radius_m"], best["speed_mps"]
    if "uturn" in records:
        out["uturn_width_m"], out["uturn_time_s"] = uturn_width(records["uturn"], body_width)
    if "case1" in records:
        out["case1_speed_ratio"] = sc.speed_ratio("case1")
        l1 = sc.l1_mean_deg("case1")
        if l1 is not None:
            out["case1_l1_mean_deg"] = l1
        scales = sorted((n for n in records if n.startswith("case1_p")),
                        key=lambda n: _trial_value(n, "case1_p"))
        rows = [{"scale": _trial_value(n, "case1_p"), "speed_ratio": sc.speed_ratio(n),
                 "l1_mean_deg": sc.l1_mean_deg(n)} for n in scales]
        out["case1_vs_scale"] = [*rows, {"scale": 1.0, "speed_ratio": out["case1_speed_ratio"],
                                         "l1_mean_deg": l1}]
    if "case2" in records:
        out["case2_speed_ratio"] = sc.speed_ratio("case2")
    if "pegs" in records:
        out["peg_row_speed_ratio"] = sc.speed_ratio("pegs")
    if "pegs_weak" in records and "free_weak" in records:
        out["peg_row_speed_ratio_weak_floor"] = _ratio(
            mean_speed(sc.part("pegs_weak"), sc.period),
            mean_speed(sc.part("free_weak"), sc.period))
    return out


def measure_envelope(physics: PhysicsParams | None = None,
                     settings: EnvelopeSettings | None = None,
                     tactile: TactileParams | None = None) -> tuple[dict, dict]:
    """Run every envelope trial on one physics parameter set and score its recording.

    The trials are recorded (:attr:`Trajectory.body_xy`, :attr:`Trajectory.body_yaw`) and
    scored by :func:`envelope_from_recording`, the scorer of a robot's recording. The
    turn sweep runs ``settings.steer_values``, then goes on in steps of
    ``settings.steer_step`` until a command is no longer usable (or ``steer_limit``);
    ``turn_sweep_stop`` says where and why it stopped. ``tactile``: the tactile fields
    (default :class:`TactileParams`); they matter only in the peg trials.

    Returns
    -------
    envelope : dict
        :data:`ENVELOPE_KEYS` plus the sweeps (``speed_vs_kf``, ``turn_vs_bias``,
        ``case1_vs_scale``, ``steering_pattern``) and ``turn_sweep_stop``.
    recordings : dict
        Trial name -> :class:`Trajectory` (what :func:`write_recording` writes).
    """
    physics = physics or PhysicsParams()
    s = settings or EnvelopeSettings()
    trials = _Trials(physics, s.gait_kf, tactile)
    width = physics.robot.body_width
    coupling = np.asarray(snake.head_leading_coupling(4))  # the envs' and the host's chain
    pattern = steering_pattern(coupling, kf=s.gait_kf)

    for kf in s.kf_values:
        trials.run(f"free_kf{kf:g}", 0.0, kf, s.duration_s)
    trials.run("free", 0.0, s.gait_kf, s.duration_s)
    scorer = _Scorer(trials.records, s.settle_s)

    usable, stop = [], None
    steer_values = [v for v in s.steer_values if v > 0]
    steer = steer_values[0] if steer_values else s.steer_step
    while stop is None:
        name = f"turn_s{steer:g}"
        trials.run(name, steer * pattern, s.gait_kf, s.duration_s)
        row = scorer.turn(name, steer)
        if row["usable"]:
            usable.append(row)
        else:
            reason = "CPG not oscillating" if not row["oscillating"] else (
                f"speed {row['speed_mps']:.3f} < {USABLE_SPEED_MPS} m/s")
            stop = {"steer": steer, "reason": reason}
            break
        later = [v for v in steer_values if v > steer]
        steer = later[0] if later else steer + s.steer_step
        if steer > s.steer_limit + 1e-9:
            stop = {"steer": steer - s.steer_step if not later else steer,
                    "reason": f"steer limit {s.steer_limit:g}"}
    # the narrowest U-turn over every usable command (a tighter circle is slower and the
    # start transient differs, so the tightest turn need not give the narrowest strip)
    best_width = math.inf
    for row in usable:
        name = f"uturn_s{row['steer']:g}"
        traj = trials.run(name, row["steer"] * pattern, s.gait_kf, s.uturn_limit_s,
                          stop_turned=np.pi, straight_s=s.settle_s)
        row["uturn_width_m"], row["uturn_time_s"] = uturn_width(traj, width)
        if row["uturn_width_m"] < best_width:
            best_width = row["uturn_width_m"]
            trials.records["uturn"] = trials.records.pop(name)
        else:
            del trials.records[name]

    p_one = np.r_[1.0, 0.0, 0.0, 0.0]
    trials.run("case1", 0.0, s.gait_kf, s.duration_s, p_e=p_one)
    for scale in s.case1_scales:
        if scale != 1.0:
            trials.run(f"case1_p{scale:g}", 0.0, s.gait_kf, s.duration_s, p_e=scale * p_one)
    trials.run("case2", 0.0, s.gait_kf, s.duration_s, p_e=p_one, p_f=p_one)
    amplitude, wavelength = body_wave(scorer.free, scorer.period)
    pegs = _peg_row(wavelength, amplitude, width)
    trials.run("pegs", 0.0, s.gait_kf, s.duration_s, obstacles=pegs)
    trials.run("free_weak", 0.0, s.gait_kf, s.duration_s, friction=WEAK_FLOOR)
    trials.run("pegs_weak", 0.0, s.gait_kf, s.duration_s, obstacles=pegs, friction=WEAK_FLOOR)

    envelope = envelope_from_recording(trials.records, width, s.settle_s)
    envelope.setdefault("min_turn_radius_m", math.inf)
    envelope.setdefault("turn_speed_mps", 0.0)
    envelope.setdefault("uturn_width_m", math.inf)
    envelope.setdefault("uturn_time_s", math.inf)
    for row in envelope.get("turn_vs_bias", []):
        match = next((u for u in usable if u["steer"] == row["steer"]), None)
        if match is not None:
            row["uturn_width_m"], row["uturn_time_s"] = (match["uturn_width_m"],
                                                         match["uturn_time_s"])
    envelope.update({"gait_kf": s.gait_kf, "steering_pattern": pattern.tolist(),
                     "turn_sweep_stop": stop,
                     "peg_row_speeds": {
                         "free_mps": envelope["free_speed_mps"],
                         "pegs_mps": mean_speed(scorer.part("pegs"), scorer.period),
                         "free_weak_mps": mean_speed(scorer.part("free_weak"), scorer.period),
                         "pegs_weak_mps": mean_speed(scorer.part("pegs_weak"), scorer.period)}})
    return envelope, trials.records


# ------------------------------------------------------------------ recordings
def write_recording(path: str | Path, records: dict[str, Trajectory]) -> Path:
    """Write trials as one CSV, one row per sample.

    Columns :data:`RECORDING_COLUMNS`, plus :data:`HEADING_COLUMNS` when every trial has
    its bodies' headings.
    """
    path = Path(path)
    with_yaw = bool(records) and all(r.body_yaw is not None for r in records.values())
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(RECORDING_COLUMNS + (HEADING_COLUMNS if with_yaw else ()))
        for name, traj in records.items():
            for k, (t, xy) in enumerate(zip(traj.t, traj.body_xy, strict=True)):
                yaw = [f"{v:.5f}" for v in traj.body_yaw[k]] if with_yaw else []
                w.writerow([name, f"{t:.6f}", *(f"{v:.5f}" for v in xy.reshape(-1)), *yaw])
    return path


def read_recording(path: str | Path) -> dict[str, Trajectory]:
    """Read a recording CSV strictly: exact header, finite numbers, increasing time per trial.

    The header is :data:`RECORDING_COLUMNS`, optionally followed by :data:`HEADING_COLUMNS`.
    """
    path = Path(path)
    rows: dict[str, list[list[float]]] = {}
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        header = tuple(h.strip() for h in header) if header is not None else None
        if header not in (RECORDING_COLUMNS, RECORDING_COLUMNS + HEADING_COLUMNS):
            raise ValueError(f"{path}: header must be {','.join(RECORDING_COLUMNS)}"
                             f"[,{','.join(HEADING_COLUMNS)}]")
        for line, row in enumerate(reader, start=2):
            if len(row) != len(header):
                raise ValueError(f"{path}:{line}: expected {len(header)} fields")
            bad = [v for v in row[1:] if not _NUMBER.match(v.strip())]
            if bad:
                if any(v.strip().lower() in ("nan", "inf", "-inf", "+inf") for v in bad):
                    raise ValueError(f"{path}:{line}: non-finite value")
                raise ValueError(f"{path}:{line}: not a decimal number: {bad[0]!r}")
            values = [float(v) for v in row[1:]]
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{path}:{line}: non-finite value")
            rows.setdefault(row[0], []).append(values)
    out = {}
    for name, values in rows.items():
        arr = np.asarray(values)
        yaw = arr[:, 11:] if arr.shape[1] > 11 else None
        try:
            out[name] = Trajectory(arr[:, 0], arr[:, 1:11].reshape(-1, 5, 2), yaw)
        except ValueError as exc:
            raise ValueError(f"{path}: trial {name!r}: {exc}") from None
    return out


# ------------------------------------------------------------------ output
def json_safe(value):
    """``value`` with every non-finite float replaced by None (strict JSON: null)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None  # strict JSON: an event never reached is null
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def band_verdicts(envelope: dict) -> list[str]:
    """One line per quantity of :data:`ROBOT_BANDS` whose model value lies outside its band."""
    lines = []
    for key, (lo, hi, text) in ROBOT_BANDS.items():
        v = envelope.get(key)
        if v is None:
            continue
        if not math.isfinite(v) or (lo is not None and v < lo) or (hi is not None and v > hi):
            lines.append(f"{key} = {v:.3g}: outside {text}")
    return lines


def plot_envelope(envelope: dict, records: dict[str, Trajectory], path: str | Path) -> Path:
    """Speed vs K_f, radius and speed vs steering, head paths, peg trials, robot bands."""
    fig = Figure(figsize=(11, 11))
    grid = fig.add_gridspec(3, 2, height_ratios=[1, 1, 0.8])
    ax = np.array([[fig.add_subplot(grid[r, c]) for c in range(2)] for r in range(2)])
    kf = [r["kf"] for r in envelope.get("speed_vs_kf", [])]
    ax[0, 0].plot(kf, [r["speed_mps"] for r in envelope.get("speed_vs_kf", [])], "o-")
    ax[0, 0].axhspan(0.12, 0.14, color="g", alpha=0.15, label="robot 0.12-0.14 m/s")
    ax[0, 0].set(xlabel="K_f", ylabel="free speed [m/s]", title="speed vs K_f")
    ax[0, 0].legend()
    turns = envelope.get("turn_vs_bias", [])
    if turns:
        steer = [r["steer"] for r in turns]
        ax[0, 1].plot(steer, [min(r["radius_m"], 3.0) for r in turns], "o-", label="radius")
        ax[0, 1].axhline(0.35, color="g", ls="--", label="target <= 0.35 m")
        unusable = [r for r in turns if not r["usable"]]
        ax[0, 1].plot([r["steer"] for r in unusable],
                      [min(r["radius_m"], 3.0) for r in unusable], "rx", ms=10,
                      label="not usable (sweep stops)")
        twin = ax[0, 1].twinx()
        twin.plot(steer, [r["speed_mps"] for r in turns], "s--", color="C1", label="speed")
        twin.set_ylabel("speed [m/s]", color="C1")
        ax[0, 1].set(xlabel="steering command (peak |alpha|)", ylabel="turn radius [m]",
                     title="turning vs bias")
        ax[0, 1].legend(loc="upper right", fontsize=8)
    for name in ("free", "case1", "uturn", *(n for n in records if n.startswith("turn_s"))):
        if name in records:
            head = records[name].body_xy[:, 0]
            ax[1, 0].plot(head[:, 0], head[:, 1], lw=0.8, label=name)
    ax[1, 0].set(xlabel="x [m]", ylabel="y [m]", title="head paths", aspect="equal")
    ax[1, 0].legend(fontsize=7)
    for name in ("free", "pegs", "free_weak", "pegs_weak"):
        if name in records:
            com = records[name].com
            ax[1, 1].plot(com[:, 0], com[:, 1], lw=0.8, label=name)
    ax[1, 1].set(xlabel="x [m]", ylabel="y [m]", title="peg row vs free (COM)")
    ax[1, 1].legend(fontsize=7)
    _plot_bands(fig.add_subplot(grid[2, :]), envelope)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path


def _plot_bands(ax, envelope: dict) -> None:
    """Each banded quantity on its own row, scaled to its band; the verdicts as text."""
    keys = [k for k in ROBOT_BANDS if envelope.get(k) is not None]
    for row, key in enumerate(keys):
        lo, hi, text = ROBOT_BANDS[key]
        v = float(envelope[key])
        edge = hi if hi is not None else lo
        lo_x = 0.0 if lo is None else lo / edge
        hi_x = 2.0 if hi is None else hi / edge
        ax.barh(row, hi_x - lo_x, left=lo_x, height=0.5, color="g", alpha=0.2)
        x = min(v / edge, 2.0) if math.isfinite(v) else 2.0
        inside = (lo is None or v >= lo) and (hi is None or v <= hi) and math.isfinite(v)
        ax.plot(x, row, "o", color="k" if inside else "r")
        ax.text(2.05, row, f"{v:.3g}  ({text})", va="center", fontsize=8,
                color="k" if inside else "r")
    ax.set_yticks(range(len(keys)), keys, fontsize=8)
    ax.set_xlim(0, 3.6)
    ax.set_xlabel("model value / band edge (green: the robot's band or target)")
    verdicts = band_verdicts(envelope)
    ax.set_title("; ".join(verdicts) if verdicts else "every quantity inside its band",
                 fontsize=9, color="r" if verdicts else "k")
