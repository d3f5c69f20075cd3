"""tools/paired_returns.py: two checkpoints of a run on the same training episodes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

# on sys.path, not loaded from its file: the tool's spawned workers import it by name
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import paired_returns
from snake.experiments.training import quick_train


def test_paired_summary_numbers() -> None:
    start = np.array([10.0, 10.0, 10.0, 10.0])
    end = np.array([11.0, 12.0, 13.0, 8.0])
    s = paired_returns.paired_summary(start, end)
    assert (s["start_mean"], s["end_mean"], s["diff_mean"]) == (10.0, 11.0, 1.0)
    assert (s["diff_median"], s["worse"], s["episodes"]) == (1.5, 1, 4)
    # a bootstrap mean of the differences lies between their extremes, around their mean
    assert -2.0 <= s["diff_low"] < 1.0 < s["diff_high"] <= 3.0
    assert s == paired_returns.paired_summary(start, end)  # seeded: repeats


def test_one_checkpoint_against_itself_differs_by_nothing(tmp_path: Path, capsys) -> None:
    """Same episodes and same draws: the pairing is exact, in both modes."""
    run = quick_train("af-learning", tmp_path / "run", seed=0)
    (run / "recipe.json").write_text(json.dumps(
        {"task": "r2", "c1_path": "snake/policies/c1.safetensors", "feedback": "af"}))
    csv = tmp_path / "returns.csv"
    result = paired_returns.main([str(run), "--episodes", "2", "--max-steps", "40",
                                  "--workers", "2", "--csv", str(csv)])
    for mode in ("sto", "det"):
        s = result[mode]
        assert s["episodes"] == 2 and s["start_mean"] == s["end_mean"] != 0.0
        assert s["diff_low"] == s["diff_high"] == s["worse"] == 0
    rows = csv.read_text().splitlines()
    assert rows[0] == ",".join(paired_returns.COLUMNS) and len(rows) == 1 + 2 * 2 * 2
    sto = {r.split(",")[3]: float(r.split(",")[4]) for r in rows[1:] if ",sto," in r}
    assert sto["200"] != sto["201"]  # the two episodes are different episodes
    assert "worse in 0/2" in capsys.readouterr().out


def test_refuses_a_directory_without_checkpoints(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as err:
        paired_returns.main([str(tmp_path)])
    assert err.value.code == 2


@pytest.mark.parametrize(("recipe", "message"), [
    ('{"task": "c1"}', "task 'c1'; this tool compares r2 and c1+ runs"),
    ('{"task": "r2"}', "recipe.json: no c1_path, feedback"),
    ("not json", "recipe.json: not JSON"),
    ('{"task": "c1+", "failure": "stop"}', "recipe.json: failure 'stop', expected"),
])
def test_refuses_a_recipe_it_cannot_build_before_starting_workers(
        tmp_path: Path, capsys, recipe: str, message: str) -> None:
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "ckpt_000000000000.zip").write_bytes(b"")
    (tmp_path / "recipe.json").write_text(recipe)
    with pytest.raises(SystemExit) as err:
        paired_returns.main([str(tmp_path), "--episodes", "1"])
    assert err.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("recorded", "rule"), [
    ({}, "resample"), ({"failure": None}, "resample"), ({"failure": "terminate"}, "terminate")])
def test_episodes_follow_the_runs_failure_rule(recorded: dict, rule: str) -> None:
    env = paired_returns.make_training_env({"task": "c1+", **recorded})
    try:
        assert env.unwrapped.config.failure == rule
    finally:
        env.close()


@pytest.mark.parametrize("name", ["../recipe.json", "ckpt_000000099999.zip"])
def test_refuses_a_start_that_is_not_one_of_the_run_checkpoints(tmp_path: Path, capsys,
                                                                name: str) -> None:
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "ckpt_000000000000.zip").write_bytes(b"")
    (tmp_path / "recipe.json").write_text('{"task": "c1+"}')
    with pytest.raises(SystemExit) as err:
        paired_returns.main([str(tmp_path), "--start", name, "--episodes", "1"])
    assert err.value.code == 2
    assert f"{name!r} is not a checkpoint of" in capsys.readouterr().err


def test_refuses_a_checkpoint_it_cannot_load_before_starting_workers(tmp_path: Path,
                                                                     capsys) -> None:
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "ckpt_000000000000.zip").write_bytes(b"not a zip")
    (tmp_path / "recipe.json").write_text('{"task": "c1+"}')
    with pytest.raises(SystemExit) as err:
        paired_returns.main([str(tmp_path), "--episodes", "1"])
    assert err.value.code == 2
    assert "ckpt_000000000000.zip: cannot load" in capsys.readouterr().err
