"""``snake experiment feedback-scale``: the closed-loop choice of the feedback gain."""

from __future__ import annotations

import csv
import json

import pytest

import snake.cli
from snake.experiments.feedback_scale import ALL_LEVELS, choose_gain, oracle_trials, summarize


def _rows(gain, form, level, outcomes):
    return [{"gain": gain, "form": form, "level": level, "seed": 100 + i, "outcome": o,
             "time_s": 10.0 + i} for i, o in enumerate(outcomes)]


def test_summary_pools_forms_and_levels_and_compares_with_c1():
    rows = (_rows("", "none", 0, ["success", "jammed", "jammed", "success"])
            + _rows("", "none", 4, ["jammed"] * 4)
            + _rows(0.2, "af", 0, ["success"] * 4) + _rows(0.2, "af", 4, ["success", "jammed",
                                                                           "jammed", "jammed"])
            + _rows(0.2, "mpf", 0, ["success"] * 3 + ["backward"])
            + _rows(0.2, "mpf", 4, ["jammed"] * 4)
            + _rows(1.0, "af", 0, ["success"] * 4) + _rows(1.0, "af", 4, ["success"] * 2
                                                          + ["jammed"] * 2)
            + _rows(1.0, "mpf", 0, ["jammed"] * 4) + _rows(1.0, "mpf", 4, ["jammed"] * 4))
    summary = summarize(rows)
    pooled = {(s["gain"], s["form"]): s for s in summary if s["level"] == ALL_LEVELS}
    assert pooled[("", "none")]["successes"] == 2 and pooled[("", "none")]["goals"] == 8
    af02 = pooled[(0.2, "af")]
    assert af02["successes"] == 5 and af02["gain_over_c1"] == pytest.approx(3 / 8)
    # Wilson 95 % interval of 5 / 8, by hand: centre (5 + 1.92) / 11.84, half-width
    # 1.96 sqrt(5 * 3 / 8 + 0.96) / 11.84
    assert (af02["wilson_low"], af02["wilson_high"]) == pytest.approx((0.3057, 0.8632), abs=1e-3)
    assert pooled[(0.2, "mpf")]["backward"] == 1
    per_level = [s for s in summary if s["gain"] == 1.0 and s["form"] == "af"
                 and s["level"] == 4]
    assert per_level[0]["successes"] == 2 and per_level[0]["gain_over_c1"] == pytest.approx(0.5)
    # pooled reflex success: gain 0.2 (5 + 3) / 16, gain 1.0 (6 + 0) / 16
    chosen = choose_gain(summary)
    assert chosen["gain"] == 0.2 and chosen["pooled"] == {"0.2": 0.5, "1.0": 0.375}


def test_oracle_takes_per_goal_the_best_of_c1_and_the_reflexes_at_the_gain():
    rows = (_rows("", "none", 0, ["success", "jammed", "jammed", "jammed"])
            + _rows(0.2, "af", 0, ["jammed", "success", "jammed", "jammed"])
            + _rows(0.2, "mpf", 0, ["success", "jammed", "jammed", "backward"])
            + _rows(1.0, "af", 0, ["jammed", "jammed", "success", "jammed"]))
    rows[8]["time_s"] = 5.0  # MPF reaches goal 0 faster than C1 alone (10 s)
    oracle = oracle_trials(rows, 0.2)
    # goals 0 and 1 reached (gain 1.0's goal 2 is not in the oracle's set)
    assert [t["outcome"] for t in oracle] == ["success", "success", "jammed", "jammed"]
    assert oracle[0]["time_s"] == 5.0 and {t["form"] for t in oracle} == {"oracle"}
    summary = summarize(rows + oracle)
    pooled = {(s["gain"], s["form"]): s for s in summary if s["level"] == ALL_LEVELS}
    assert pooled[(0.2, "oracle")]["gain_over_c1"] == pytest.approx(0.25)
    assert choose_gain(summary)["gain"] == 0.2  # the oracle takes no part in the choice


def test_a_tie_goes_to_the_smaller_gain():
    rows = (_rows("", "none", 0, ["jammed"] * 2)
            + _rows(0.5, "af", 0, ["success", "jammed"]) + _rows(0.5, "mpf", 0, ["jammed"] * 2)
            + _rows(0.1, "af", 0, ["jammed"] * 2) + _rows(0.1, "mpf", 0, ["success", "jammed"]))
    assert choose_gain(summarize(rows))["gain"] == 0.1


def test_quick_run_writes_the_choice(tmp_path):
    out = tmp_path / "fs"
    assert snake.cli.main(["experiment", "feedback-scale", "--quick", "--out", str(out)]) == 0
    chosen = json.loads((out / "chosen.json").read_text())
    assert chosen["gain"] in (0.2, 1.0)
    with open(out / "feedback_scale_trials.csv") as f:
        trials = list(csv.DictReader(f))
    # quick: C1 alone + 2 gains x 2 forms, 1 level, 2 goals each
    assert len(trials) == (1 + 2 * 2) * 2
    assert {t["form"] for t in trials} == {"none", "af", "mpf"}
    assert (out / "feedback_scale.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
