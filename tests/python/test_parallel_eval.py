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

#: Jobs of the one pool the tests below share (a pool starts fresh interpreters, which
#: costs more than these trials): two short maze jobs and the shipped C1 on free goals.
POOLED_JOBS = (EvalJob("af-local", 2, 5, "maze", 40), EvalJob("mpf-local", 1, 0, "maze", 40),
               EvalJob("c1", 2, 1, "free", None, {"level": 6}))


@pytest.fixture(scope="module")
def pooled():
    """AF-local's loaded controller, the pool's results for POOLED_JOBS and the trials it
    reported as ``(method, seed)``. AF-local's controller is handed over, and the main
    process refuses to load it again (its pre-check must skip a given controller)."""
    ctrl = load_controller("af-local")
    real_load = parallel_module.load_controller

    def load_others(method, *args, **kwargs):
        if method == "af-local":
            raise AssertionError("a given controller was loaded again")
        return real_load(method, *args, **kwargs)

    seen = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(parallel_module, "load_controller", load_others)
        results = evaluate_jobs(list(POOLED_JOBS), workers=2, controllers=[ctrl, None, None],
                                on_trial=lambda m, t: seen.append((m, t.seed)))
    return ctrl, results, seen


def test_parallel_trials_equal_serial_ones(pooled):
    # Shipped C1, obstacle-free level 6: trials end at different, seed-dependent times
    # (measured 8.6 s and 6.3 s for seeds 1 and 2), so equal float times mean equal
    # episodes, not a shared timeout. Two workers take the seeds in completion order; the
    # results must be identical (==, no tolerance): the same code runs the same seeded
    # episodes.
    serial = evaluate("c1", episodes=2, seed=1, task="free", env_kwargs={"level": 6})
    _, (*_, par), seen = pooled
    assert par.trials == serial.trials
    assert sorted(s for s in seen if s[0] == "c1") == [("c1", 1), ("c1", 2)]
    assert any(t.outcome == "success" for t in par.trials)  # a real episode, not a timeout
    assert len({t.time for t in par.trials}) == 2


def test_parallel_jobs_keep_their_order_and_methods(pooled):
    _, res, seen = pooled
    assert [r.method for r in res] == ["af-local", "mpf-local", "c1"]
    assert [[t.seed for t in r.trials] for r in res] == [[5, 6], [0], [1, 2]]
    assert sorted(seen) == sorted((r.method, t.seed) for r in res for t in r.trials)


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


def test_given_controllers_are_used_and_not_loaded_again(pooled, monkeypatch):
    # The maze experiment hands over the controllers it loaded for its policy check; the
    # serial run must evaluate those objects and neither path may load a policy again.
    ctrl, (pooled_af, *_), _ = pooled
    expected = evaluate("af-local", episodes=2, seed=5, task="maze", max_steps=40)

    def refuse(*_args, **_kwargs):
        raise AssertionError("a given controller was loaded again")

    monkeypatch.setattr(serial_module, "load_controller", refuse)
    monkeypatch.setattr(parallel_module, "load_controller", refuse)
    job = POOLED_JOBS[0]
    (serial,) = evaluate_jobs([job], workers=1, controllers=[ctrl])
    assert serial.trials == expected.trials
    # with a pool (the fixture's), the main process's pre-check skipped it; the workers
    # (other processes, not patched) loaded their own copies and gave the same trials
    assert pooled_af.trials == expected.trials
    with pytest.raises(ValueError, match="1 controllers for 2 jobs"):
        evaluate_jobs([job, job], workers=1, controllers=[ctrl])
