"""tools/c1_teacher_levels.py: the steering teacher on free-space goals at a K_f option."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import c1_teacher_levels


def test_teacher_reaches_level_zero_goals_at_each_end_of_the_options(capsys) -> None:
    # level 0: 1.2-1.5 m goals within +-10 deg, accepting radius 0.5 m. Measured on seeds
    # 1000-1039: 40 of 40 at K_f 0.35 (5.9 s mean); 2 goals leave no room for a miss, and
    # a goal 1.2 m away takes > 3 s at the gait's <= 0.33 m/s
    assert c1_teacher_levels.main(["--kf", "0.5", "0.75", "--levels", "0", "--goals", "2",
                                   "--seed", "1000"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(r["kf"], r["level"]) for r in rows] == [(0.5, 0), (0.75, 0)]
    for r in rows:
        assert r["reached"] == r["goals"] == 2 and r["outcomes"] == {"success": 2}
        assert 3.0 < r["mean_time_to_goal_s"] < 30.0
    # the faster option gets there sooner (0.155 vs 0.118 m/s free speed, docs/sim.md)
    assert rows[0]["mean_time_to_goal_s"] < rows[1]["mean_time_to_goal_s"]


def test_a_k_f_outside_the_options_is_refused(capsys) -> None:
    with pytest.raises(SystemExit):
        c1_teacher_levels.main(["--kf", "0.3"])
    assert "not among C1's K_f options" in capsys.readouterr().err
