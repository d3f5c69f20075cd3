"""Tactile re-zero (tare) from frames at rest, against the firmware simulator and by rule."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from snake import cli
from snake.hw import protocol as p
from snake.hw.loop import CpgDriver, HostLoop
from snake.hw.policies import make_policy
from snake.hw.robot import FirmwareSimRobot
from snake.hw.tactile_frontend import TactileFrontEnd, TareError


def _rest_counts(k: int, rng: np.random.Generator, noise: float = 2.0) -> np.ndarray:
    # the firmware simulator's field at rest (firmware/sim/sim_robot.h), plus chip noise
    i = np.arange(12)
    base = np.stack([100 - 10 * i, -7 * i, 1500 + 40 * i], axis=1).astype(float)
    return np.rint(base + rng.normal(0, noise, (k, 12, 3)))


def test_untouched_sensors_read_zero_after_the_tare():
    fe = TactileFrontEnd()
    rest = _rest_counts(15, np.random.default_rng(1))
    from snake.hw.link import RobotState

    st = RobotState()
    st.counts[:] = rest[0]
    st.sensor_stamp[:] = 0.0
    before = fe.forces(st, 0.0)
    assert before.min() > 1.0  # the untared default model reads ~2.5 N at this rest field
    worst = fe.tare(rest)
    after = fe.forces(st, 0.0)
    # noise of +-2 counts (the sim's chips are noise-free; real MLX90393 at this
    # configuration: ~1-3 counts rms) leaves a few hundredths of a newton
    assert after.max() < 0.05 and worst.max() < 0.1
    assert fe.tared


def test_the_tare_is_refused_when_a_sensor_varies_as_in_contact():
    rng = np.random.default_rng(2)
    rest = _rest_counts(15, rng)
    rest[8:, 4, 2] += 400  # sensor 4 pressed half-way through the rest frames
    fe = TactileFrontEnd()
    with pytest.raises(TareError, match=r"sensors \[4\] vary as in contact"):
        fe.tare(rest)
    assert not fe.tared
    flags = np.zeros((15, 12), int)
    flags[3, 7] = p.SENSOR_FLAG_FAULT
    with pytest.raises(TareError, match=r"sensors \[7\] faulted"):
        fe.tare(_rest_counts(15, rng), flags)
    with pytest.raises(TareError, match="k >= 3"):
        fe.tare(_rest_counts(2, rng))


def test_host_loop_tares_from_the_firmware_at_rest(fw_build: Path, monkeypatch):
    monkeypatch.setenv("SNAKE_FW_BUILD_DIR", str(fw_build))
    robot = FirmwareSimRobot(30.0, max_seconds=30)
    try:
        loop = HostLoop(robot, make_policy("open_loop"), CpgDriver())
        worst = loop.tare(15)
        # noise-free field: only the duty-free rest field, re-zeroed (a few mN left from the
        # rounding of counts through the order-3 model)
        assert worst.max() < 0.01
        # still vented: the tare never drives
        assert np.all(robot.state.applied_duty == 0)
        st = robot.state
        assert loop.tactile.forces(st).max() < 0.01
    finally:
        robot.close()


def test_snake_run_fwsim_tares_and_runs_the_whole_chain(tmp_path: Path, fw_build: Path,
                                                       monkeypatch):
    monkeypatch.setenv("SNAKE_FW_BUILD_DIR", str(fw_build))
    out = tmp_path / "st.json"
    assert cli.main(["run", "--robot", "fwsim", "--duration", "1", "--method", "open_loop",
                     "--json", str(out)]) == 0
    st = json.loads(out.read_text())
    assert st["steps"] == 30 and st["replies"] >= 28 and st["stopped"] == ""
    assert st["robot"].startswith("fwsim (udp://127.0.0.1:")
    # z = 1500 + 40 i + duty / 4 counts: the open-loop duty (rms > 300 per-mille) moves the
    # field by tens of counts, so forces are small but non-zero; untared they were ~2.5 N
    assert 0 < st["max_force_n"] < 1.0


def test_snake_sensors_shows_every_sensor_tared(fw_build: Path, monkeypatch, capsys):
    monkeypatch.setenv("SNAKE_FW_BUILD_DIR", str(fw_build))
    assert cli.main(["sensors", "--robot", "fwsim", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    rows = [ln for ln in out.splitlines() if ln.startswith("│") and ("B1s" in ln or " B" in ln)]
    assert len(rows) == 12
    forces = [float(r.split("│")[6]) for r in rows]
    assert max(forces) < 0.01  # re-zeroed (untared: ~2.5 N)
    assert "FAULT" not in out


def test_snake_sensors_rejects_bad_input_in_one_line(caplog):
    assert cli.main(["sensors", "--robot", "udp://127.0.0.1", "--insecure", "--key",
                     __file__]) == 1
    assert "exclude each other" in caplog.text
    assert cli.main(["sensors", "--robot", "sim", "--insecure"]) == 1
    assert "are for udp:// robots" in caplog.text
