"""``snake experiment ...`` in --quick mode: files, CSV columns, real numbers, determinism."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from snake.analysis.stats import wilson_interval
from snake.cli import main
from snake.control.registry import available_policies, policy_path
from snake.control.settings import policy_settings
from snake.experiments import af_vs_mpf, bias, contact_traces, escape, maze, training, waypoints
from snake.experiments.config import shipped_config
from snake.experiments.runner import NOT_TRAINED

#: Policy each method needs (C1 is needed by all but C1+).
_NEEDS = {"c1": "c1", "af-local": "c1", "mpf-local": "c1", "af-learning": "r2_af",
          "mpf-learning": "r2_mpf", "c1+": "c1+"}


#: A quick run's 150 control steps at the shipped policies' period [s].
QUICK_SECONDS = 150 * policy_settings(policy_path("c1")).control_dt

def _trained(method: str) -> bool:
    have = set(available_policies())
    return _NEEDS[method] in have and "c1" in have


def _read(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return reader.fieldnames, list(reader)


def _run(*argv) -> None:
    assert main(["experiment", *argv]) == 0


@pytest.fixture(scope="module")
def escape_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("escape")
    _run("escape", "--quick", "--seed", "3", "--out", str(out))
    return out


def test_escape_outputs(escape_out):
    assert (escape_out / "escape_times.png").stat().st_size > 5000
    cols, rows = _read(escape_out / "escape_trials.csv")
    assert tuple(cols) == escape.TRIAL_COLUMNS
    assert {r["method"] for r in rows} == set(shipped_config("escape")[0]["methods"])
    diverged, fractions = [], []
    for r in rows:
        if not _trained(r["method"]):
            assert r["status"] == NOT_TRAINED and r["success"] == ""
            continue
        assert r["seed"] == "3"
        if r["status"] == "diverged":
            # the contact solver's rare blowup in a wedged pose (1 of 600 maze goals; here
            # MPF-learning, c = 0.5, seen on an AMD EPYC host, not on an earlier one): the trial
            # is reported as such, and ends early without a success
            diverged.append(r)
            assert r["success"] == "0" and float(r["sim_time_s"]) < QUICK_SECONDS
            continue
        assert r["status"] == "ok"
        # quick: 150 control steps of the policies' period unless the goal was reached first
        finished = r["success"] == "1"
        assert float(r["sim_time_s"]) == pytest.approx(float(r["finish_time_s"]) if finished
                                                       else QUICK_SECONDS, abs=1e-6)
        # the robot starts in the pocket, 0.2-0.6 m from the goal, touching cans; MPF's large
        # strokes (Remark 1) can swing it off them for much of the quick run's 5 s (MPF-local
        # at c = 0.5: 0.26 on the 2026-12-23 host, the other trials 0.70-0.89)
        assert 0.05 < float(r["min_distance_m"]) < 0.8
        assert float(r["contact_fraction"]) > 0.1
        fractions.append(float(r["contact_fraction"]))
    assert np.median(fractions) > 0.5  # most robots stay pressed on the cans
    assert len(diverged) <= 1
    cols, summary = _read(escape_out / "escape_summary.csv")
    assert tuple(cols) == escape.SUMMARY_COLUMNS
    assert len(summary) == 2 * len(shipped_config("escape")[0]["methods"])


def test_escape_c_reaches_the_cpg(escape_out):
    """c = 0.2 and 0.5 give different runs on the same pocket (the c hook is live)."""
    _, rows = _read(escape_out / "escape_trials.csv")
    by = {(r["method"], r["c"]): r for r in rows if r["status"] == "ok"}
    assert by, "no trained method ran"
    for (method, c), r in by.items():
        if c == "0.2" and (method, "0.5") in by:  # not when the c = 0.5 run diverged
            other = by[(method, "0.5")]
            assert (r["min_distance_m"], r["final_distance_m"]) != (
                other["min_distance_m"], other["final_distance_m"])


def test_escape_deterministic(escape_out, tmp_path):
    methods = [m for m in ("af-local", "mpf-local") if _trained(m)] or ["c1"]
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    for out, seed in ((a, 3), (b, 3), (c, 4)):
        escape.run_escape(out, seed=seed, quick=True, methods=tuple(methods), c_values=(0.5,),
                          max_steps=60)
    text_a = (a / "escape_trials.csv").read_text()
    assert text_a == (b / "escape_trials.csv").read_text()
    assert text_a != (c / "escape_trials.csv").read_text()


def test_escape_dr_randomizes_each_trial_from_its_seed(tmp_path):
    # --dr (the targets are judged with it too): Table II's draw changes the run on the
    # same pocket, and the draw comes from the trial's seed, so a rerun repeats it
    runs = {}
    for name, dr in (("nominal", False), ("dr", True), ("dr_again", True)):
        escape.run_escape(tmp_path / name, seed=3, quick=True, methods=("c1",),
                          c_values=(0.5,), max_steps=60, dr=dr)
        _, (row,) = _read(tmp_path / name / "escape_trials.csv")
        runs[name] = row
    moved = ("min_distance_m", "final_distance_m", "contact_fraction")
    assert [runs["dr"][k] for k in moved] != [runs["nominal"][k] for k in moved]
    assert runs["dr"] == runs["dr_again"]
    assert "dr: true" in (tmp_path / "dr" / "config.yml").read_text()


def test_contact_traces(tmp_path):
    _run("contact-traces", "--quick", "--methods", "c1", "af-local", "mpf-local", "c1+",
         "--out", str(tmp_path))
    cols, summary = _read(tmp_path / "traces_summary.csv")
    assert tuple(cols) == contact_traces.SUMMARY_COLUMNS
    by = {r["method"]: r for r in summary}
    for method in ("c1", "af-local", "mpf-local", "c1+"):
        if not _trained(method):
            assert by[method]["status"] == NOT_TRAINED
            assert not (tmp_path / f"traces_{method.replace('+', 'plus')}.csv").exists()
            continue
        stem = method.replace("+", "plus")
        assert (tmp_path / f"traces_{stem}.png").is_file()
        tcols, trace = _read(tmp_path / f"traces_{stem}.csv")
        assert tuple(tcols) == contact_traces.trace_columns()
        assert len(trace) == 150
        z = np.array([[float(row[f"z{i}"]) for i in range(1, 5)] for row in trace])
        assert np.abs(z).max() == pytest.approx(float(by[method]["max_abs_z"]), rel=1e-5)
        assert np.abs(z).max() > 0.1  # the CPG oscillates
    if _trained("c1"):
        # C1 has no sensory feedback; the local reflex reacts to the pocket's contacts
        assert float(by["c1"]["mean_abs_p"]) == 0.0
        assert float(by["af-local"]["mean_abs_p"]) > 0.05
        assert float(by["mpf-local"]["mean_abs_p"]) > 0.05


def test_dense_obstacles_keep_targets_and_start_free():
    from snake.sim.world import waypoints as figure

    rng = np.random.default_rng(0)
    pts = figure("square", size=1.0, heading=0.3)
    heading = float(np.arctan2(*(pts[1] - pts[0])[::-1]))
    cans = waypoints.dense_obstacles(rng, pts, heading)
    assert len(cans) > 30
    d = np.linalg.norm(cans[:, None] - pts[None], axis=2)
    assert d.min() > 0.22
    # nothing on the 0.6 m behind the start point (where the robot's body lies)
    back = pts[0] - np.linspace(0, 0.6, 25)[:, None] * np.array([np.cos(heading),
                                                                  np.sin(heading)])
    assert np.linalg.norm(cans[:, None] - back[None], axis=2).min() > 0.12


def test_waypoints(tmp_path):
    _run("waypoints", "--quick", "--seed", "1", "--out", str(tmp_path))
    assert (tmp_path / "waypoints_paths.png").is_file()
    cols, rows = _read(tmp_path / "waypoints.csv")
    assert tuple(cols) == waypoints.COLUMNS
    assert {(r["task"], r["method"]) for r in rows} == {
        (t, m) for t in waypoints.TASKS for m in shipped_config("waypoints")[0]["methods"]}
    for r in rows:
        if not _trained(r["method"]):
            assert r["status"] == NOT_TRAINED
            continue
        # the env's figures return to the start corner: square 4 targets, triangle 3
        assert r["targets"] == {"square": "4", "triangle": "3"}[r["task"]]
        assert int(r["n_obstacles"]) > 20
        assert float(r["time_s"]) == pytest.approx(QUICK_SECONDS)
        assert 0.0 < float(r["path_length_m"]) < 1.7  # < 0.33 m/s for 5 s


def test_waypoints_in_free_space(tmp_path):
    # --cans none: the env's own obstacle-free figure (C1's free-space square runs)
    _run("waypoints", "--quick", "--seed", "1", "--methods", "c1", "--tasks", "square",
         "--cans", "none", "--out", str(tmp_path))
    _, (row,) = _read(tmp_path / "waypoints.csv")
    assert (row["task"], row["method"], row["targets"]) == ("square", "c1", "4")
    assert row["n_obstacles"] == "0" and float(row["contact_fraction"]) == 0.0
    assert float(row["time_s"]) == pytest.approx(QUICK_SECONDS)
    assert "cans: none" in (tmp_path / "config.yml").read_text()
    # a bad value from the Python API is refused before anything is written
    with pytest.raises(ValueError, match="cans must be one of"):
        waypoints.run_waypoints(tmp_path / "bad", quick=True, cans="sparse")
    assert not (tmp_path / "bad").exists()


def test_waypoints_summary_pairs_methods_with_c1_on_shared_seeds():
    def row(method, seed, done, task="square"):
        return {"task": task, "method": method, "seed": seed, "status": "ok",
                "targets": 4, "targets_reached": 4 if done else 1, "completed": done,
                "time_s": 40.0 if done else 120.0, "n_failures": 0 if done else 10}

    c1 = [row("c1", s, d) for s, d in enumerate([True, False, False, True, False])]
    af = [row("af-local", s, d) for s, d in enumerate([True, True, True, False, True])]
    # a seed C1 never ran and a method that was not trained: in no pairing, no rate
    af.append(row("af-local", 9, False))
    skipped = {"task": "square", "method": "mpf-local", "seed": 0, "status": NOT_TRAINED}
    summary = {s["method"]: s for s in waypoints.summarize([*c1, *af, skipped])}
    assert set(summary) == {"c1", "af-local"}
    ref, s = summary["c1"], summary["af-local"]
    assert (ref["trials"], ref["completed"], ref["only_method"]) == (5, 2, "")
    assert (s["trials"], s["completed"], s["mean_time_s"]) == (6, 4, 40.0)
    assert (s["wilson_low"], s["wilson_high"]) == tuple(round(v, 4)
                                                        for v in wilson_interval(4, 6))
    assert s["mean_targets_reached"] == pytest.approx((4 * 4 + 2 * 1) / 6)
    # seeds 1, 2, 4 only AF-local completed, seed 3 only C1: 3 : 1, p = 2 * 5 / 16
    assert (s["only_method"], s["only_c1"], s["mcnemar_p"]) == (3, 1, 0.625)
    # two policies of one method: counts summed, p the larger of the two pairings
    # (4 : 0 gives 0.125, 2 : 1 gives 1), not the pooled 6 : 1's 0.125
    strong = [row("af-local", s, True) for s in range(5)]
    for r in strong:
        r["policy"] = "a.zip"
    even = [row("af-local", s, d) for s, d in enumerate([False, True, False, True, False])]
    for r in even:
        r["policy"] = "b.zip"
    strong_c1 = [row("c1", s, d) for s, d in enumerate([True, False, False, False, False])]
    two = {s["method"]: s for s in waypoints.summarize([*strong_c1, *strong, *even])}
    assert (two["af-local"]["policies"], two["af-local"]["only_method"],
            two["af-local"]["only_c1"], two["af-local"]["mcnemar_p"]) == (2, 6, 1, 1.0)


def test_waypoints_trials_in_workers_match_serial_runs(tmp_path):
    if not _trained("af-local"):
        pytest.skip("C1 not shipped")
    # 60 control steps per run (quick: 150): the runs only have to be the same numbers
    common = ("waypoints", "--quick", "--seed", "4", "--trials", "2", "--tasks", "square",
              "--methods", "c1", "af-local", "--max-steps", "60")
    _run(*common, "--workers", "2", "--out", str(tmp_path / "pool"))
    _run(*common, "--out", str(tmp_path / "serial"))
    _, rows = _read(tmp_path / "pool" / "waypoints.csv")
    assert [(r["method"], r["seed"]) for r in rows] == [
        ("c1", "4"), ("c1", "5"), ("af-local", "4"), ("af-local", "5")]
    # a run rebuilds its scene and controller state from its seed: the same numbers in a
    # worker process as here, and two seeds give two scenes
    assert rows == _read(tmp_path / "serial" / "waypoints.csv")[1]
    assert rows[0]["n_obstacles"] != rows[1]["n_obstacles"] or (
        rows[0]["path_length_m"] != rows[1]["path_length_m"])
    _, summary = _read(tmp_path / "pool" / "waypoints_summary.csv")
    assert [(s["method"], s["trials"]) for s in summary] == [("c1", "2"), ("af-local", "2")]
    assert summary[0]["mcnemar_p"] == "" and summary[1]["mcnemar_p"] != ""
    assert (tmp_path / "pool" / "waypoints_completed.png").stat().st_size > 5000
    assert "trials: 2" in (tmp_path / "pool" / "config.yml").read_text()


def test_waypoints_run_several_policies_of_a_method(tmp_path):
    if not _trained("c1"):
        pytest.skip("C1 not shipped")
    files = []
    for copy in ("a", "b"):  # the shipped C1 (weights and metadata) as two policy files
        (tmp_path / copy).mkdir()
        for part in (policy_path("c1"), policy_path("c1").with_suffix(".json")):
            shutil.copy(part, tmp_path / copy / part.name)
        files.append(str(tmp_path / copy / policy_path("c1").name))
    base = ("waypoints", "--quick", "--seed", "2", "--tasks", "triangle", "--methods", "c1")
    _run(*base, "--out", str(tmp_path / "shipped"))
    _run(*base, *(f"--run=c1={f}" for f in files), "--out", str(tmp_path / "runs"))
    _, (shipped,) = _read(tmp_path / "shipped" / "waypoints.csv")
    _, rows = _read(tmp_path / "runs" / "waypoints.csv")
    assert shipped["policy"] == "shipped" and [r["policy"] for r in rows] == files
    # two copies of the shipped file: two policies, each the shipped run value for value
    for r in rows:
        assert {k: v for k, v in r.items() if k != "policy"} == {
            k: v for k, v in shipped.items() if k != "policy"}
    _, (summary,) = _read(tmp_path / "runs" / "waypoints_summary.csv")
    assert (summary["policies"], summary["trials"], float(summary["policy_std"])) == ("2", "2", 0.0)
    with pytest.raises(SystemExit):  # not METHOD=POLICY: argparse's one-line error
        main(["experiment", *base, "--run", "c1", "--out", str(tmp_path / "bad")])
    assert not (tmp_path / "bad").exists()
    # a missing policy file: an error before anything is written to --out
    with pytest.raises(FileNotFoundError, match="no policy file"):
        waypoints.run_waypoints(tmp_path / "missing", quick=True, methods=["c1"],
                                runs=[f"c1={tmp_path / 'none.zip'}"])
    assert not (tmp_path / "missing").exists()


def test_training_quick(tmp_path):
    _run("training", "--quick", "--out", str(tmp_path))
    assert (tmp_path / "training_scores.png").is_file()
    cols, curves = _read(tmp_path / "training_curves.csv")
    assert tuple(cols) == training.CURVE_COLUMNS
    runs = {(r["method"], r["run"]) for r in curves}
    for method, stem in training.RUN_STEMS.items():
        assert {(method, f"{stem}_seed0"), (method, f"{stem}_seed1")} <= runs
        # the training driver logged both 64-step rollouts (64-step episodes)
        steps = sorted(int(r["steps"]) for r in curves if r["run"] == f"{stem}_seed0")
        assert steps == [64, 128]
    assert all(np.isfinite(float(r["score"])) for r in curves)
    cols, summary = _read(tmp_path / "training_summary.csv")
    assert tuple(cols) == training.SUMMARY_COLUMNS
    by = {r["method"]: r for r in summary}
    for method in training.LOCAL:
        assert by[method]["kind"] == "evaluation"
        assert by[method]["status"] == ("ok" if _trained(method) else NOT_TRAINED)
    assert by["af-learning"]["n_runs"] == "2"


def test_training_reads_runs_and_reports_missing(tmp_path):
    runs = training.find_runs(tmp_path / "nothing_here")
    assert runs == {m: [] for m in training.LEARNED}
    with pytest.raises(ValueError, match="METHOD=DIR"):
        training.find_runs(tmp_path, ["r2=foo"])


def test_af_vs_mpf(tmp_path):
    _run("af-vs-mpf", "--quick", "--out", str(tmp_path / "a"))
    af_vs_mpf.run_af_vs_mpf(tmp_path / "b", quick=True)
    for side in af_vs_mpf.SIDES:
        assert (tmp_path / "a" / f"remark1_{side}.png").is_file()
    for name in ("remark1_pulses.csv", "remark1_summary.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    cols, summary = _read(tmp_path / "a" / "remark1_summary.csv")
    assert tuple(cols) == af_vs_mpf.SUMMARY_COLUMNS
    by = {(r["side"], r["form"]): r for r in summary}
    for side in ("e", "f"):
        # Remark 1: MPF overshoots more and recovers later than AF
        assert float(by[(side, "mpf")]["mean_overshoot"]) > float(
            by[(side, "af")]["mean_overshoot"]) + 0.5
        assert float(by[(side, "mpf")]["mean_recovery_delay_s"]) > float(
            by[(side, "af")]["mean_recovery_delay_s"])
        assert int(by[(side, "af")]["n_pulses"]) == 2


def test_bias(tmp_path):
    _run("bias", "--quick", "--out", str(tmp_path / "a"))
    bias.run_bias(tmp_path / "b", quick=True)
    assert (tmp_path / "a" / "proposition1.png").is_file()
    for name in ("proposition1_runs.csv", "proposition1_summary.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    cols, runs = _read(tmp_path / "a" / "proposition1_runs.csv")
    assert tuple(cols) == bias.RUN_COLUMNS and len(runs) == 9
    cols, (summary,) = _read(tmp_path / "a" / "proposition1_summary.csv")
    assert tuple(cols) == bias.SUMMARY_COLUMNS
    # the relation is linear, and p moves the bias more than u (the paper's point)
    assert float(summary["r_squared"]) > 0.99
    assert float(summary["fit_p"]) > 3 * float(summary["fit_u"]) > 0


def test_maze_quick_pools_policies_with_wilson_intervals(tmp_path):
    shipped = policy_path("c1")
    copies = []
    for name in ("a", "b"):  # two "seeds": copies of the shipped C1 with its metadata
        (tmp_path / name).mkdir()
        for f in (shipped, shipped.with_suffix(".json")):
            shutil.copy(f, tmp_path / name / f.name)
        copies.append(str(tmp_path / name / shipped.name))
    _run("maze", "--quick", "--seed", "5", "--methods", "c1", "af-local",
         "--run", f"c1={copies[0]}", "--run", f"c1={copies[1]}",
         "--run", f"af-local={copies[0]}", "--workers", "2", "--out", str(tmp_path))
    _, trials = _read(tmp_path / "maze_trials.csv")
    _, rows = _read(tmp_path / "maze_summary.csv")
    summary = {r["method"]: r for r in rows}
    assert set(summary) == {"c1", "af-local"}
    # two copies of the shipped C1: 2 policies x 3 goals, identical outcomes (deterministic)
    c1_trials = [t for t in trials if t["method"] == "c1"]
    assert len(c1_trials) == 6 and int(summary["c1"]["policies"]) == 2
    assert [t["outcome"] for t in c1_trials[:3]] == [t["outcome"] for t in c1_trials[3:]]
    assert float(summary["c1"]["policy_std"]) == 0.0
    # AF-local's policy is its C1: the given copy runs, not the shipped file
    assert {t["policy"] for t in trials if t["method"] == "af-local"} == {copies[0]}
    for row in summary.values():
        k, n = int(row["successes"]), int(row["goals"])
        low, high = wilson_interval(k, n)
        assert float(row["wilson_low"]) == pytest.approx(low, abs=1e-4)
        assert float(row["wilson_high"]) == pytest.approx(high, abs=1e-4)
    assert (tmp_path / "maze_success.png").stat().st_size > 0


def test_maze_missing_policy_is_reported_before_anything_is_written(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    (out / "config.yml").write_text("kept\n")  # an earlier run's folder keeps its settings
    with pytest.raises(FileNotFoundError, match="no policy file"):
        maze.run_maze(out, quick=True, methods=["c1"], runs=[f"c1={tmp_path / 'none.zip'}"])
    assert [f.name for f in out.iterdir()] == ["config.yml"]
    assert (out / "config.yml").read_text() == "kept\n"


def test_wilson_interval_matches_the_textbook_values():
    # 8 of 10 at 95 %: (0.4902, 0.9433) (Wilson 1927; Newcombe 1998, Table I)
    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
