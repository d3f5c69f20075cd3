"""Watching episodes (snake.control.viewer): labelled frames, held last frame, Rerun logs,
real-time pacing, and that watching does not change a trial."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

import snake.cli
import snake.control.viewer as viewer_mod
from snake.control.controllers import load_controller
from snake.control.viewer import EpisodeViewer, RealTimePacer
from snake.envs.rendering import label_frame
from snake.training.evaluate import run_trial


def test_label_frame_writes_text_only_in_its_band():
    frame = np.full((240, 320, 3), 200, np.uint8)
    out = label_frame(frame, ["t =   1.0 s", "af-local", "success"])
    assert out.shape == frame.shape and out.dtype == np.uint8
    assert (frame == 200).all()  # a copy: the input is untouched
    band = 3 * (round(24 * 0.35) + 4) + 6
    assert (out[band:] == 200).all()  # below the band: the image as rendered
    top = out[:band]
    assert (top == 255).any() and (top < 200).any()  # white text on the darkened band
    assert not np.array_equal(label_frame(frame, ["a"]), label_frame(frame, ["b"]))


def test_video_frames_are_labelled_and_the_last_is_held(tmp_path):
    ctrl = load_controller("af-local")
    env = ctrl.make_env("maze", render_mode="rgb_array")
    v = EpisodeViewer(env, "af-local", video=True, frame_every=20, hold_s=1.0)
    try:
        v.start(3)
        trial = run_trial(env, ctrl, 3, 60, on_step=v.on_step, on_reset=v.on_reset)
        v.end(trial.outcome, trial.time)
        path = v.save(tmp_path / "v.mp4")
    finally:
        v.close()
        env.close()
    # reset frame + steps 20, 40, 60 + the held last frame for 1 s at 1 / (20 steps)
    held = round(1.0 * v.fps)
    assert len(v.frames) == 1 + 3 + held
    assert all(np.array_equal(f, v.frames[-1]) for f in v.frames[-held:])
    assert not np.array_equal(v.frames[0][:40], v.frames[1][:40])  # the time label moves on
    import imageio.v2 as imageio

    reader = imageio.get_reader(path)
    try:
        assert reader.count_frames() == len(v.frames)
    finally:
        reader.close()


def test_watching_does_not_change_the_trial(tmp_path):
    # shipped C1, obstacle-free level 6, seed 0: reaches its goal (measured 8.8 s); the
    # trial with video and a Rerun log must be exactly the trial without them
    plain, watched = tmp_path / "plain.json", tmp_path / "watched.json"
    base = ["eval", "--method", "c1", "--task", "free", "--level", "6", "--episodes", "1",
            "--no-progress", "--workers", "1"]
    assert snake.cli.main([*base, "--json", str(plain)]) == 0
    rrd = tmp_path / "run.rrd"
    assert snake.cli.main([*base, "--json", str(watched), "--mp4", str(tmp_path / "w.mp4"),
                           "--rerun", str(rrd)]) == 0
    a, b = (json.loads(p.read_text()) for p in (plain, watched))
    assert a == b and a[0]["trials"][0]["outcome"] == "success"
    assert (tmp_path / "w.mp4").stat().st_size > 10_000

    from rerun.chunk import RrdReader

    rows: dict[str, list] = {}
    for ch in RrdReader(rrd).stream():
        batch = ch.to_record_batch()
        if "step" not in batch.schema.names:
            rows.setdefault(ch.entity_path, [])
            continue
        data = batch.column(batch.schema.names[-1]).to_pylist()
        rows.setdefault(ch.entity_path, []).extend(zip(batch.column("step").to_pylist(),
                                                       data, strict=True))
    for name in ("/world/cans", "/world/goal", "/world/robot/spine", "/world/robot/contacts",
                 "/contact/N/B5", "/cpg/z/L4", "/tonic/u_e/L1", "/tonic/u_f/L4", "/events"):
        assert name in rows, sorted(rows)
    steps = round(a[0]["trials"][0]["time"] / load_controller("c1").settings.control_dt)
    z = sorted(rows["/cpg/z/L1"])
    assert len(z) == steps + 1  # the reset and every step
    # the CPG starts at rest and oscillates: the logged z is the env's, not a constant
    assert z[0][1] == [0.0] and np.std([v[0] for _, v in z]) > 0.05
    # tonic inputs are split u_e + u_f = u_max (actuation.tonic_inputs)
    ue = dict(rows["/tonic/u_e/L2"])
    uf = dict(rows["/tonic/u_f/L2"])
    s = sorted(ue)[len(ue) // 2]
    assert ue[s][0] + uf[s][0] == pytest.approx(load_controller("c1").settings.u_max, rel=1e-9)


def test_pacer_sleeps_until_the_wall_clock_catches_up(monkeypatch):
    clock = [100.0]
    slept = []

    def sleep(dt):
        slept.append(dt)
        clock[0] += dt

    monkeypatch.setattr(viewer_mod.time, "monotonic", lambda: clock[0])
    monkeypatch.setattr(viewer_mod.time, "sleep", sleep)
    pacer = RealTimePacer(speed=2.0)
    clock[0] += 0.1  # the step took 0.1 s of wall time
    assert pacer.wait(1.0) == pytest.approx(0.4)  # 1 s simulated at 2x = 0.5 s of wall time
    clock[0] += 1.0  # a slow step: behind, no sleep
    assert pacer.wait(1.5) == 0.0
    assert slept == [pytest.approx(0.4)]
    with pytest.raises(ValueError):
        RealTimePacer(0.0)


def test_watch_options_need_one_method_and_an_rrd_path(tmp_path):
    assert snake.cli.main(["eval", "--all", "--mp4", str(tmp_path / "a.mp4")]) == 1
    assert snake.cli.main(["eval", "--method", "c1", "--rerun", str(tmp_path / "a.txt")]) == 1


def test_gui_without_a_display_is_one_clear_error(monkeypatch, tmp_path):
    # PyBullet's GUI would print "cannot connect to X server" and end the process
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert snake.cli.main(["eval", "--method", "af-local", "--episodes", "1", "--gui"]) == 1
    assert snake.cli.main(["demo", "--out", str(tmp_path), "--gui"]) == 1
    assert snake.cli.main(["run", "--robot", "sim", "--gui", "--duration", "1"]) == 1
    # --gui shows the simulation: not a real robot
    assert snake.cli.main(["run", "--robot", "udp://127.0.0.1:9", "--gui",
                           "--duration", "1"]) == 1


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb (tools/test.sh installs it)")
def test_gui_eval_on_a_virtual_display_gives_the_same_trials(tmp_path):
    """``snake eval --gui`` on Xvfb: the GUI client, the followed camera and the paced loop
    run, and the trials are those of the headless evaluation."""
    base = ["eval", "--method", "af-local", "--episodes", "1", "--seed", "2", "--max-steps",
            "40", "--workers", "1", "--no-progress"]
    assert snake.cli.main([*base, "--json", str(tmp_path / "plain.json")]) == 0
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", sys.executable, "-m", "snake.cli",
           *base, "--gui", "--speed", "4", "--json", str(tmp_path / "gui.json")]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "af-local" in res.stdout
    assert json.loads((tmp_path / "gui.json").read_text()) == \
        json.loads((tmp_path / "plain.json").read_text())
