"""Locomotion metrics (snake.analysis.locomotion) and the simulator's envelope (snake envelope)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from snake.analysis.locomotion import (
    Trajectory,
    body_wave,
    gait_period,
    mean_speed,
    turn_radius,
    uturn_width,
)

DT = 0.02


def _circle(radius: float, speed: float, seconds: float, sway: float = 0.0,
            period: float = 1.8) -> Trajectory:
    """Five bodies 0.12 m apart on a circle, the chain swaying sideways sinusoidally."""
    t = np.arange(1, round(seconds / DT) + 1) * DT
    xy = np.zeros((len(t), 5, 2))
    for k in range(5):
        s = speed * t - 0.12 * k  # arc length of body k
        ang = s / radius
        r = radius + sway * np.sin(2 * np.pi * t / period - 0.5 * k)
        xy[:, k] = np.stack([r * np.sin(ang), radius - r * np.cos(ang)], axis=1)
    return Trajectory(t, xy)


def test_metrics_of_a_known_circle():
    traj = _circle(0.3, 0.1, 40.0, sway=0.03)
    # the COM of five bodies spread over 0.48 m of a 0.3 m circle runs on a smaller circle:
    # radius 0.3 |mean(exp(-i 0.12 k / 0.3))|, and slower by the same factor
    shrink = abs(np.mean(np.exp(-1j * 0.12 * np.arange(5) / 0.3)))
    # 5 %: averaging over one period removes the sway but leaves a small bias
    assert turn_radius(traj, 1.8) == pytest.approx(0.3 * shrink, rel=0.05)
    assert mean_speed(traj, 1.8) == pytest.approx(0.1 * shrink, rel=0.05)


def test_body_wave_of_a_straight_serpentine():
    """Bodies 0.12 m apart on y = A sin(2 pi s / lambda), moving along x at v without slip."""
    amp, lam, v = 0.05, 0.3, 0.12
    t = np.arange(1, 1501) * DT
    s = v * t[:, None] - 0.12 * np.arange(5)[None, :]
    xy = np.stack([s, amp * np.sin(2 * np.pi * s / lam)], axis=2)
    traj = Trajectory(t, xy)
    period = lam / v
    got_amp, got_lam = body_wave(traj, period)
    # 5-95 % percentiles of a sine are +-0.988 A; the COM's residual sway shifts them a little
    assert got_amp == pytest.approx(amp, rel=0.05)
    assert got_lam == pytest.approx(lam, rel=0.02)
    assert mean_speed(traj, period) == pytest.approx(v, rel=0.02)
    assert turn_radius(traj, period) == math.inf


def test_uturn_width_of_a_circle():
    # a 180 deg turn on a 0.3 m circle spans its diameter, plus the body width
    width, seconds = uturn_width(_circle(0.3, 0.1, 20.0), body_width=0.05)
    assert width == pytest.approx(0.6 + 0.05, rel=0.05)
    assert seconds == pytest.approx(math.pi * 0.3 / 0.1, rel=0.1)
    straight = Trajectory(np.arange(1, 50) * DT,
                          np.tile(np.array([[0.0, 0.0]]), (49, 5, 1)) + np.stack(
                              [np.array([[-0.12 * k, 0.0] for k in range(5)])] * 49))
    assert uturn_width(straight, 0.05) == (math.inf, math.inf)


def test_gait_period_of_a_sine():
    t = np.arange(0, 30, DT)
    assert gait_period(np.sin(2 * np.pi * t / 1.8) + 0.3, DT) == pytest.approx(1.8, rel=0.03)


@pytest.mark.parametrize(("t", "xy", "match"), [
    (np.array([0.0, 0.1]), np.zeros((2, 5, 2)), ">= 3 samples"),
    (np.array([0.0, 0.1, 0.1]), np.zeros((3, 5, 2)), "increasing"),
    (np.array([0.0, 0.1, 0.2]), np.zeros((3, 4, 2)), "shape"),
    (np.array([0.0, 0.1, 0.2]), np.full((3, 5, 2), np.nan), "NaN"),
])
def test_trajectory_rejects_bad_input(t, xy, match):
    with pytest.raises(ValueError, match=match):
        Trajectory(t, xy)


pytest.importorskip("pybullet")

from snake.experiments import envelope  # noqa: E402


@pytest.fixture(scope="module")
def quick_envelope():
    return envelope.measure_envelope(settings=envelope.EnvelopeSettings.quick())


def test_envelope_of_the_frozen_model(quick_envelope):
    """The identified model's envelope (docs/sim.md), quick trials.

    Bounds: the robot's reported 0.12-0.14 m/s with 15 % margin (the quick trials settle for
    4 s only); the issue's turning targets (radius <= 0.35 m at >= 0.05 m/s, still
    oscillating); the paper's Case I: L1 bends to the right (away from a left contact).
    """
    env, _ = quick_envelope
    assert set(envelope.ENVELOPE_KEYS) <= set(env)
    assert 0.10 < env["free_speed_mps"] < 0.18
    assert env["min_turn_radius_m"] <= 0.35
    assert env["turn_speed_mps"] >= 0.05
    assert all(row["oscillating"] for row in env["turn_vs_bias"])
    assert env["uturn_width_m"] < 0.8
    assert env["case1_l1_mean_deg"] > 30.0
    assert 0.02 < env["body_wave_amplitude_m"] < 0.10


def test_recording_round_trip_gives_the_same_metrics(quick_envelope, tmp_path):
    """One scorer: the sim's envelope is its own recording's score, key by key."""
    env, records = quick_envelope
    path = envelope.write_recording(tmp_path / "rec.csv", records)
    again = envelope.read_recording(path)
    assert set(again) == set(records)
    scored = envelope.envelope_from_recording(again, settle_s=4.0)
    for key in envelope.ENVELOPE_KEYS:
        # the file holds 5 decimals (10 um, 1e-5 rad): metrics move by < 0.1 %
        assert scored[key] == pytest.approx(env[key], rel=1e-3, abs=1e-4), key
    assert scored["turn_vs_bias"][0]["usable"] == env["turn_vs_bias"][0]["usable"]


def test_recording_without_headings_cannot_call_a_turn_usable(quick_envelope):
    """Positions alone do not show the CPG's oscillation: no usable turn, no Case I bend."""
    _, records = quick_envelope
    plain = {k: Trajectory(v.t, v.body_xy) for k, v in records.items()}
    scored = envelope.envelope_from_recording(plain, settle_s=4.0)
    assert all(r["oscillating"] is None and not r["usable"] for r in scored["turn_vs_bias"])
    assert "min_turn_radius_m" not in scored and "case1_l1_mean_deg" not in scored
    assert scored["free_speed_mps"] > 0.1  # positions still give the speeds


def test_turn_sweep_goes_on_until_a_command_is_not_usable():
    """From s = 2 in steps of 2: each command is run until one fails the usable rule."""
    # 10 s trials (6 s scored): measured s = 2, 4 usable (0.078, 0.063 m/s), s = 6 too slow
    # (0.045 m/s), as with 14 s trials (0.079, 0.063, 0.046 m/s)
    settings = envelope.EnvelopeSettings(
        kf_values=(), steer_values=(2.0,), steer_step=2.0, steer_limit=12.0, duration_s=10.0,
        settle_s=4.0, uturn_limit_s=1.0, case1_scales=(1.0,))
    env, _ = envelope.measure_envelope(settings=settings)
    rows = env["turn_vs_bias"]
    stop = env["turn_sweep_stop"]
    assert [r["steer"] for r in rows] == [2.0 * (k + 1) for k in range(len(rows))]
    assert all(r["usable"] for r in rows[:-1]) and not rows[-1]["usable"]
    assert stop["steer"] == rows[-1]["steer"] < 12.0
    assert stop["reason"].startswith(("speed", "CPG"))
    # the tightest usable turn is the last usable command's, not a capped sweep end
    assert env["min_turn_radius_m"] == min(r["radius_m"] for r in rows[:-1])


def test_band_verdicts_name_each_quantity_outside_its_band():
    inside = {"free_speed_mps": 0.13, "min_turn_radius_m": 0.2, "turn_speed_mps": 0.06,
              "uturn_width_m": 0.5, "case1_speed_ratio": 0.6}
    assert envelope.band_verdicts(inside) == []
    lines = envelope.band_verdicts({**inside, "free_speed_mps": 0.155,
                                    "uturn_width_m": math.inf})
    assert len(lines) == 2
    assert lines[0].startswith("free_speed_mps = 0.155: outside robot 0.12-0.14")
    assert lines[1].startswith("uturn_width_m = inf")


@pytest.mark.parametrize(("text", "match"), [
    ("trial,t\nfree,0\n", "header"),
    (",".join(envelope.RECORDING_COLUMNS) + "\nfree," + ",".join(["nan"] * 11) + "\n",
     "non-finite"),
    (",".join(envelope.RECORDING_COLUMNS) + "\nfree,1_0," + ",".join(["0"] * 10) + "\n",
     ":2:"),
])
def test_read_recording_rejects_bad_files(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        envelope.read_recording(path)


def test_envelope_command_writes_strict_json(quick_envelope, tmp_path, monkeypatch):
    import snake.commands.envelope as command
    from snake.cli import main
    from snake.sim.randomization import PhysicsParams

    def measured(physics, settings):
        # the command's measurement is the fixture's (the nominal physics, quick trials):
        # the trials run once per session, the command writes what they gave
        assert physics == PhysicsParams() and settings == envelope.EnvelopeSettings.quick()
        return quick_envelope

    monkeypatch.setattr(command, "measure_envelope", measured)
    out = tmp_path / "env"
    assert main(["envelope", "--quick", "--out", str(out)]) == 0
    data = json.loads((out / "envelope.json").read_text())  # strict: no NaN/Infinity
    assert data["source"] == "sim"
    assert (out / "envelope.png").stat().st_size > 10_000
    rec = out / "envelope_recording.csv"
    assert main(["envelope", "--from-recording", str(rec), "--json",
                 str(tmp_path / "rec.json"), "--out", str(out)]) == 0
    assert json.loads((tmp_path / "rec.json").read_text())["free_speed_mps"] > 0.05
    # a missing recording is an argument error: one line, exit 2 (argparse)
    with pytest.raises(SystemExit) as stop:
        main(["envelope", "--from-recording", str(tmp_path / "missing.csv"), "--out", str(out)])
    assert stop.value.code == 2
    bad = tmp_path / "bad.csv"
    bad.write_text("trial,t\n")
    assert main(["envelope", "--from-recording", str(bad), "--out", str(out)]) == 2
