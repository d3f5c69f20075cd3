"""What the ``snake`` command prints: plain ``--help`` with defaults, no PyBullet banner."""

from __future__ import annotations

import os
import subprocess
import sys

from snake.cli import _walk_parsers, build_parser, main, plain_text


def test_plain_text_removes_rst_markup():
    assert plain_text("``snake eval`` runs :func:`~snake.training.evaluate.evaluate`") == \
        "snake eval runs evaluate"
    assert plain_text(":mod:`snake.envs` and :class:`Env <snake.envs.base.SnakeEnv>`") == \
        "snake.envs and Env"


def test_every_help_is_plain_text_with_defaults(monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    parser = build_parser()
    n = 0
    for p in _walk_parsers(parser):
        text = p.format_help()
        assert "``" not in text and ":mod:`" not in text and ":func:`" not in text, p.prog
        assert ":class:`" not in text and ":data:`" not in text, p.prog
        # width 100: every line fits except a table of the experiment list and usage words
        for line in text.splitlines():
            assert len(line) <= 100 or "=====" in line, (p.prog, line)
        n += 1
    assert n >= 15  # every sub-command was walked (19 in December 2026)
    sub = {a.dest: a for a in parser._actions}["command"].choices
    help_eval = sub["eval"].format_help()
    assert "--episodes EPISODES trials (goals) per method (default: 50)" in " ".join(
        help_eval.split())
    assert "(default: maze)" in " ".join(help_eval.split()) or "default: maze" in help_eval
    # a store_true flag and an option with a None default show no "(default: ...)"
    assert "(default: False)" not in help_eval and "default: None" not in help_eval
    # reflowed docstring paragraphs: the train epilogue is one paragraph, not cut mid-line
    help_train = " ".join(sub["train"].format_help().split())
    assert "where snake experiment training looks for it" in help_train
    # an example list: every command starts its own line, also after an example that
    # runs over two lines (was: joined into the example before it)
    lines = sub["train"].format_help().splitlines()
    for example in ("snake train c1 --seed 0", "snake train r2 --feedback af",
                    "snake train c1+ --run-dir", "snake train r2 --config my_r2.yml",
                    "snake train c1 --print-config"):
        assert any(line.startswith(example) for line in lines), example
    assert any(line.startswith("snake eval --all --dr")
               for line in sub["eval"].format_help().splitlines())


def test_no_pybullet_banner_in_commands():
    """``snake eval`` connects PyBullet (import banner on stderr, "argv[0]=" on stdout)."""
    cmd = [sys.executable, "-m", "snake.cli", "eval", "--method", "c1", "--task", "free",
           "--episodes", "2", "--max-steps", "3", "--workers", "2", "--no-progress"]
    # buffered, as for a user piping the output: unbuffered C stdio (PYTHONUNBUFFERED) hid
    # a banner that sat in C's stdout buffer until exit
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                         env={**env, "OMP_NUM_THREADS": "1"})
    assert res.returncode == 0, res.stderr
    assert "c1" in res.stdout  # the table is still printed
    for banner in ("pybullet build time", "argv[0]"):
        assert banner not in res.stdout and banner not in res.stderr


def test_tick_advances_the_open_bar_only(capsys):
    from snake.progress import expect, progress_bar, tick

    tick()  # no bar open: nothing happens, nothing printed
    expect(5)
    with progress_bar(None, "work", enabled=True, unit="items") as bar:
        expect(4)
        for _ in range(3):
            tick(text="item")
        task = bar._progress.tasks[0]
        assert (task.completed, task.total, task.description) == (3, 4, "item")
    with progress_bar(2, "off", enabled=False) as bar:
        tick()  # the disabled bar swallows the tick
    out, err = capsys.readouterr()
    assert out == ""  # the bar is on stderr: stdout keeps the command's results
    assert "3/4" in err and "items" in err


def test_long_commands_run_inside_a_bar_their_work_advances(tmp_path, capsys, monkeypatch):
    import snake.progress
    from snake.cli import _PROGRESS

    names = {p.prog for p in _walk_parsers(build_parser())}
    assert set(_PROGRESS) <= names
    monkeypatch.setattr(snake.progress, "_is_terminal", lambda stream: True)
    assert main(["envelope", "--quick", "--out", str(tmp_path / "env")]) == 0
    err = capsys.readouterr().err
    # one tick per scripted trial (free_kf*, free, turn_s*, uturn*, case*, pegs*): the
    # quick envelope runs 9 (measured); the bar ends with its count as the total
    import re

    m = re.search(r"(\d+)/(\d+) trials", err)
    assert m and m.group(1) == m.group(2) and int(m.group(1)) >= 5, err[-500:]


def test_experiment_rows_print_as_a_table():
    from snake.experiments.runner import format_rows

    text = format_rows([{"method": "af-local", "c": 0.2, "success": True, "times": [1.0]},
                        {"method": "c1", "c": float("nan"), "success": False, "times": []}])
    lines = text.splitlines()
    assert lines[0].split() == ["method", "c", "success"]  # lists stay in the CSV / JSON
    assert lines[2].split() == ["af-local", "0.200", "yes"]
    assert lines[3].split() == ["c1", "nan", "no"]
    assert set(lines[1]) == {"-"} and format_rows([]) == "(no results)"
