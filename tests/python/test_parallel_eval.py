"""Parallel evaluation (snake.training.parallel) gives the serial evaluation's trials."""

from __future__ import annotations

import json

import pytest

import snake.cli
import snake.training.evaluate as serial_module
import snake.training.parallel as parallel_module
from snake.control.controllers import load_controller
from snake.training.evaluate import evaluate
from snake.training.parallel import EvalJob, evaluate_jobs


def test_parallel_trials_equal_serial_ones():
    # Shipped C1, obstacle-free level 6: trials end at different, seed-dependent times
    # (measured 8.8-11.7 s for seeds 0-5), so equal float times mean equal episodes, not a
    # shared timeout. Two workers take the seeds in completion order; the results must be
    # identical (==, no tolerance): the same code runs the same seeded episodes.
    serial = evaluate("c1", episodes=3, seed=1, task="free", env_kwargs={"level": 6})
    seen = []
    (par,) = evaluate_jobs([EvalJob("c1", 3, 1, "free", None, {"level": 6})], workers=2,
                           on_trial=lambda m, t: seen.append((m, t.seed)))
    assert par.trials == serial.trials
    assert sorted(seen) == [("c1", 1), ("c1", 2), ("c1", 3)]
    assert any(t.outcome == "success" for t in par.trials)  # a real episode, not a timeout
    assert len({t.time for t in par.trials}) == 3


def test_parallel_jobs_keep_their_order_and_methods():
    jobs = [EvalJob("af-local", 2, 5, "maze", 40), EvalJob("mpf-local", 1, 0, "maze", 40)]
    res = evaluate_jobs(jobs, workers=2)
    assert [r.method for r in res] == ["af-local", "mpf-local"]
    assert [[t.seed for t in r.trials] for r in res] == [[5, 6], [0]]


def test_unknown_method_and_missing_policy_fail_before_the_pool(tmp_path):
    with pytest.raises(ValueError, match="method must be one of"):
        evaluate_jobs([EvalJob("nope", 1)], workers=2)
    with pytest.raises(FileNotFoundError):
        evaluate_jobs([EvalJob("c1", 2, controller_kwargs={"model_path": tmp_path / "x.zip"})],
                      workers=2)


def test_eval_command_workers_give_the_same_json(tmp_path):
    outs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}.json"
        assert snake.cli.main(["eval", "--method", "af-local", "--episodes", "2", "--seed",
                               "3", "--max-steps", "60", "--workers", workers,
                               "--no-progress", "--json", str(out)]) == 0
        outs.append(json.loads(out.read_text()))
    assert outs[0] == outs[1]
    assert [t["seed"] for t in outs[1][0]["trials"]] == [3, 4]


def test_given_controllers_are_used_and_not_loaded_again(monkeypatch):
    # The maze experiment hands over the controllers it loaded for its policy check; the
    # serial run must evaluate those objects and neither path may load a policy again.
    ctrl = load_controller("af-local")
    expected = evaluate("af-local", episodes=2, seed=5, task="maze", max_steps=40)

    def refuse(*_args, **_kwargs):
        raise AssertionError("a given controller was loaded again")

    monkeypatch.setattr(serial_module, "load_controller", refuse)
    monkeypatch.setattr(parallel_module, "load_controller", refuse)
    job = EvalJob("af-local", 2, 5, "maze", 40)
    (serial,) = evaluate_jobs([job], workers=1, controllers=[ctrl])
    assert serial.trials == expected.trials
    # with a pool, the main process's pre-check skips it; the workers (other processes,
    # not patched) load their own copies and give the same trials
    (pooled,) = evaluate_jobs([job], workers=2, controllers=[ctrl])
    assert pooled.trials == expected.trials
    with pytest.raises(ValueError, match="1 controllers for 2 jobs"):
        evaluate_jobs([job, job], workers=1, controllers=[ctrl])
