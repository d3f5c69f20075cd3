"""Every command's result table on stdout, one ``wrote DIR/{files}`` line, logs on stderr
(issue 44, point 6)."""

from __future__ import annotations

import logging

import snake.cli


def test_maze_prints_its_table_and_the_files_it_wrote(tmp_path, capsys, caplog):
    out = tmp_path / "maze"
    # one goal of 30 control steps: the pipeline, not a result
    with caplog.at_level(logging.INFO):
        code = snake.cli.main(["experiment", "maze", "--quick", "--set", "methods=[af-local]",
                               "--set", "goals=1", "--set", "max_steps=30", "--out", str(out)])
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["method", "policies", "goals"]
    assert lines[2].split()[:3] == ["af-local", "1", "1"]
    assert lines[-1] == (f"wrote {out}/{{config.yml, maze_success.png, maze_summary.csv, "
                         "maze_trials.csv}")
    assert [line.startswith("wrote") for line in lines].count(True) == 1
    assert "af-local (shipped): 0 / 1 goals" in caplog.text  # the log stays a log


def test_the_written_line_lists_the_files_sorted(tmp_path):
    from snake.commands.experiment import written_line

    assert written_line(tmp_path, [tmp_path / "b.png", tmp_path / "a.csv"]) == \
        f"wrote {tmp_path}/{{a.csv, b.png}}"


def test_envelope_prints_its_numbers_and_files_on_stdout(tmp_path, capsys):
    out = tmp_path / "env"
    assert snake.cli.main(["envelope", "--quick", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    rows = dict(line.split(None, 1) for line in captured.out.splitlines()[:4])
    assert 0.05 < float(rows["free_speed_mps"]) < 0.33  # the model's free gait range
    assert captured.out.splitlines()[-1] == (f"wrote {out}/{{envelope.json, envelope.png, "
                                             "envelope_recording.csv}")
    assert "free_speed_mps" not in captured.err
