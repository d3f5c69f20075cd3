"""Help texts: one default format, help on every option, a clean ``snake experiment
--help``, help and docs agreeing with the configs (issue 44, point 7)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

import snake.cli
from snake.training.train_tasks import RECIPES

ROOT = Path(__file__).resolve().parents[2]


def _options():
    """(command, option string, action) of every option of every command."""
    def walk(parser, path):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from walk(sub, f"{path} {name}")
            elif action.option_strings and not isinstance(
                    action, argparse._HelpAction | argparse._VersionAction):
                yield path, action.option_strings[-1], action

    return list(walk(snake.cli.build_parser(), "snake"))


def test_every_option_has_help():
    missing = [f"{cmd} {opt}" for cmd, opt, a in _options() if not a.help]
    assert not missing, missing


def test_one_default_format():
    # the formatter appends "(default: X)"; hand-written ones must read the same
    other = [f"{cmd} {opt}: {a.help}" for cmd, opt, a in _options()
             if re.search(r"\(default [^:]|; default [^:]", a.help or "")]
    assert not other, "\n".join(other)


def test_experiment_help_lists_each_experiment_once_without_a_table(capsys):
    with pytest.raises(SystemExit):
        snake.cli.main(["experiment", "--help"])
    text = capsys.readouterr().out
    assert not [line for line in text.splitlines() if line.lstrip().startswith("==")]
    from snake.commands.experiment import HELP

    for name in HELP:
        assert len(re.findall(rf"^\s+{re.escape(name)}(\s|$)", text, re.M)) == 1, name


def test_train_help_and_docs_agree_with_the_recipes(capsys):
    options = {opt: a for cmd, opt, a in _options() if cmd == "snake train"}
    # the defaults come from the recipe: the help names the key, not a number of its own
    for opt, key in (("--n-envs", "n_envs"), ("--checkpoint-every", "checkpoint_every")):
        assert key in options[opt].help and not re.search(r"\d", options[opt].help), opt
    assert snake.cli.main(["train", "c1", "--print-config"]) == 0
    printed = capsys.readouterr().out
    for task, recipe in RECIPES.items():
        for key in ("n_envs", "checkpoint_every"):
            assert recipe[key] == RECIPES["c1"][key], (task, key)  # one number for the docs
        assert f"checkpoint_every: {recipe['checkpoint_every']}" in printed
    docs = (ROOT / "docs" / "controllers.md").read_text()
    stated = re.search(r"a checkpoint every `checkpoint_every` env steps\s+of the recipe "
                       r"\(([\d ]+) in every shipped recipe", docs)
    assert stated, "docs/controllers.md: the checkpoint interval sentence"
    assert int(stated.group(1).replace(" ", "")) == RECIPES["c1"]["checkpoint_every"]
