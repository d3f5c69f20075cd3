"""Errors that name the valid choices and the next command to run (issue 44, point 8)."""

from __future__ import annotations

import logging

import pytest

import snake.cli
from snake.hw.robot import check_robot_url, open_robot


def _argparse_error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as err:
        snake.cli.main(argv)
    assert err.value.code == 2
    return capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.parametrize("command", ["run", "sensors"])
def test_an_unknown_robot_lists_every_kind_of_robot(capsys, command):
    line = _argparse_error(capsys, [command, "--robot", "fwsmi"])
    for choice in ("sim", "sim:realtime", "fwsim", "udp://HOST[:PORT]", "can://INTERFACE/CHANNEL"):
        assert choice in line, line
    assert "did you mean fwsim?" in line


def test_robot_urls_are_checked_before_anything_opens():
    for url in ("sim", "sim:realtime", "fwsim", "udp://[::1]:9750", "can://socketcan/can0"):
        assert check_robot_url(url) == url
    with pytest.raises(ValueError, match="choose sim, sim:realtime, fwsim"):
        open_robot("simm")  # was: "unknown robot URL (udp://HOST:PORT or can://IFACE/CHANNEL)"


@pytest.mark.parametrize(("option", "maker"), [
    ("--calib", "snake camera calibrate"),
    ("--floor-pose", "snake camera floor"),
    ("--layout", "snake markers --write-layout"),
])
@pytest.mark.parametrize("command", ["track", "run"])
def test_a_missing_camera_file_names_the_command_that_makes_it(capsys, tmp_path, command,
                                                               option, maker):
    files = {o: tmp_path / f"{o[2:]}.json" for o in ("--calib", "--floor-pose", "--layout")}
    for path in files.values():
        path.write_text("{}")
    files[option] = tmp_path / "missing.json"
    argv = [command, "--camera", "0"] + [x for o, p in files.items() for x in (o, str(p))]
    line = _argparse_error(capsys, argv)
    assert f"argument {option}" in line and "missing.json' does not exist" in line
    assert line.endswith(f"make it with {maker}")


def test_an_unreadable_checkpoint_is_one_line_without_a_traceback(tmp_path, caplog):
    pytest.importorskip("stable_baselines3")
    from snake.learning.train import TrainConfig, list_checkpoints, train

    config = TrainConfig(algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                      "device": "cpu"})
    kw = {"n_envs": 1, "seed": 0, "log_dir": tmp_path, "checkpoint_every": 32,
          "vec_env": "dummy", "progress": False}
    env = "support.toy_envs:RegimeGear-v0"
    train(config, env, 64, **kw)
    (_, newest), *_ = reversed(list_checkpoints(tmp_path / "checkpoints"))
    newest.write_bytes(b"not a zip")
    with caplog.at_level(logging.WARNING, logger="snake.learning.train"):
        model = train(config, env, 96, **kw)  # resumes from the older checkpoint
    assert model.num_timesteps == 96
    (record,) = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert record.exc_info is None and "\n" not in record.getMessage()
    assert f"cannot read checkpoint {newest}" in record.getMessage()
    assert "wasn't a zip-file" in record.getMessage()  # the cause, in the same line
