"""``snake`` dispatch: a command's module is imported only when that command runs."""

from __future__ import annotations

import json
import subprocess
import sys

from snake.cli import COMMANDS, build_parser, command_words
from snake.experiments import EXPERIMENTS, REPORTS

HEAVY = ("torch", "stable_baselines3", "cv2", "matplotlib")

# Runs ``snake ARGV`` in a fresh interpreter and prints which heavy modules it imported.
_PROBE = f"""
import json, sys
from snake.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as stop:
    code = stop.code
experiments = sorted(m.rsplit(".", 1)[1] for m in sys.modules
                     if m.startswith("snake.experiments.") and m.count(".") == 2)
print(json.dumps({{"code": code, "loaded": [m for m in {HEAVY!r} if m in sys.modules],
                  "experiments": experiments}}))
"""


def _probe(*argv: str, cwd=None) -> dict:
    res = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True,
                         text=True, timeout=300, cwd=cwd)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_help_and_keygen_import_no_learning_or_vision_stack(tmp_path):
    for argv in (["--help"], ["keygen", "--help"], ["markers", "--help"]):
        out = _probe(*argv)
        assert out["code"] == 0, argv
        heavy = set(out["loaded"]) - ({"cv2"} if argv[0] == "markers" else set())
        assert not heavy, (argv, out["loaded"])  # markers draws ArUco bits with cv2
    out = _probe("keygen", "-o", str(tmp_path / "link.key"))
    assert out == {"code": 0, "loaded": [], "experiments": []}
    assert (tmp_path / "link.key").stat().st_size > 0
    # a learning command loads its stack: the probe does see an import
    assert "torch" in _probe("experiment", "training", "--help")["loaded"]


def test_command_list_without_modules_equals_the_full_tree():
    """The lazy listing (names and help lines of :data:`COMMANDS`) is what the commands'
    own parsers register: ``snake --help`` reads the same with every module loaded."""
    full, lazy = build_parser(), build_parser([])
    assert lazy.format_help() == full.format_help()
    sub = next(a for a in full._actions if a.dest == "command")
    assert list(sub.choices) == list(COMMANDS)
    # every command is a module of snake.commands (issue 43: commands in one place)
    assert all(c.module.startswith("snake.commands.") for c in COMMANDS.values())
    # the named command alone gets its full parser, the others stay name-only
    only = next(a for a in build_parser(["keygen"])._actions if a.dest == "command")
    assert "--output" in only.choices["keygen"].format_help()
    assert only.choices["eval"]._actions == []


def test_an_experiment_imports_its_own_module_only():
    out = _probe("experiment", "bias", "--help")
    assert out["code"] == 0
    # config and runner: the shared settings reader and helpers every experiment uses
    assert set(out["experiments"]) - {"config", "runner"} == {"bias"}, out["experiments"]


def test_experiment_list_without_modules_equals_the_full_tree():
    def experiment(parser):
        top = next(a for a in parser._actions if a.dest == "command")
        return top.choices["experiment"]

    full, lazy = experiment(build_parser()), experiment(build_parser(["experiment"]))
    assert lazy.format_help() == full.format_help()
    names = next(a for a in full._actions if a.dest == "experiment").choices
    assert set(names) == set(EXPERIMENTS) | set(REPORTS)
    lazy_names = next(a for a in lazy._actions if a.dest == "experiment").choices
    assert lazy_names["maze"]._actions == []  # listed, its module not imported


def test_command_words_skip_the_options():
    assert command_words(["-v", "experiment", "maze", "--quick"]) == \
        ["experiment", "maze"]
    assert command_words(["--portable-math", "--help"]) == []
