"""tools/waypoint_physics_step.py: which waypoint runs it re-runs."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import waypoint_physics_step
from snake.experiments.waypoints import COLUMNS


def _write(path: Path, rows: list[dict]) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, restval="")
        writer.writeheader()
        writer.writerows(rows)
    return path


def _row(method, seed, completed, time_s, policy="shipped", task="square", status="ok"):
    return {"task": task, "method": method, "seed": seed, "status": status,
            "completed": int(completed), "time_s": time_s, "policy": policy}


def test_only_runs_that_ended_before_the_limit_without_completing_are_picked(tmp_path):
    shipped = "python/snake/policies/r2_mpf.safetensors"
    a = _write(tmp_path / "a.csv", [
        _row("c1", 1, False, 120.0),            # ran out of time: not a divergence
        _row("c1", 2, True, 45.0),              # completed early, as every success does
        _row("mpf-learning", 3, False, 3.03, shipped),  # ended early: picked, as "shipped"
        _row("mpf-learning", 4, False, 119.95),  # within the last control step: the limit
        {"task": "square", "method": "mpf-local", "seed": 5, "status": "not trained"},
    ])
    b = _write(tmp_path / "b.csv", [
        _row("mpf-learning", 3, False, 3.03),   # the same run in a second file: once
        _row("c1+", 3, False, 10.2, "runs/c1plus_seed1/x.zip", task="triangle"),
    ])
    assert waypoint_physics_step.ended_early([a, b]) == [
        ("mpf-learning", "shipped", "square", 3),
        ("c1+", "runs/c1plus_seed1/x.zip", "triangle", 3)]


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, caplog):
    out = tmp_path / "runs.csv"
    assert waypoint_physics_step.main([str(tmp_path / "none.csv"), "--csv", str(out)]) == 1
    foreign = tmp_path / "maze_trials.csv"
    foreign.write_text("method,policy,seed,outcome,time_s\nc1,shipped,1,success,3.0\n")
    assert waypoint_physics_step.main([str(foreign), "--csv", str(out)]) == 1
    errors = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
    assert len(errors) == 2 and "none.csv" in errors[0]
    assert "not a waypoints.csv (no completed, status, task)" in errors[1]
    assert not out.exists()
    with pytest.raises(SystemExit) as exit_:  # argparse's one-line error
        waypoint_physics_step.main([str(foreign), "--method", "c1", "--csv", str(out)])
    assert exit_.value.code == 2


def test_missing_run_file_is_reported_before_any_run(tmp_path, caplog):
    scenes = _write(tmp_path / "waypoints.csv", [_row("c1", 1, True, 40.0)])
    out = tmp_path / "runs.csv"
    assert waypoint_physics_step.main([str(scenes), "--method", "mpf-learning", "--run",
                                       str(tmp_path / "gone.zip"), "--csv", str(out)]) == 1
    errors = [r.getMessage() for r in caplog.records if r.levelname == "ERROR"]
    assert errors == [f"no policy file {tmp_path / 'gone.zip'}"]
    assert not out.exists()
