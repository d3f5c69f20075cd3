"""``snake calibrate``: end to end on CSV files, honest splits, and malformed input."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from support.calibration_data import write_synthetic_csv

from snake.calibration import hysteresis, read_samples
from snake.cli import main
from snake.tactile import TactileModel, block_split

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "tactile_calibration_example.csv"


@pytest.fixture(scope="module")
def big_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("cal") / "cal.csv"
    write_synthetic_csv(path, sensor_ids=(0, 3), n_presses=50, seed=3)
    return path


def test_calibrate_end_to_end(tmp_path, big_csv, capsys):
    out = tmp_path / "out"
    assert main(["calibrate", str(big_csv), "-o", str(out), "--method", "poly"]) == 0
    printed = capsys.readouterr().out
    assert "sensor" in printed and "fz %FS" in printed
    report = json.loads((out / "report.json").read_text())
    assert set(report["sensors"]) == {"0", "3"}
    for sid, r in report["sensors"].items():
        m = r["heldout"]
        # Issue target: <= 3 % FS held-out per axis (measured ~0.5-1.5 %).
        assert max(m["rmse_pct_fs"]) <= 3.0, (sid, m)
        assert m["samples"] > 500 and r["train_samples"] > 4 * m["samples"] - 200
        assert 0.0 < m["hysteresis_pct_fs"] < 5.0  # 10 ms creep: small but present
        model = TactileModel.load(out / f"sensor_{sid}.json")
        assert model.order == 3
        assert (out / f"sensor_{sid}_heldout.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| sensor |" in (out / "report.md").read_text()


def test_calibrate_raw_words_with_temperature(tmp_path):
    csv = tmp_path / "raw.csv"
    write_synthetic_csv(csv, sensor_ids=(5,), n_presses=40, seed=4, raw=True, temperature=True)
    out = tmp_path / "out"
    args = ["calibrate", str(csv), "-o", str(out), "--method", "poly", "--no-plots"]
    args += ["--gain-sel", "1", "--osr", "1", "--dig-filt", "2", "--alpha", "-0.0012"]
    assert main(args) == 0
    model = TactileModel.load(out / "sensor_5.json")
    assert model.conditioning.use_temperature and model.sensor.gain_sel == 1
    assert max(model.stats["heldout"]["rmse_pct_fs"]) <= 3.0


def test_example_file_parses():
    samples = read_samples([EXAMPLE])
    assert set(samples) == {0, 1}
    s = samples[0]
    assert s.B.shape == s.F.shape and np.all(np.diff(s.t) > 0)


def _broken(tmp_path, transform):
    lines = EXAMPLE.read_text().splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(transform(lines)) + "\n")
    return bad


@pytest.mark.parametrize(
    ("transform", "message"),
    [
        (lambda ls: [ls[0], ls[1].replace(",fz", ",fq"), *ls[2:]], "missing column"),
        (lambda ls: [*ls[:40], ls[40].replace(",0,", ",0,abc,", 1)[:-6], *ls[41:]], "bad.csv:41"),
        (lambda ls: [*ls[:40], ls[40].replace(",0,", ",x,", 1), *ls[41:]], "not an integer"),
        (lambda ls: [*ls[:40], ls[40].replace(",0,", ",42,", 1), *ls[41:]], "unknown sensor id 42"),
        (lambda ls: ls[:30], "needs at least"),
        (
            lambda ls: [*ls[:50], ls[50].replace(ls[50].split(",")[4], "nan"), *ls[51:]],
            "bad.csv:51",
        ),
    ],
)
def test_malformed_input_fails_and_writes_nothing(tmp_path, transform, message, caplog):
    bad = _broken(tmp_path, transform)
    out = tmp_path / "out"
    out.mkdir()
    (out / "sensor_0.json").write_text("old model")
    assert main(["calibrate", str(bad), "-o", str(out)]) == 1
    assert message in caplog.text
    assert (out / "sensor_0.json").read_text() == "old model"
    assert sorted(p.name for p in out.iterdir()) == ["sensor_0.json"]


def test_block_split_is_by_time():
    t = np.linspace(0.0, 100.0, 1001)
    train, test = block_split(t)
    assert len(test) / len(t) == pytest.approx(0.2, abs=0.01)
    # Held-out samples form 2 contiguous runs (blocks 4 and 9), not random rows.
    assert np.count_nonzero(np.diff(test) > 1) == 1
    assert set(train).isdisjoint(test)


def test_hysteresis_metric():
    t = np.linspace(0.0, 2.0, 401)
    mag = np.sin(np.pi * t / 2.0)  # one press: up then down
    ref = np.column_stack([0 * t, 0 * t, mag])
    assert hysteresis(t, ref, ref) == 0.0
    lagged = ref.copy()
    lagged[:, 2] = np.sin(np.pi * (t - 0.05) / 2.0)  # 50 ms late, like creep
    # Late by 50 ms: error -f'(t) * 0.05 on the way up and +... on the way down;
    # at mid force f' = pi/2 * cos(pi/6) ~ 1.36 N/s -> a gap of ~2 x 0.068 N.
    assert 0.08 < hysteresis(t, ref, lagged) < 0.2


def test_cli_help_lists_calibrate(capsys):
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    assert "docs/tactile.md" in capsys.readouterr().out


def test_copied_example_through_module_function(tmp_path):
    from snake.calibration import calibrate

    shutil.copy(EXAMPLE, tmp_path / "ex.csv")
    results = calibrate([tmp_path / "ex.csv"], tmp_path / "o", method="poly", plots=False)
    assert set(results) == {0, 1}
    # Only 8 presses per sensor (2 held out): looser than the 3 % target on the
    # large sets above; measured 2.1-3.5 % FS per axis.
    assert all(max(r["heldout"]["rmse_pct_fs"]) < 6.0 for r in results.values())
