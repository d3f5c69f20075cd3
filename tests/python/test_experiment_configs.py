"""Experiment settings: the shipped YAML files as the one source of defaults; overrides."""

from __future__ import annotations

import inspect

import pytest
import yaml

from snake.cli import build_parser, main
from snake.experiments import EXPERIMENTS
from snake.experiments.config import dump_config, load_config, settle, shipped_config

RUNNERS = {"maze": "run_maze", "escape": "run_escape", "waypoints": "run_waypoints",
           "training": "run_training", "af-vs-mpf": "run_af_vs_mpf", "bias": "run_bias",
           "contact-traces": "run_contact_traces", "headroom": "run_headroom",
           "stability": "run_stability", "feedback-scale": "run_feedback_scale"}


def _sub(name):
    parser = build_parser()
    exp = next(a for a in parser._actions if getattr(a, "choices", None)
               and "experiment" in a.choices).choices["experiment"]
    return next(a for a in exp._actions if getattr(a, "choices", None)
                and name in a.choices).choices[name]


def _settings(name, *argv):
    sub = _sub(name)
    return load_config(sub, name, sub.parse_args(list(argv)))


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_yaml_keys_are_the_run_function_arguments_with_no_second_default(name):
    import importlib

    fn = getattr(importlib.import_module(f"snake.experiments.{EXPERIMENTS[name]}"), RUNNERS[name])
    params = inspect.signature(fn).parameters
    base, quick = shipped_config(name)
    assert set(base) == set(params) - {"out", "quick", "resume"}  # resume: not a setting
    assert set(quick) <= set(base)
    # every setting defaults to None in Python: the YAML file holds the value
    assert all(params[k].default is None for k in base)


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_shipped_values_pass_the_flags_checks(name):
    base, quick = shipped_config(name)
    # checked by each flag's type and choices, and unchanged by it (Path -> str on dump)
    assert yaml.safe_load(dump_config(name, _settings(name)))[name] == base
    assert yaml.safe_load(dump_config(name, _settings(name, "--quick")))[name] \
        == base | quick


def test_precedence_shipped_file_quick_set_flag(tmp_path):
    cfg = tmp_path / "maze.yml"
    cfg.write_text("maze:\n  goals: 40\n  workers: 2\n  quick:\n    max_steps: 90\n")
    s = _settings("maze", "--config", str(cfg))
    assert (s["goals"], s["workers"], s["max_steps"], s["seed"]) == (40, 2, None, 0)
    # --quick: shipped quick (goals 3, 150 steps), then the file's quick (90 steps)
    s = _settings("maze", "--config", str(cfg), "--quick")
    assert (s["goals"], s["max_steps"], s["workers"]) == (3, 90, 2)
    s = _settings("maze", "--config", str(cfg), "--quick", "--set", "goals=11")
    assert s["goals"] == 11
    s = _settings("maze", "--config", str(cfg), "--set", "goals=11", "--goals", "12",
                  "--set", "methods=[c1, af-local]", "--run", "c1=a.safetensors")
    assert (s["goals"], s["methods"], s["runs"]) == (12, ["c1", "af-local"],
                                                     ["c1=a.safetensors"])


@pytest.mark.parametrize("argv, message", [
    (["--set", "goals=0"], "goals must be an integer >= 1"),
    (["--set", "goals=[1]"], "goals must be a single value"),
    (["--set", "dr=1"], "dr must be true or false"),
    (["--set", "methods=c1"], "methods must be a list"),
    (["--set", "methods=[c9]"], "must be one of"),
    (["--set", "runs=[x=p]"], "expected METHOD=POLICY"),
    (["--set", "seed=null"], "seed must not be null"),
    (["--set", "goalz=3"], "unknown keys ['goalz']"),
    (["--set", "goals"], "--set expects key=value"),
    (["--config", "/nonexistent/maze.yml"], "cannot read --config"),
])
def test_bad_settings_are_one_clear_error(argv, message, capsys):
    with pytest.raises(SystemExit) as err:
        main(["experiment", "maze", *argv, "--print-config"])
    assert err.value.code == 2
    assert message in capsys.readouterr().err


def test_file_of_another_experiment_is_refused(tmp_path, capsys):
    cfg = tmp_path / "x.yml"
    cfg.write_text("escape:\n  trials: 2\n")
    with pytest.raises(SystemExit):
        main(["experiment", "maze", "--config", str(cfg), "--print-config"])
    assert "expected a mapping with the entry 'maze'" in capsys.readouterr().err
    # the file of the experiment with a second one in it: one reader (snake.configfile)
    cfg.write_text("maze:\n  goals: 2\nescape:\n  trials: 2\n")
    with pytest.raises(SystemExit):
        main(["experiment", "maze", "--config", str(cfg), "--print-config"])
    assert "unknown entries ['escape']" in capsys.readouterr().err


def test_print_config_round_trips_through_config(tmp_path, capsys):
    assert main(["experiment", "escape", "--quick", "--c", "0.3", "--print-config"]) == 0
    out = capsys.readouterr().out
    assert yaml.safe_load(out)["escape"]["c_values"] == [0.3]
    cfg = tmp_path / "e.yml"
    cfg.write_text(out)
    again = _settings("escape", "--config", str(cfg))
    assert again == _settings("escape", "--quick", "--c", "0.3")


def test_settle_python_api():
    assert settle("escape", False, {"trials": None})["trials"] == 5
    assert settle("escape", True, {})["trials"] == 1
    assert settle("escape", True, {"trials": 7})["trials"] == 7
    with pytest.raises(TypeError, match="no settings"):
        settle("escape", False, {"goals": 3})
    # a caller changing its settings does not change the shipped ones
    settle("escape", False, {})["methods"].append("c1")
    assert shipped_config("escape")[0]["methods"].count("c1") == 1


def test_run_writes_its_effective_config(tmp_path):
    assert main(["experiment", "bias", "--quick", "--set", "duties=2", "--out",
                 str(tmp_path)]) == 0
    text = (tmp_path / "config.yml").read_text()
    assert "--quick" in text.splitlines()[0]
    saved = yaml.safe_load(text)["bias"]
    assert saved == {"seed": 0, "c": None, "duties": 2, "duration": 40.0, "transient": 15.0}


def test_help_shows_the_shipped_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["experiment", "maze", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "goals per policy (default: 200; --quick: 3)" in text
    assert "control steps per goal (default: the task's; --quick: 150)" in text
