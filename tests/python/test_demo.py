"""The ``snake demo`` command: AF vs MPF network under a random contact sequence."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import snake.cli
from snake.commands.demo import run_demo


def test_demo_command_writes_png_and_prints_table(tmp_path, capsys):
    code = snake.cli.main(["demo", "--cpg", "--out", str(tmp_path), "--duration", "20"])
    assert code == 0
    png = tmp_path / "demo_cpg.png"
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 800 and height > 500
    assert len(data) > 50_000  # 12 traces and labels; an empty canvas is ~10 kB
    out = capsys.readouterr().out
    assert "AF" in out and "MPF" in out and "mean overshoot" in out
    assert str(png) in out


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    return run_demo(tmp_path_factory.mktemp("demo"), duration=20.0, seed=0)


def test_demo_summary_is_sane(summary):
    # Seed 0, 20 s: contacts at 4.0 s and 15.7 s, 3 link responses.
    assert summary["n_events"] == 2
    # 4-link Table I network with c = 0.5: period 3.606 s, link amplitudes 0.18-0.24.
    assert summary["free_period_s"] == pytest.approx(3.606, abs=0.01)
    assert all(0.15 < a < 0.3 for a in summary["free_amplitude"])
    af, mpf = summary["af"], summary["mpf"]
    assert af["n_responses"] == mpf["n_responses"] == 3
    for form in (af, mpf):
        assert np.isfinite(form["mean_overshoot"]) and np.isfinite(form["amplitude"])
        assert 0 <= form["n_recovered"] <= form["n_responses"]
    # Measured: overshoot AF 0.23 vs MPF 5.76; peak ratio 6.4 vs 15.9.
    assert mpf["mean_overshoot"] > af["mean_overshoot"] + 1.0
    assert mpf["mean_peak_ratio"] > 1.5 * af["mean_peak_ratio"]


def test_demo_is_reproducible(tmp_path, summary):
    again = run_demo(tmp_path, duration=20.0, seed=0)
    assert again["af"]["mean_overshoot"] == summary["af"]["mean_overshoot"]
    other = run_demo(tmp_path, duration=20.0, seed=3)
    assert other["af"]["mean_overshoot"] != summary["af"]["mean_overshoot"]


def test_demo_rejects_too_short_duration(tmp_path):
    assert snake.cli.main(["demo", "--cpg", "--out", str(tmp_path), "--duration", "3"]) == 1
