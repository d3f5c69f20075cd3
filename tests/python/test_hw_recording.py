"""``snake run --record`` and ``snake replay``: every frame and period, strict reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from snake import cli
from snake.experiments.envelope import read_recording as read_envelope
from snake.hw import protocol as p
from snake.hw.recording import read_recording


def test_a_recorded_run_replays_and_feeds_the_envelope(tmp_path: Path, capsys):
    rec = tmp_path / "run.jsonl"
    stats = tmp_path / "st.json"
    assert cli.main(["run", "--robot", "sim", "--duration", "1", "--method", "open_loop",
                     "--record", str(rec), "--json", str(stats)]) == 0
    st = json.loads(stats.read_text())
    header, steps, frames = read_recording(rec)
    assert header["rate_hz"] == 30.0 and len(steps) == st["steps"] == 30
    # every command and every accepted frame: 1 sync + 30 steps + 3 shutdown commands out,
    # 14 frames (VALVE_STATE, STATUS, 12 sensors) per reply in
    tx = [f for f in frames if f["dir"] == "tx"]
    rx = [f for f in frames if f["dir"] == "rx"]
    assert len(tx) == 1 + 30 + 3
    assert len(rx) >= 14 * st["replies"]
    assert all(isinstance(p.decode_frame(f["frame"]), p.ValveCommand) for f in tx)
    # the duties sent are the ones logged per step
    sent = [p.decode_frame(f["frame"]).duty for f in tx[1:31]]
    np.testing.assert_array_equal(sent, [s["duty"] for s in steps])
    capsys.readouterr()
    env = tmp_path / "env.csv"
    png = tmp_path / "run.png"
    assert cli.main(["replay", str(rec), "--plot", str(png), "--envelope-csv", str(env)]) == 0
    assert "30 periods" in capsys.readouterr().out
    assert png.stat().st_size > 10_000
    traj = read_envelope(env)["free"]
    assert traj.body_xy.shape == (30, 5, 2)
    assert traj.body_xy[0, 0, 0] == pytest.approx(0.0, abs=1e-4)  # head starts at the origin


@pytest.mark.parametrize("content, message", [
    ("", "empty"),
    ('{"kind": "step"}\n', "not a snake.run_recording"),
    ("[1, 2]\n", "not a JSON object"),
    ("{" * 100_000 + "\n", "not a JSON object"),
    ('{"kind":"header","format":"snake.run_recording","version":1}\n'
     '{"kind":"step","t":0,"duty":[1,2,3],"contact":[0,0,0,0,0],"forces":[0]}\n', "duty"),
    ('{"kind":"header","format":"snake.run_recording","version":1}\n'
     '{"kind":"frame","t":0,"dir":"rx","id":4096,"data":"00"}\n', "bad frame record"),
    ('{"kind":"header","format":"snake.run_recording","version":1}\n'
     '{"kind":"step","t":NaN,"duty":[0,0,0,0],"contact":[0,0,0,0,0],"forces":'
     + json.dumps([0] * 12) + "}\n", "finite"),
    ('{"kind":"header","format":"snake.run_recording","version":1}\n'
     '{"kind":"exec","cmd":"rm"}\n', "unknown record kind"),
])
def test_replay_refuses_malformed_recordings_in_one_line(tmp_path: Path, caplog, content,
                                                         message):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(content)
    assert cli.main(["replay", str(bad), "--plot", str(tmp_path / "x.png")]) == 1
    assert message in caplog.text
    assert "Traceback" not in caplog.text
