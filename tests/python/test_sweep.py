"""``snake sweep`` on a local Ray: tiny eval and train sweeps, checked against ``snake eval``."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import pytest

import snake.cli
from snake.commands.sweep import seed_range
from snake.training.evaluate import evaluate

ray = pytest.importorskip("ray", reason="the optional extra soft-snake-cpg[ray]")


@pytest.fixture(scope="module")
def local_ray():
    # two CPUs: the tasks of a sweep run side by side, and the test stays light on the
    # machine; the sweep uses this Ray as it is and leaves it running
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_seed_ranges():
    assert seed_range("3") == [3]
    assert seed_range("0-4") == [0, 1, 2, 3, 4]
    for bad in ("4-1", "a-b", "-1", "0-20000"):
        with pytest.raises(argparse.ArgumentTypeError):
            seed_range(bad)


def test_eval_sweep_equals_snake_eval(local_ray, tmp_path):
    # Sweep seed 1 x 2 DR settings of the shipped C1 on obstacle-free level 6 goals, 2
    # episodes of 60 control steps each (2 s: all time out, but each trial's path length is
    # a seed- and physics-dependent float): each task's trials must be exactly those of
    # `snake eval`'s evaluation of the same trial seeds, 2 and 3 (sweep seed x episodes)
    out = tmp_path / "sweep"
    assert snake.cli.main(["sweep", "eval", "--method", "c1", "--task", "free", "--level", "6",
                           "--seeds", "1", "--episodes", "2", "--dr", "both",
                           "--max-steps", "60", "--out", str(out), "--no-progress"]) == 0
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["method"], r["seed"], r["dr"]) for r in rows] == [
        ("c1", "1", "False"), ("c1", "1", "True")]
    data = json.loads((out / "summary.json").read_text())
    for dr in (False, True):
        env_kwargs = {"level": 6}
        if dr:
            from snake.sim.randomization import DomainRandomization

            env_kwargs["randomization"] = DomainRandomization()
        ref = evaluate("c1", episodes=2, seed=2, task="free", max_steps=60,
                       env_kwargs=env_kwargs)
        got = [t for r in data if r["dr"] == dr for t in r["trials"]]
        assert got == ref.summary()["trials"]
        assert len({t["path_length_m"] for t in got}) == 2  # two seeds, two episodes
    # DR changes the physics: the same seeds do not give the same episodes
    paths = {r["dr"]: [t["path_length_m"] for t in r["trials"]] for r in data}
    assert paths[True] != paths[False]
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_train_sweep_trains_and_evaluates_each_seed(local_ray, tmp_path):
    out = tmp_path / "sweep"
    assert snake.cli.main(["sweep", "train", "--method", "c1", "--seeds", "0-1", "--steps",
                           "512", "--n-envs", "2", "--vec-env", "dummy", "--warm-start",
                           "none", "--episodes", "1", "--task", "free", "--max-steps", "20",
                           "--out", str(out), "--no-progress"]) == 0
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["seed"] for r in rows] == ["0", "1"]
    for r in rows:
        assert r["kind"] == "train" and int(r["num_timesteps"]) >= 512
        assert (out / "runs" / f"c1_s{r['seed']}" / "checkpoints").is_dir()
        assert r["checkpoint"].endswith(".zip") and r["timeout"] == "1"  # 20 steps: 0.4 s
    # two seeds, two different policies: their checkpoints differ
    a, b = (Path(r["checkpoint"]).read_bytes() for r in rows)
    assert a != b


def test_unknown_sweep_method_is_one_clear_error(local_ray, tmp_path):
    assert snake.cli.main(["sweep", "train", "--method", "af-local", "--out",
                           str(tmp_path / "s")]) == 1
