"""Every script in examples/ runs headless through its ``main(argv)`` with small step counts."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("gymnasium")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_is_tested():
    assert {p.stem for p in EXAMPLES.glob("*.py")} == {"open_loop_gait", "maze_episode_gif"}


def test_open_loop_gait():
    out = _load("open_loop_gait").main(["--seconds", "4"])
    # 4 s from rest at 0.049 m/s average start-up speed (test_sim_physics) ~ 0.1 m;
    # half of it is a safe lower bound, the core coupling would give < 0.03 m
    assert out["distance"] > 0.05


def test_maze_episode_gif(tmp_path):
    out = _load("maze_episode_gif").main(
        [
            "--steps",
            "40",
            "--every",
            "10",
            "--size",
            "64",
            "48",
            "--task",
            "escape",
            "--out",
            str(tmp_path / "e.gif"),
        ]
    )
    assert out["frames"] == 5 and out["path"].stat().st_size > 500
    assert out["max_contact"] > 0.5  # the escape pocket touches 4 bodies from the start
