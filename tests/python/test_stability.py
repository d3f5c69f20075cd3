"""``snake experiment stability``: the blow-up scan's trials, counts and files."""

from __future__ import annotations

import csv

import pytest
import yaml

pytest.importorskip("pybullet")

from snake.cli import main
from snake.experiments import stability


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return rows


def test_scan_counts_every_trial_faster_than_the_limit(tmp_path):
    """A 0.1 m/s limit (half the gait's speed) is a blow-up in every moving trial."""
    out = tmp_path / "scan"
    res = stability.run_stability(out, quick=True, methods=["c1", "af-local"],
                                  tasks=["maze", "escape"], seconds=1.5, speed_limit=0.1)
    rows = _read(out / "stability_trials.csv")
    assert tuple(rows[0]) == stability.TRIAL_COLUMNS
    assert len(rows) == 2 * 2 * 2  # tasks x physics x methods, one trial each
    speeds = [float(r["max_body_speed_mps"]) for r in rows]
    # the gait's bodies swing at 0.2-0.9 m/s within 1.5 s (measured), far under 2 m/s
    assert all(0.1 < v < 2.0 for v in speeds)
    assert res["blow_ups"] == sum(v > 0.1 for v in speeds) == len(rows)
    # the undulating chain's sub-joints turn at a few rad/s, far from PyBullet's 100 rad/s clamp
    assert all(0.1 < float(r["max_joint_rate_rad_s"]) < 100.0 for r in rows)
    assert not (out / "stability_trials.partial.csv").exists()
    summary = _read(out / "stability_summary.csv")
    assert {(s["task"], s["physics"]) for s in summary} == {
        (t, p) for t in ("maze", "escape") for p in ("nominal", "dr")}
    assert all(int(s["blow_ups"]) == int(s["trials"]) == 1 for s in summary)
    config = yaml.safe_load((out / "config.yml").read_text())["stability"]
    assert config["speed_limit"] == 0.1 and config["contact"] == "compliant"


def test_rigid_contact_is_the_other_model():
    """``contact: rigid`` builds the robot without PyBullet contact stiffness."""
    row = stability.stability_trial("c1", "escape", "nominal", "rigid", 3, 0.2, 2.0)
    from snake.training import parallel

    env = parallel._WORKER_STATE[("stability", "c1", "escape", "nominal", "rigid")][1]
    robot = env.sim.robot
    dyn = env.sim.client.getDynamicsInfo(robot.body_id, robot.joint_ids[0])
    assert dyn[9] < 0  # PyBullet reports -1: no contact stiffness set
    assert row["steps"] == 6 and not row["blew_up"]


def test_cli_rejects_unknown_task(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["experiment", "stability", "--tasks", "pond"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_a_stopped_scan_resumes_where_it_stopped(tmp_path, monkeypatch):
    """Ctrl-C after 3 of 4 trials keeps them; --resume runs only the fourth."""
    out = tmp_path / "scan"
    kwargs = dict(quick=True, methods=["c1"], tasks=["maze"], trials=2, seconds=0.3)
    real = stability.stability_trial
    ran = []

    def stop_after_three(*call):
        if len(ran) == 3:
            raise KeyboardInterrupt
        ran.append(call)
        return real(*call)

    monkeypatch.setattr(stability, "stability_trial", stop_after_three)
    with pytest.raises(KeyboardInterrupt):
        stability.run_stability(out, **kwargs)
    assert len(_read(out / "stability_trials.partial.csv")) == 3
    with pytest.raises(ValueError, match="settings differ"):
        stability.run_stability(out, resume=True, **{**kwargs, "seconds": 0.5})
    ran.clear()
    monkeypatch.setattr(stability, "stability_trial", lambda *c: ran.append(c) or real(*c))
    res = stability.run_stability(out, resume=True, **kwargs)
    assert len(ran) == 1 and len(res["trials"]) == 4
    assert sorted((r["physics"], r["seed"]) for r in res["trials"]) == [
        ("dr", 50000), ("dr", 50001), ("nominal", 50000), ("nominal", 50001)]


def test_resume_refuses_a_foreign_partial_file(tmp_path):
    out = tmp_path / "scan"
    stability.run_stability(out, quick=True, methods=["c1"], tasks=["maze"], seconds=0.3)
    (out / "stability_trials.partial.csv").write_text(
        ",".join(stability.TRIAL_COLUMNS) + "\nmaze,nominal,c1,7,0.1,False,1.0,goal,1.0,3\n")
    with pytest.raises(ValueError, match="do not run"):
        stability.run_stability(out, quick=True, methods=["c1"], tasks=["maze"],
                                seconds=0.3, resume=True)


def _escape_top_speed(method: str, seed: int, robot, randomization: bool, seconds: float):
    """The largest rigid-body speed [m/s] after any control step of one escape trial."""
    import numpy as np

    from snake.control.controllers import load_controller
    from snake.control.episodes import run_episode
    from snake.experiments.runner import dr_env_kwargs, make_task_env
    from snake.sim.randomization import PhysicsParams

    ctrl = load_controller(method)
    env = make_task_env(ctrl, "escape", c=stability.ESCAPE_C, physics=PhysicsParams(robot=robot),
                        **dr_env_kwargs(randomization))
    speeds = []

    def on_step(_info, _reward):
        speeds.append(float(np.hypot(*env.sim.robot.state.vel.T).max()))

    try:
        run_episode(env, ctrl, seed, round(seconds * 30), until="success", on_step=on_step)
    finally:
        env.close()
    return max(speeds)


def test_velocity_clamp_out_of_reach_removes_the_traced_dr_divergence():
    """Escape seed 50002 with its Table II draw (10.7 psi, ground friction 0.30), MPF-local.

    With the model's clamp (PyBullet's default, 100 rad/s) the trial diverges at 0.87 s
    (6.65 m/s, docs/history/2026-12-25-dr-divergence-trace.md): the clamp clips one
    sub-joint's unconstrained prediction and the chain behind it whips. With the clamp out
    of reach (1e4) the same 1.5 s stay a gait (1.49 m/s measured).
    """
    from snake.sim.robot import RobotParams

    clamped = _escape_top_speed("mpf-local", 50002, RobotParams(), True, 1.5)
    free = _escape_top_speed("mpf-local", 50002, RobotParams(max_joint_velocity=1.0e4), True,
                             1.5)
    # the divergence (6.65 m/s on the host of the trace) depends on the host's bits: a host
    # whose trajectory never reaches the clamp gives the same speed in both runs
    assert clamped >= free
    assert free < 2.0
