"""snake experiment headroom: C1 alone, fixed feedback rules and their per-goal oracle."""

from __future__ import annotations

import csv

import pytest

pytest.importorskip("pybullet")

from snake.experiments.headroom import BEHAVIOURS, run_headroom, summarize
from snake.training.evaluate import evaluate
from snake.training.train_tasks import obstacle_level_kwargs
from snake.training.validation import VALIDATION_SEED


def _rows(level, outcomes):
    """Trials ``{behaviour: [(outcome, time), ...]}`` on seeds 0, 1, ..."""
    return [{"level": level, "behaviour": b, "seed": k, "outcome": o, "time_s": t}
            for b, trials in outcomes.items() for k, (o, t) in enumerate(trials)]


def test_oracle_takes_the_best_behaviour_per_goal():
    rows = _rows(0, {"none": [("success", 10.0), ("jammed", 3.0), ("jammed", 4.0)],
                     "reflex": [("success", 8.0), ("jammed", 2.0), ("jammed", 5.0)],
                     "mirrored": [("jammed", 1.0), ("success", 20.0), ("jammed", 6.0)],
                     "hold": [("success", 12.0), ("backward", 9.0), ("jammed", 7.0)]})
    summary = {r["behaviour"]: r for r in summarize(rows)}
    oracle = summary["oracle"]
    assert oracle["successes"] == 2 and oracle["goals"] == 3
    assert oracle["gain_over_c1"] == pytest.approx(1 / 3, abs=1e-4)
    assert oracle["only_this"] == 1 and oracle["only_c1"] == 0
    assert oracle["mean_time_to_goal_s"] == pytest.approx((8.0 + 20.0) / 2)  # the fastest
    assert summary["mirrored"]["only_this"] == 1 and summary["mirrored"]["only_c1"] == 1
    assert summary["none"]["gain_over_c1"] == 0


def test_headroom_runs_every_behaviour_on_the_validation_goals(tmp_path):
    summary = run_headroom(tmp_path, goals=2, levels=[0], max_steps=600)
    assert [s["behaviour"] for s in summary] == [*BEHAVIOURS, "oracle"]
    with (tmp_path / "headroom_trials.csv").open() as f:
        trials = list(csv.DictReader(f))
    assert len(trials) == 2 * len(BEHAVIOURS)
    assert {int(t["seed"]) for t in trials} == {VALIDATION_SEED, VALIDATION_SEED + 1}
    by = {s["behaviour"]: s for s in summary}
    assert by["oracle"]["successes"] >= max(by[b]["successes"] for b in BEHAVIOURS)
    # C1 alone and the reflex are snake eval's c1 and af-local on the same goals
    for behaviour, method in (("none", "c1"), ("reflex", "af-local")):
        ref = evaluate(method, 2, VALIDATION_SEED, max_steps=600,
                       env_kwargs=obstacle_level_kwargs(0))
        mine = sorted((t for t in trials if t["behaviour"] == behaviour),
                      key=lambda t: int(t["seed"]))
        assert [t["outcome"] for t in mine] == [t.outcome for t in ref.trials]
    assert (tmp_path / "headroom.png").is_file() and (tmp_path / "config.yml").is_file()


def test_headroom_rejects_unknown_levels(tmp_path):
    with pytest.raises(ValueError, match="obstacle levels"):
        run_headroom(tmp_path, goals=1, levels=[99])
