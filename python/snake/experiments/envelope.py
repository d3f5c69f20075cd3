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

"Usable" turn: the CPG still oscillates (every link's angle std >= half its free value)
and the speed is >= 0.05 m/s. Each trial is also written as a recording
(``envelope_recording.csv``: trial, t, B1..B5 x/y); ``--from-recording FILE`` scores a file
of that format, e.g. a camera-tracked robot run of the same trials, with the same code.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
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
from snake.argtypes import input_file, nonnegative_int, number, output_dir, output_file
from snake.control.settings import ControllerSettings
from snake.envs.base import EnvConfig
from snake.envs.open_loop import OpenLoopEnv
from snake.progress import tick
from snake.sim.friction import FrictionParams
from snake.sim.randomization import DomainRandomization, PhysicsParams
from snake.sim.sensors import TactileParams
from snake.sim.world import OBSTACLE_DIAMETER

log = logging.getLogger(__name__)

__all__ = ["ENVELOPE_KEYS", "EnvelopeSettings", "add_parser", "envelope_from_recording",
           "measure_envelope", "read_recording", "write_recording"]

#: Keys of the envelope JSON (all floats; inf where a trial never reached the event).
ENVELOPE_KEYS = ("free_speed_mps", "min_turn_radius_m", "turn_speed_mps", "uturn_width_m",
                 "uturn_time_s", "case1_speed_ratio", "case1_l1_mean_deg", "case2_speed_ratio",
                 "peg_row_speed_ratio", "peg_row_speed_ratio_weak_floor",
                 "body_wave_amplitude_m", "body_wave_length_m", "gait_period_s")
#: Floor of weak anisotropy inside Table II: forward rolling 0.075, backward and lateral 0.1
#: (1 : 1.33 : 1.33, the order of real snakes' ratios, Hu et al. 2009).
WEAK_FLOOR = FrictionParams(ground_mu=0.1, wheel_mu=0.075, backward_mu=0.1)
RECORDING_COLUMNS = ("trial", "t", *(f"b{k}_{a}" for k in range(1, 6) for a in "xy"))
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
        Steering commands (peak |alpha|) of the turn sweep.
    duration_s, settle_s : float
        Length of a trial and the start cut off before scoring [s].
    uturn_limit_s : float
        Longest U-turn trial [s].
    case1_scales : tuple of float
        Scales of the one-sided feedback p_e of the Case I sweep (1 = the paper's).
    """

    gait_kf: float = 0.5
    kf_values: tuple[float, ...] = (0.25, 0.35, 0.5, 0.75, 1.0)
    steer_values: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0, 3.0, 4.0)
    duration_s: float = 24.0
    settle_s: float = 6.0
    uturn_limit_s: float = 40.0
    case1_scales: tuple[float, ...] = (0.1, 0.2, 0.5, 1.0)

    @classmethod
    def quick(cls) -> EnvelopeSettings:
        """A few-second version for tests (fewer points, shorter trials)."""
        return cls(kf_values=(0.5,), steer_values=(0.0, 3.0), duration_s=12.0, settle_s=4.0,
                   uturn_limit_s=25.0, case1_scales=(1.0,))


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
            straight_s: float = 0.0):
        """One trial; returns its :class:`Trajectory` and link angles (T, 4) [rad].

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
            t, xy, ang = [], [], []
            turned, h_prev = 0.0, None
            for k in range(round(seconds / dt)):
                obs, *_ = env.step(action)
                t.append((k + 1) * dt)
                xy.append(obs[:10].reshape(5, 2))
                ang.append(obs[10:])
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
        traj = Trajectory(np.asarray(t), np.asarray(xy))
        self.records[name] = traj
        tick(text=f"envelope {name}")  # the command's progress bar, if open
        return traj, np.asarray(ang)


def _settle(traj: Trajectory, angles: np.ndarray, settle: float, dt: float):
    """The trial after ``settle`` [s], its link angles (T', 4) and gait period from L1 [s]."""
    part = traj.after(settle)
    settled = angles[len(traj.t) - len(part.t):]
    return part, settled, gait_period(settled[:, 0], dt)


def measure_envelope(physics: PhysicsParams | None = None,
                     settings: EnvelopeSettings | None = None,
                     tactile: TactileParams | None = None) -> tuple[dict, dict]:
    """Run every envelope trial on one physics parameter set.

    ``tactile``: the tactile fields (default :class:`TactileParams`); they matter only in
    the peg trials.

    Returns
    -------
    envelope : dict
        :data:`ENVELOPE_KEYS` plus the sweeps (``speed_vs_kf``, ``turn_vs_bias``,
        ``steering_pattern``).
    recordings : dict
        Trial name -> :class:`Trajectory` (what :func:`write_recording` writes).
    """
    physics = physics or PhysicsParams()
    s = settings or EnvelopeSettings()
    trials = _Trials(physics, s.gait_kf, tactile)
    dt = trials.config.sim.control_dt
    width = physics.robot.body_width
    coupling = np.asarray(snake.head_leading_coupling(4))  # the envs' and the host's chain
    pattern = steering_pattern(coupling, kf=s.gait_kf)

    speed_vs_kf = []
    for kf in s.kf_values:
        part, _, period = _settle(*trials.run(f"free_kf{kf:g}", 0.0, kf, s.duration_s),
                                  s.settle_s, dt)
        speed_vs_kf.append({"kf": kf, "speed_mps": mean_speed(part, period),
                            "period_s": period})
    free, free_ang, period = _settle(*trials.run("free", 0.0, s.gait_kf, s.duration_s),
                                     s.settle_s, dt)
    free_speed = mean_speed(free, period)
    amplitude, wavelength = body_wave(free, period)
    free_std = free_ang.std(axis=0)

    turn_vs_bias, usable = [], []
    for steer in s.steer_values:
        if steer == 0.0:
            continue
        part, part_ang, per = _settle(
            *trials.run(f"turn_s{steer:g}", steer * pattern, s.gait_kf, s.duration_s),
            s.settle_s, dt)
        std = part_ang.std(axis=0)
        row = {"steer": steer, "radius_m": turn_radius(part, per),
               "speed_mps": mean_speed(part, per),
               "oscillating": bool((std >= 0.5 * free_std).all())}
        turn_vs_bias.append(row)
        if row["oscillating"] and row["speed_mps"] >= 0.05:
            usable.append(row)
    best = min(usable, key=lambda r: r["radius_m"]) if usable else None
    # the narrowest U-turn over every usable command (a tighter circle is slower and the
    # start transient differs, so the tightest turn need not give the narrowest strip)
    u_width = u_time = math.inf
    for row in usable:
        name = f"uturn_s{row['steer']:g}"
        traj, _ = trials.run(name, row["steer"] * pattern, s.gait_kf, s.uturn_limit_s,
                             stop_turned=np.pi, straight_s=s.settle_s)
        row["uturn_width_m"], row["uturn_time_s"] = uturn_width(traj, width)
        if row["uturn_width_m"] < u_width:
            u_width, u_time = row["uturn_width_m"], row["uturn_time_s"]
            trials.records["uturn"] = trials.records.pop(name)
        else:
            del trials.records[name]

    p_one = np.r_[1.0, 0.0, 0.0, 0.0]
    traj, ang = trials.run("case1", 0.0, s.gait_kf, s.duration_s, p_e=p_one)
    part = traj.after(s.settle_s)  # scored with the free gait's period (L1 is held)
    case1 = mean_speed(part, period) / free_speed if free_speed > 0 else 0.0
    case1_l1 = float(np.degrees(ang[len(traj.t) - len(part.t):, 0].mean()))
    case1_vs_scale = []
    for scale in s.case1_scales:
        if scale == 1.0:
            continue
        traj, ang = trials.run(f"case1_p{scale:g}", 0.0, s.gait_kf, s.duration_s,
                               p_e=scale * p_one)
        part = traj.after(s.settle_s)
        case1_vs_scale.append({
            "scale": scale, "speed_ratio": mean_speed(part, period) / free_speed,
            "l1_mean_deg": float(np.degrees(ang[len(traj.t) - len(part.t):, 0].mean()))})
        del trials.records[f"case1_p{scale:g}"]
    case1_vs_scale.append({"scale": 1.0, "speed_ratio": case1, "l1_mean_deg": case1_l1})
    traj, _ = trials.run("case2", 0.0, s.gait_kf, s.duration_s, p_e=p_one, p_f=p_one)
    part = traj.after(s.settle_s)
    case2 = mean_speed(part, period) / free_speed if free_speed > 0 else 0.0

    pegs = _peg_row(wavelength, amplitude, width)
    ratios, peg_speeds = [], {}
    for suffix, floor in (("", None), ("_weak", WEAK_FLOOR)):
        free_traj, _ = (trials.run(f"free{suffix}", 0.0, s.gait_kf, s.duration_s,
                                   friction=floor) if floor is not None
                        else (trials.records["free"], None))
        peg_traj, _ = trials.run(f"pegs{suffix}", 0.0, s.gait_kf, s.duration_s,
                                 obstacles=pegs, friction=floor)
        v_free = mean_speed(free_traj.after(s.settle_s), period)
        v_peg = mean_speed(peg_traj.after(s.settle_s), period)
        ratios.append(v_peg / v_free if v_free > 1e-4 else math.inf)
        peg_speeds[f"free{suffix}_mps"], peg_speeds[f"pegs{suffix}_mps"] = v_free, v_peg

    envelope = {
        "free_speed_mps": free_speed,
        "min_turn_radius_m": best["radius_m"] if best else math.inf,
        "turn_speed_mps": best["speed_mps"] if best else 0.0,
        "uturn_width_m": u_width,
        "uturn_time_s": u_time,
        "case1_speed_ratio": case1,
        "case1_l1_mean_deg": case1_l1,
        "case2_speed_ratio": case2,
        "peg_row_speed_ratio": ratios[0],
        "peg_row_speed_ratio_weak_floor": ratios[1],
        "body_wave_amplitude_m": amplitude,
        "body_wave_length_m": wavelength,
        "gait_period_s": period,
        "gait_kf": s.gait_kf,
        "steering_pattern": pattern.tolist(),
        "speed_vs_kf": speed_vs_kf,
        "turn_vs_bias": turn_vs_bias,
        "peg_row_speeds": peg_speeds,
        "case1_vs_scale": case1_vs_scale,
    }
    return envelope, trials.records


# ------------------------------------------------------------------ recordings
def write_recording(path: str | Path, records: dict[str, Trajectory]) -> Path:
    """Write trials as one CSV (:data:`RECORDING_COLUMNS`, one row per sample)."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(RECORDING_COLUMNS)
        for name, traj in records.items():
            for t, xy in zip(traj.t, traj.body_xy, strict=True):
                w.writerow([name, f"{t:.4f}", *(f"{v:.5f}" for v in xy.reshape(-1))])
    return path


def read_recording(path: str | Path) -> dict[str, Trajectory]:
    """Read a recording CSV strictly: exact header, finite numbers, increasing time per trial."""
    path = Path(path)
    rows: dict[str, list[list[float]]] = {}
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None or tuple(h.strip() for h in header) != RECORDING_COLUMNS:
            raise ValueError(f"{path}: header must be {','.join(RECORDING_COLUMNS)}")
        for line, row in enumerate(reader, start=2):
            if len(row) != len(RECORDING_COLUMNS):
                raise ValueError(f"{path}:{line}: expected {len(RECORDING_COLUMNS)} fields")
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
        try:
            out[name] = Trajectory(arr[:, 0], arr[:, 1:].reshape(-1, 5, 2))
        except ValueError as exc:
            raise ValueError(f"{path}: trial {name!r}: {exc}") from None
    return out


def envelope_from_recording(records: dict[str, Trajectory], body_width: float = 0.05,
                            settle_s: float = 6.0) -> dict:
    """The envelope keys that the recorded trials allow (missing trials give no key).

    Uses the trial names of :func:`measure_envelope`: ``free``, ``turn_s<S>``, ``uturn``,
    ``case1``, ``case2``, ``pegs``, ``free_weak``, ``pegs_weak``.
    """
    out: dict = {}
    if "free" not in records:
        raise ValueError("the recording needs a 'free' trial (straight gait)")
    free = records["free"].after(settle_s)
    dt = float(np.median(np.diff(free.t)))
    period = gait_period(free.heading, dt)
    v_free = mean_speed(free, period)
    out["free_speed_mps"] = v_free
    out["gait_period_s"] = period
    out["body_wave_amplitude_m"], out["body_wave_length_m"] = body_wave(free, period)
    turns = [(name, records[name].after(settle_s)) for name in records
             if name.startswith("turn_s")]
    usable = [(turn_radius(t, period), mean_speed(t, period)) for _, t in turns]
    usable = [u for u in usable if u[1] >= 0.05]
    if usable:
        out["min_turn_radius_m"], out["turn_speed_mps"] = min(usable)
    if "uturn" in records:
        out["uturn_width_m"], out["uturn_time_s"] = uturn_width(records["uturn"], body_width)
    for key, name in (("case1_speed_ratio", "case1"), ("case2_speed_ratio", "case2")):
        if name in records:
            out[key] = mean_speed(records[name].after(settle_s), period) / v_free
    if "pegs" in records:
        out["peg_row_speed_ratio"] = mean_speed(records["pegs"].after(settle_s), period) / v_free
    if "pegs_weak" in records and "free_weak" in records:
        out["peg_row_speed_ratio_weak_floor"] = (
            mean_speed(records["pegs_weak"].after(settle_s), period)
            / mean_speed(records["free_weak"].after(settle_s), period))
    return out


# ------------------------------------------------------------------ output
def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None  # strict JSON: an event never reached is null
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def plot_envelope(envelope: dict, records: dict[str, Trajectory], path: str | Path) -> Path:
    """Four panels: speed vs K_f, radius and speed vs steering, head paths, peg trials."""
    fig = Figure(figsize=(11, 8))
    ax = fig.subplots(2, 2)
    kf = [r["kf"] for r in envelope["speed_vs_kf"]]
    ax[0, 0].plot(kf, [r["speed_mps"] for r in envelope["speed_vs_kf"]], "o-")
    ax[0, 0].axhspan(0.12, 0.14, color="g", alpha=0.15, label="robot 0.12-0.14 m/s")
    ax[0, 0].set(xlabel="K_f", ylabel="free speed [m/s]", title="speed vs K_f")
    ax[0, 0].legend()
    turns = envelope["turn_vs_bias"]
    if turns:
        steer = [r["steer"] for r in turns]
        ax[0, 1].plot(steer, [min(r["radius_m"], 3.0) for r in turns], "o-", label="radius")
        ax[0, 1].axhline(0.35, color="g", ls="--", label="target <= 0.35 m")
        twin = ax[0, 1].twinx()
        twin.plot(steer, [r["speed_mps"] for r in turns], "s--", color="C1", label="speed")
        twin.set_ylabel("speed [m/s]", color="C1")
        ax[0, 1].set(xlabel="steering command (peak |alpha|)", ylabel="turn radius [m]",
                     title="turning vs bias")
        ax[0, 1].legend(loc="upper right")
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
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path


def _summary_lines(envelope: dict) -> list[str]:
    lines = []
    for key in ENVELOPE_KEYS:
        if key in envelope:
            v = envelope[key]
            lines.append(f"{key:32s} {v:10.4f}" if isinstance(v, float) else f"{key:32s} {v}")
    return lines


def _command_line(args: argparse.Namespace) -> str:
    """The ``snake envelope`` call that reproduces this output."""
    parts = ["snake", "envelope"]
    if args.from_recording:
        parts += ["--from-recording", str(args.from_recording)]
    if args.quick:
        parts.append("--quick")
    if args.dr:
        parts += ["--dr", "--samples", str(args.samples), "--seed", str(args.seed)]
    parts += ["--out", str(args.out)]
    return " ".join(parts)


def run_command(args: argparse.Namespace) -> int:
    """``snake envelope``: measure (or score a recording), print, write JSON and PNG."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.from_recording:
        try:
            records = read_recording(args.from_recording)
            envelope = envelope_from_recording(records)
        except (OSError, ValueError) as exc:
            log.error("snake envelope: %s", exc)
            return 2
        result = {"source": str(args.from_recording), **envelope}
    else:
        settings = EnvelopeSettings.quick() if args.quick else EnvelopeSettings()
        if args.dr:
            rng = np.random.default_rng(args.seed)
            draws = [measure_envelope(DomainRandomization().sample(rng), settings)[0]
                     for _ in range(args.samples)]
            stats = {}
            for key in ENVELOPE_KEYS:
                vals = np.array([d[key] for d in draws], float)
                fin = vals[np.isfinite(vals)]
                stats[key] = {"mean": float(fin.mean()) if len(fin) else math.inf,
                              "std": float(fin.std()) if len(fin) else math.inf,
                              "finite": len(fin), "samples": len(vals)}
            result = {"source": "sim", "randomization": "Table II", "samples": args.samples,
                      "seed": args.seed, "stats": stats, "draws": draws}
            envelope = {k: v["mean"] for k, v in stats.items()}
            records = {}
        else:
            envelope, records = measure_envelope(settings=settings)
            result = {"source": "sim", "randomization": None, **envelope}
            write_recording(out / "envelope_recording.csv", records)
            plot_envelope(envelope, records, out / "envelope.png")
    result["command"] = _command_line(args)
    for line in _summary_lines(envelope):
        log.info("%s", line)
    json_path = Path(args.json) if args.json else out / "envelope.json"
    json_path.write_text(json.dumps(_json_safe(result), indent=2, allow_nan=False) + "\n")
    log.info("wrote %s", json_path)
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``snake envelope``."""
    parser = subparsers.add_parser(
        "envelope", help="measure the simulator's (or a recorded robot's) locomotion envelope",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", metavar="FILE", type=output_file,
                        help="JSON output (default OUT/envelope.json)")
    parser.add_argument("--dr", action="store_true",
                        help="over Table II domain randomization draws (mean and std)")
    parser.add_argument("--samples", type=number(1, 1000, integer=True), default=5,
                        help="draws with --dr (default 5)")
    parser.add_argument("--seed", type=nonnegative_int, default=0,
                        help="seed of the --dr draws (default 0)")
    parser.add_argument("--from-recording", metavar="FILE", type=input_file,
                        help="score a recorded run (envelope_recording.csv format) instead")
    parser.add_argument("--quick", action="store_true", help="short trials (seconds)")
    parser.add_argument("--out", type=output_dir, default=Path("out/envelope"),
                        help="output directory (default out/envelope)")
    parser.set_defaults(func=run_command)
