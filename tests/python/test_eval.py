"""Evaluation (snake.training.evaluate), `snake eval` and the maze demo, on shipped policies."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

import snake.cli
from snake.control.controllers import Controller
from snake.control.maze_demo import run_maze_demo
from snake.control.registry import policy_path
from snake.control.settings import policy_settings
from snake.training.evaluate import (
    EvalResult,
    Trial,
    evaluate,
    evaluate_controller,
    format_table,
)
from snake.training.train_tasks import JAM_GRACE_S


class _ConstantTonic(Controller):
    """Scripted controller: constant tonic input and option (a reference, not learned)."""

    def __init__(self, method: str, tonic: float, option: int) -> None:
        super().__init__(method)
        self.tonic, self.option = tonic, option
        # the settings of the shipped C1 (50 Hz), so trial times below are in its steps
        self.settings = policy_settings(policy_path("c1"))

    def reset(self, seed=None) -> None:
        pass

    def act(self, obs, info=None) -> dict:
        a = {"tonic": np.full(4, self.tonic, np.float32), "option": self.option}
        if np.asarray(obs).size == 19:
            a["termination"] = np.zeros(1, np.float32)
        return a


def test_trial_rules_on_a_scripted_controller():
    # Constant tonic input, fastest K_f option, obstacle-free level 0 (radius 0.5 m,
    # goals +-10 deg ahead): no steering, so some goals are missed; every trial must end
    # in exactly one of the rule outcomes and never with a jam inside the grace time.
    ctrl = _ConstantTonic("c1", 0.0, 0)
    res = evaluate_controller(ctrl, episodes=4, seed=0, task="free", max_steps=600)
    assert res.n == 4
    for t in res.trials:
        assert t.outcome in ("success", "jammed", "backward", "diverged", "timeout")
        if t.outcome == "jammed":  # the env's jam_grace: no jam in the first 3 s
            assert t.time > JAM_GRACE_S
        if t.outcome == "timeout":
            assert t.time == pytest.approx(600 * ctrl.settings.control_dt)
    assert res.count("success") + res.count("jammed") + res.count("backward") + res.count(
        "timeout") + res.count("diverged") == 4


def test_summary_and_table():
    r = EvalResult("af-local", "maze", [Trial(0, "success", 10.0), Trial(1, "jammed", 5.0),
                                        Trial(2, "success", 20.0), Trial(3, "timeout", 60.0)])
    assert r.success_rate == 0.5
    assert r.mean_time_to_goal == 15.0
    s = r.summary()
    assert s["jammed"] == 1 and s["timeout"] == 1 and s["episodes"] == 4
    table = format_table([r])
    assert "af-local" in table and "50%" in table and "15.0" in table


def test_shipped_c1_reaches_obstacle_free_goals():
    # Level 6 (1.0-1.5 m, +-45 deg, radius 0.15 m), nominal physics, seeds 0-5. Measured
    # for the shipped C1: 40 of 40 trials (seeds 1000-1039) in 7.0 s mean, seeds 0-5 all in
    # 6.3-8.6 s.
    # >= 5 of 6 leaves room for platform-level physics differences; a 90 % policy passes
    # with P = 0.89, a broken one (a steering P-controller at K_f = 0.5 reaches 20 %) fails.
    res = evaluate("c1", episodes=6, seed=0, task="free", env_kwargs={"level": 6})
    assert res.count("success") >= 5, res.summary()
    # a 1.0-1.5 m goal cannot be reached in < 3 s at the C1 gait's 0.21 m/s free speed
    assert 3.0 < res.mean_time_to_goal < 20.0


def test_eval_command_prints_table_and_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    # --workers 1: the trials run in this process (a pool of fresh interpreters costs more
    # than the trials; test_parallel_eval.py checks that a pool gives the same JSON)
    code = snake.cli.main(["eval", "--method", "af-local", "--episodes", "2", "--seed", "3",
                           "--max-steps", "150", "--workers", "1", "--json", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "af-local" in text and "success" in text and "jammed" in text
    data = json.loads(out.read_text())
    assert data[0]["method"] == "af-local" and data[0]["episodes"] == 2
    assert [t["seed"] for t in data[0]["trials"]] == [3, 4]
    for t in data[0]["trials"]:
        # 150 steps = 5 s from rest: the COM moves (> 5 cm) but no faster than the model's
        # fastest free gait (0.33 m/s at K_f 0.25, docs/controllers.md)
        assert 0.05 < t["path_length_m"] < 0.33 * t["time"]
        assert t["mean_speed_mps"] == pytest.approx(t["path_length_m"] / t["time"])
    assert data[0]["mean_speed_mps"] == pytest.approx(
        np.mean([t["mean_speed_mps"] for t in data[0]["trials"]]))


def test_trial_path_length_is_the_com_path():
    """The path length sums the COM's step displacements: at least the COM's net
    displacement (triangle inequality) and within 10 % of it on a goal nearly straight
    ahead, where the COM sways a few cm across its path."""
    from snake.control.controllers import load_controller
    from snake.training.evaluate import run_trial

    ctrl = load_controller("c1")
    env = ctrl.make_env(task="free", level=0)  # 1.2-1.5 m goals within +-10 deg
    coms = []
    trial = run_trial(env, ctrl, seed=0, on_reset=lambda i: coms.append(i["com"]),
                      on_step=lambda i, r: coms.append(i["com"]))
    env.close()
    assert trial.outcome == "success"
    net = float(np.hypot(*(coms[-1] - coms[0])))
    assert net > 0.5  # it went somewhere
    assert net <= trial.path_length_m < 1.1 * net  # measured 1.06 (K_f 0.5: 14 cm head weave)
    steps = np.diff(np.asarray(coms), axis=0)
    assert trial.path_length_m == pytest.approx(np.hypot(steps[:, 0], steps[:, 1]).sum())
    # every control step ran at one of C1's K_f options, each change counted
    options = {f"{k:g}" for k in ctrl.settings.kf_options}
    assert set(trial.kf_steps) <= options and sum(trial.kf_steps.values()) == len(coms) - 1
    assert 0 <= trial.kf_switches < len(coms) - 1


def test_option_usage_summary():
    r = EvalResult("c1", "free", [Trial(0, "success", 1.0, 0.1, {"0.5": 20, "0.75": 10}, 2),
                                  Trial(1, "success", 1.0, 0.1, {"0.5": 30}, 0)])
    assert r.kf_share == {"0.5": pytest.approx(50 / 60, abs=1e-4),  # rounded to 4 places
                          "0.75": pytest.approx(10 / 60, abs=1e-4)}
    assert r.kf_switches_per_goal == 1.0
    assert r.summary()["kf_share"]["0.5"] == pytest.approx(0.8333, abs=1e-4)


def test_eval_without_the_jam_rule(tmp_path):
    """``--no-jam-rule``: the jam window outlasts the episode, so no trial ends "jammed"."""
    from snake.commands.evaluate import NO_JAM_WINDOW_S
    from snake.envs.open_loop import OpenLoopEnv
    from snake.sim.world import OBSTACLE_DIAMETER

    # the stall against a can of test_envs.py that jams at 0.9 s: not with the long window
    can = np.array([[-0.235, 0.025 + 0.003 + OBSTACLE_DIAMETER / 2]])
    env = OpenLoopEnv(obstacles=can, jam_time=NO_JAM_WINDOW_S)
    env.reset(seed=0)
    for _ in range(80):
        *_, info = env.step(np.r_[np.zeros(4), 10.0, np.zeros(8)])
        assert info["failure"] is None
    env.close()
    out = tmp_path / "r.json"
    assert snake.cli.main(["eval", "--method", "af-local", "--episodes", "2", "--seed", "3",
                           "--max-steps", "150", "--no-jam-rule", "--workers", "1",
                           "--json", str(out)]) == 0
    trials = json.loads(out.read_text())[0]["trials"]
    assert len(trials) == 2 and all(t["outcome"] != "jammed" for t in trials)


def test_eval_command_needs_one_selection():
    assert snake.cli.main(["eval", "--episodes", "1"]) == 1


def test_maze_demo_writes_png_and_gif(tmp_path):
    res = run_maze_demo(tmp_path, method="af-local", seed=0, max_steps=120, frame_every=40)
    png = res["png"].read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])
    assert width >= 600 and height >= 500
    assert res["gif"].read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    # 120 steps at the policy's 30 Hz = 4 s: before the 360-step backward rule, and the jam
    # rule needs a can touched
    assert res["outcome"] in ("success", "timeout")
    assert res["time"] == pytest.approx(120 * policy_settings("c1").control_dt)


def test_episode_scores_count_goals_of_whole_episodes():
    from snake.control.controllers import load_controller
    from snake.training.evaluate import episode_scores

    # 30 s obstacle-free episodes at level 0 (1.2-1.5 m goals): measured 4 goals and no
    # failure in each of seeds 0 and 1 (about 7 s per goal); >= 2 per episode leaves
    # room for platform-level physics differences but not for a broken policy.
    res = episode_scores(load_controller("c1"), episodes=2, seed=0, task="free")
    assert res["episodes"] == 2 and len(res["returns"]) == 2
    assert min(res["goals_reached"]) >= 2
    # measured 1000.5 +- 4.7: the attraction reward w_att v.(p_g - p) summed while
    # approaching 4 goals, plus 4 goal rewards of 2 each (level 0)
    assert res["mean_return"] > 300


def test_demo_default_maze_seed_is_the_documented_one(tmp_path, monkeypatch, capsys):
    """``snake demo`` runs MAZE_DEMO_SEED unless --seed is given; --cpg keeps seed 0."""
    import snake.control.maze_demo as maze_demo
    from snake.commands import demo

    seen = []

    def fake(out, method, seed, gif):
        seen.append(seed)
        return {"method": method, "seed": seed, "success": True, "outcome": "success",
                "time": 1.0, "contact_steps": 0, "png": out / "x.png", "gif": None}

    monkeypatch.setattr(maze_demo, "run_maze_demo", fake)
    assert snake.cli.main(["demo", "--out", str(tmp_path), "--no-gif"]) == 0
    assert snake.cli.main(["demo", "--out", str(tmp_path), "--no-gif", "--seed", "7"]) == 0
    assert seen == [demo.MAZE_DEMO_SEED, 7]
    assert f"(seed {demo.MAZE_DEMO_SEED})" in capsys.readouterr().out


def test_table_prints_a_dash_for_a_mean_over_no_trials():
    # no success: no time to goal; a trial of no time: no speed
    r = EvalResult("c1", "maze", [Trial(0, "jammed", 0.0, 0.0)])
    row = format_table([r]).splitlines()[2].split()
    assert row[:4] == ["c1", "maze", "1", "0%"]
    assert row[4] == "\u2013" and row[5] == "\u2013" and "nan" not in format_table([r])


def test_eval_all_lists_c1_first(capsys):
    # 15 control steps (0.5 s) from rest: no method reaches a goal, so every time is "\u2013"
    code = snake.cli.main(["eval", "--all", "--episodes", "1", "--max-steps", "15",
                           "--workers", "1", "--no-progress"])
    assert code == 0
    rows = capsys.readouterr().out.splitlines()[2:]
    assert [r.split()[0] for r in rows] == ["c1", "af-local", "mpf-local", "af-learning",
                                            "mpf-learning", "c1+"]
    assert all(r.split()[4] == "\u2013" for r in rows)
