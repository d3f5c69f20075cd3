"""No bad input gets through (issue 19): model files, CSV files, calibration output,
CLI arguments, Ctrl-C, checkpoints, env actions and core arrays.

Every case first reproduces the malformed input the issue measured, then checks the
clear, one-line refusal (or the robust handling) that replaced it.
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import snake
from snake.calibration import calibrate, read_samples
from snake.calibration import fit as cal_fit
from snake.calibration.samples import MAX_SENSOR_IDS, parse_sensor_ids
from snake.cli import main
from snake.tactile import TactileModel

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "tactile_calibration_example.csv"
LINES = EXAMPLE.read_text().splitlines()  # line 1 comment, line 2 header, data from line 3
HEADER = LINES[1].split(",")


def _strict(text: str):
    """json.loads that refuses NaN / Infinity (the strict-JSON promise)."""
    def refuse(name):
        raise AssertionError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def _cell(line: str, column: str, value: str) -> str:
    cells = line.split(",")
    cells[HEADER.index(column)] = value
    return ",".join(cells)


def _write(tmp_path: Path, lines: list[str], name: str = "bad.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _only_sensor(sid: int) -> list[str]:
    return LINES[:2] + [ln for ln in LINES[2:] if ln.split(",")[1] == str(sid)]


# ---- model files -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def model_doc():
    s = read_samples([EXAMPLE])[0]
    model = TactileModel.fit(s.B, s.F, order=2, method="poly",
                             sensor=snake.Mlx90393Config(gain_sel=1))
    return json.loads(json.dumps(model.to_dict())), s


def _set(doc: dict, dotted: str, value) -> dict:
    doc = copy.deepcopy(doc)
    *parents, leaf = dotted.split(".")
    node = doc
    for key in parents:
        node = node[key]
    if value is _DELETE:
        del node[leaf]
    else:
        node[leaf] = value
    return doc


_DELETE = object()
NAN = float("nan")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("version", True, "version"),  # was accepted
        ("version", 1.0, "version"),  # was accepted
        ("version", "1", "version"),
        ("conditioning.use_temperature", "false", "conditioning.use_temperature"),  # read as true
        ("conditioning.baseline", [NAN, 0.0, 0.0], "conditioning.baseline"),  # was accepted
        ("full_scale", [NAN, 1.0, 1.0], "full_scale"),  # was accepted
        ("conditioning.t_ref", NAN, "conditioning.t_ref"),  # was accepted
        ("conditioning.drift", [0.0, NAN, 0.0], "conditioning.drift"),  # was accepted
        ("conditioning.t_ref", 1.0e6, "conditioning.t_ref"),
        ("conditioning.alpha", "x", "conditioning.alpha"),
        ("conditioning.alpha", _DELETE, "conditioning.alpha: missing"),
        ("conditioning.baseline", [1.0, 2.0], "conditioning.baseline"),
        ("order", 1.5, "order"),
        ("order", 99, "order"),
        ("method", "spline", "method"),
        ("sensor", {"gain_sel": 9}, "sensor"),
        ("sensor", [1, 2], "sensor"),
        ("sensor.osr2", 9, "sensor: osr2: must be in"),
        ("sensor.gain_sel", True, "sensor: gain_sel: must be an integer"),
        ("model.grid", [1.5, 1], "model.grid"),
        ("model.scale", [0.0, 1.0], "model.scale"),
        ("extra", 1, "extra: unknown field"),
        ("fit", "text", "fit"),
    ],
)
def test_model_schema_names_the_field(tmp_path, model_doc, field, value, message):
    doc, _ = model_doc
    bad = _set(doc, field, value)
    with pytest.raises(ValueError, match=re.escape(message)):
        TactileModel.from_dict(bad)
    # through a file: NaN written by json.dumps' default is not strict JSON either
    path = tmp_path / "m.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match=r"m\.json: ") as err:
        TactileModel.load(path)
    assert message.split(":")[0] in str(err.value) or "not valid JSON" in str(err.value)


def test_schema_takes_one_more_field_in_one_line(model_doc, monkeypatch):
    from snake.tactile import model as model_mod

    doc, _ = model_doc
    # what issue 22 adds (the MLX90393 configuration record): one SCHEMA line
    monkeypatch.setitem(model_mod.SCHEMA, "chip", model_mod.may_be_absent(
        model_mod._record({"osr": model_mod._integer(0, 3)})))
    TactileModel.from_dict(doc)  # files without it still load
    TactileModel.from_dict(_set(doc, "chip", {"osr": 2}))
    with pytest.raises(ValueError, match=r"chip: osr: must be in \[0, 3\]"):
        TactileModel.from_dict(_set(doc, "chip", {"osr": 9}))


def test_huge_coefficients_are_refused(model_doc):
    doc, s = model_doc
    coef = np.asarray(doc["model"]["coef_z"])
    # 1e308 coefficients predicted inf, which the host turned into 0 N
    with pytest.raises(ValueError, match=r"model\.coef_z: has \|value\|"):
        TactileModel.from_dict(_set(doc, "model.coef_z", (coef * 0 + 1e308).tolist()))
    # within the coefficient bound but absurd forces over the calibrated range
    with pytest.raises(ValueError, match="predictions over the calibrated range"):
        TactileModel.from_dict(_set(doc, "model.coef_z", (coef * 0 + 1e8).tolist()))
    good = TactileModel.from_dict(doc)
    assert np.all(np.abs(good.predict(s.B)) < 5.0)  # the example's forces are <= 1 N


def test_model_file_errors_are_one_clear_line(tmp_path, model_doc):
    doc, _ = model_doc
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp_path / "nan.json").write_text(json.dumps(doc).replace('"t_ref": ', '"t_ref": NaN, "x": '))
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe{}")
    cases = {tmp_path / "deep.json": "nested too deeply", tmp_path: "is a directory",
             tmp_path / "nan.json": "not valid JSON", tmp_path / "bin.json": "not UTF-8",
             tmp_path / "missing.json": "cannot read"}
    for path, message in cases.items():
        with pytest.raises(ValueError, match=message) as err:
            TactileModel.load(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_save_writes_strict_json_and_refuses_bad_models(tmp_path, model_doc):
    doc, _ = model_doc
    model = TactileModel.from_dict(doc)
    model.save(tmp_path / "ok.json")
    _strict((tmp_path / "ok.json").read_text())
    model.conditioning.t_ref = float("nan")
    with pytest.raises(ValueError):
        model.save(tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()


# ---- CSV files -------------------------------------------------------------------------
def test_csv_with_bom_reads_like_without(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + EXAMPLE.read_bytes()[0:])
    # the BOM before the comment line; also before the header itself
    head = tmp_path / "bom_header.csv"
    head.write_bytes(b"\xef\xbb\xbf" + "\n".join(LINES[1:]).encode() + b"\n")
    plain = read_samples([EXAMPLE])
    for p in (path, head):
        got = read_samples([p])  # was: "missing column(s) timestamp"
        np.testing.assert_array_equal(got[1].F, plain[1].F)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        # a bad byte on line 41: the message names the file and the line
        (lambda: [*LINES[:40], LINES[40] + "\udcff", *LINES[41:]], r"bad\.csv:41: not UTF-8"),
        (lambda: [LINES[0], LINES[1] + ",fz", *[ln + ",0" for ln in LINES[2:]]],
         r"bad\.csv:2: duplicated column\(s\) fz"),
        (lambda: [*LINES[:39], _cell(LINES[39], "bz", "1_4029.5"), *LINES[40:]],
         r"bad\.csv:40: column bz: '1_4029\.5' is not a decimal number"),
        (lambda: [*LINES[:39], _cell(LINES[39], "fx", "0x10"), *LINES[40:]], r"bad\.csv:40"),
        (lambda: [*LINES[:39], _cell(LINES[39], "fx", "infinity"), *LINES[40:]], r"bad\.csv:40"),
        (lambda: [*LINES[:39], _cell(LINES[39], "sensor_id", "0_0"), *LINES[40:]],
         r"bad\.csv:40: sensor_id '0_0' is not an integer"),
        (lambda: [*LINES[:2], *[",".join(
            [*c[:2], *(f"{float(v) / 1000:.6f}" for v in c[2:5]), *c[5:]])
            for c in (ln.split(",") for ln in LINES[2:])]], "look like mT"),
        (lambda: [*LINES[:2], *[",".join(
            [*c[:2], *(f"{float(v) * 1000:.1f}" for v in c[2:5]), *c[5:]])
            for c in (ln.split(",") for ln in LINES[2:])]], "nT"),
    ],
)
def test_csv_quirks_are_refused_with_file_and_line(tmp_path, make, message):
    path = tmp_path / "bad.csv"
    path.write_bytes("\n".join(make()).encode("utf-8", "surrogateescape") + b"\n")
    with pytest.raises(ValueError, match=message):
        read_samples([path])


def test_sensor_id_sets_are_bounded():
    assert parse_sensor_ids("0-11") == list(range(12))
    assert parse_sensor_ids("0,2,5-7") == [0, 2, 5, 6, 7]
    start = time.perf_counter()
    with pytest.raises(ValueError, match=f"more than {MAX_SENSOR_IDS}"):
        parse_sensor_ids("0-2000000000")  # built a set of 2e9 ids (MemoryError)
    assert time.perf_counter() - start < 1.0  # refused before building anything
    for bad in ("", "3-1", "-1", "1_0", "a", "0-", "1,,2"):
        with pytest.raises(ValueError, match="sensor ids"):
            parse_sensor_ids(bad)


# ---- calibration ----------------------------------------------------------------------
def test_calibration_drops_non_physical_samples(tmp_path):
    lines = list(LINES)
    lines[100] = _cell(lines[100], "fz", "1e300")  # the issue's absurd load-cell row
    lines[200] = _cell(lines[200], "bz", "-1e300")
    sid_f, sid_b = int(lines[100].split(",")[1]), int(lines[200].split(",")[1])
    path = _write(tmp_path, lines, "outlier.csv")
    out = tmp_path / "out"
    results = calibrate([path], out, method="poly", plots=False)
    assert results[sid_f]["rejected"]["force"] == 1
    assert results[sid_b]["rejected"]["field"] == 1
    assert sum(r["rejected"]["samples"] for r in results.values()) == 2
    report = _strict((out / "report.json").read_text())
    assert report["sensors"][str(sid_f)]["rejected"]["samples"] >= 1
    assert "| dropped |" in (out / "report.md").read_text()
    s = read_samples([EXAMPLE])[sid_f]
    model = TactileModel.load(out / f"sensor_{sid_f}.json")
    # was 1.4e298 N just above idle: now the fit matches the clean data's scale
    idle = model.conditioning.baseline + np.array([0.0, 0.0, 5.0])  # uT
    assert np.linalg.norm(model.predict(idle)) < 0.1
    assert np.max(np.abs(model.predict(s.B) - s.F)) < 0.5
    for name in ("sensor_0.json", "sensor_1.json", "manifest.json"):
        _strict((out / name).read_text())


def test_sanity_check_refuses_a_model_that_misfits_its_data(model_doc):
    doc, s = model_doc
    model = TactileModel.from_dict(doc)
    cal_fit.sanity_check(model, s.B, s.F, None, "x.csv: sensor 0")
    with pytest.raises(ValueError, match=r"x\.csv: sensor 0: training RMSE"):
        cal_fit.sanity_check(model, s.B, 100.0 * s.F, None, "x.csv: sensor 0")
    with pytest.raises(ValueError, match="predicts"):
        cal_fit.sanity_check(model, s.B, 0.01 * s.F, None, "x.csv: sensor 0")


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


@pytest.fixture()
def previous_out(tmp_path):
    out = tmp_path / "calib"
    calibrate([EXAMPLE], out, method="mls", order=2, h=0.4, plots=False)
    return out


def test_output_dir_has_a_manifest(previous_out):
    manifest = _strict((previous_out / "manifest.json").read_text())
    assert manifest["sensors"] == [0, 1] and manifest["removed_sensors"] == []
    for name, digest in manifest["files"].items():
        assert hashlib.sha256((previous_out / name).read_bytes()).hexdigest() == digest
    assert set(manifest["files"]) | {"manifest.json"} == set(os.listdir(previous_out))


def test_failed_write_leaves_the_old_directory_whole(previous_out, monkeypatch):
    before = _snapshot(previous_out)
    real_fsync, calls = os.fsync, []

    def failing_fsync(fd):  # the disk fills up on the third file
        calls.append(fd)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(cal_fit.os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="No space"):
        calibrate([EXAMPLE], previous_out, method="poly", plots=False)
    monkeypatch.undo()
    # was: new sensor_0.json (poly) next to the old MLS report
    assert _snapshot(previous_out) == before
    assert sorted(p.name for p in previous_out.parent.iterdir()) == ["calib"]


def test_failed_swap_restores_the_old_directory(previous_out, monkeypatch):
    before = _snapshot(previous_out)
    real_replace, calls = os.replace, []

    def failing_replace(src, dst):  # the second rename (new dir in) fails
        calls.append(src)
        if len(calls) == 2:
            raise OSError(5, "Input/output error")
        real_replace(src, dst)

    monkeypatch.setattr(cal_fit.os, "replace", failing_replace)
    with pytest.raises(OSError, match="Input/output"):
        calibrate([EXAMPLE], previous_out, method="poly", plots=False)
    monkeypatch.undo()
    assert _snapshot(previous_out) == before
    assert sorted(p.name for p in previous_out.parent.iterdir()) == ["calib"]


def test_sensors_absent_from_new_data_are_reported(previous_out, tmp_path, caplog):
    only0 = _write(tmp_path, _only_sensor(0), "only0.csv")
    with caplog.at_level(logging.WARNING):
        calibrate([only0], previous_out, method="poly", plots=False)
    # was: the old sensor_1.json stayed, silently
    assert "previous models of sensor(s) 1 were removed" in caplog.text
    assert not (previous_out / "sensor_1.json").exists()
    manifest = _strict((previous_out / "manifest.json").read_text())
    assert manifest["sensors"] == [0] and manifest["removed_sensors"] == [1]
    assert TactileModel.load(previous_out / "sensor_0.json").method == "poly"


def test_output_dir_with_foreign_files_is_refused(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    with pytest.raises(ValueError, match="holds files calibrate did not write"):
        calibrate([EXAMPLE], out, method="poly", plots=False)
    assert os.listdir(out) == ["notes.txt"]


# ---- CLI: one clear line, non-zero exit ------------------------------------------------
def _cli_cases(tmp: Path) -> list[tuple[str, list[str], int, str]]:
    deep = tmp / "deep.json"
    deep.write_text("{\"a\":" * 50_000 + "1" + "}" * 50_000)
    afile = tmp / "file.txt"
    afile.write_text("x")
    bad_model = tmp / "bad_model.json"
    bad_model.write_text(json.dumps({"format": "snake.tactile_model", "version": True}))
    csv = str(EXAMPLE)
    return [
        ("csv is a directory", ["calibrate", str(tmp), "-o", str(tmp / "o")], 2,
         "is a directory"),
        ("tactile model is a directory", ["run", "--tactile-model", str(tmp)], 2,
         "is a directory"),
        ("--json is a directory", ["eval", "--method", "af-local", "--json", str(tmp)], 2,
         "is a directory"),
        ("run --json is a directory", ["run", "--json", str(tmp)], 2, "is a directory"),
        ("run --json unwritable", ["run", "--json", "/sys/kernel/snake_run.json"], 2,
         "cannot write"),
        ("--json in an unwritable place", ["eval", "--method", "af-local", "--json",
                                           "/sys/kernel/snake_eval.json"], 2, "cannot write"),
        ("-o in an unwritable place", ["calibrate", csv, "-o", "/sys/kernel/snake_calib",
                                       "--method", "poly", "--no-plots"], 1,
         "/sys/kernel/snake_calib: cannot write in /sys/kernel"),
        ("unreadable model file", ["run", "--tactile-model", "/proc/self/mem"], 1,
         "cannot read"),
        ("deeply nested JSON", ["run", "--tactile-model", str(deep)], 1, "nested too deeply"),
        ("model with a bool version", ["run", "--tactile-model", str(bad_model)], 1, "version"),
        ("--duration inf", ["run", "--duration", "inf"], 2, "--duration: must be a finite"),
        ("--duration nan", ["run", "--duration", "nan"], 2, "--duration"),
        ("--rate 0", ["run", "--rate", "0"], 2, "--rate"),
        ("--kf nan", ["run", "--kf", "nan"], 2, "--kf"),
        ("port 99999", ["run", "--robot", "udp://127.0.0.1:99999"], 1, "port"),
        ("-o is an existing file", ["calibrate", csv, "-o", str(afile)], 2,
         "exists and is not a directory"),
        ("2e9 sensor ids", ["calibrate", csv, "-o", str(tmp / "o"), "--sensors",
                            "0-2000000000"], 2, "more than"),
        ("negative episodes", ["eval", "--method", "af-local", "--episodes", "-3"], 2,
         "--episodes"),
        ("--full-scale nan", ["calibrate", csv, "-o", str(tmp / "o"), "--full-scale", "nan",
                              "1", "1"], 2, "--full-scale"),
        ("--order 9", ["calibrate", csv, "-o", str(tmp / "o"), "--order", "9"], 2, "--order"),
        ("--h -1", ["calibrate", csv, "-o", str(tmp / "o"), "--h", "-1"], 2, "--h"),
        ("--hallconf x", ["calibrate", csv, "-o", str(tmp / "o"), "--hallconf", "x"], 2,
         "--hallconf"),
        ("--force-range 0", ["calibrate", csv, "-o", str(tmp / "o"), "--force-range", "0"], 2,
         "--force-range"),
        ("missing csv", ["calibrate", str(tmp / "nope.csv"), "-o", str(tmp / "o")], 2,
         "does not exist"),
        ("--n-envs 0", ["train", "c1", "--run-dir", str(tmp / "r"), "--n-envs", "0"], 2,
         "--n-envs"),
        ("--steps -5", ["train", "c1", "--run-dir", str(tmp / "r"), "--steps", "-5"], 2,
         "--steps"),
        ("--learning-rate nan", ["train", "r2", "--run-dir", str(tmp / "r"),
                                 "--learning-rate", "nan"], 2, "--learning-rate"),
        ("--run-dir is a file", ["train", "c1", "--run-dir", str(afile)], 2,
         "exists and is not a directory"),
        ("--c1 is a directory", ["train", "r2", "--run-dir", str(tmp / "r"), "--c1", str(tmp)],
         2, "is a directory"),
        ("demo --dt 0", ["demo", "--cpg", "--dt", "0"], 2, "--dt"),
        ("demo --out is a file", ["demo", "--out", str(afile)], 2, "not a directory"),
        ("experiment --trials 0", ["experiment", "escape", "--trials", "0"], 2, "--trials"),
        ("experiment --duration inf", ["experiment", "af-vs-mpf", "--duration", "inf"], 2,
         "--duration"),
    ]


_CASE_NAMES = [c[0] for c in _cli_cases(Path("/tmp"))]


@pytest.mark.parametrize("case", _CASE_NAMES)
def test_cli_errors_are_one_line_with_nonzero_exit(tmp_path, capsys, caplog, case):
    _, argv, code, message = {c[0]: c for c in _cli_cases(tmp_path)}[case]
    caplog.set_level(logging.INFO)
    try:
        got = main(argv)
    except SystemExit as exit_:  # argparse: usage + one "error:" line on stderr
        got = exit_.code
    err = capsys.readouterr().err
    assert got == code, (case, got, err, caplog.text)
    assert "Traceback" not in err + caplog.text
    if code == 2:
        errors = [ln for ln in err.splitlines() if "error:" in ln]
        assert len(errors) == 1 and message in errors[0], err
    else:
        errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
        assert len(errors) == 1 and message in errors[0].getMessage(), caplog.text
        assert "\n" not in errors[0].getMessage()
    assert not (tmp_path / "o").exists()


def _interrupt(argv: list[str], marker: str, after_s: float, cwd: Path,
               sig: signal.Signals = signal.SIGINT):
    """Run ``snake ARGV``, press Ctrl-C (SIGINT to the process group) ``after_s`` s after
    ``marker`` appears on stderr; returns (exit code, stderr). ``sig=SIGTERM`` is ``kill``
    instead: SIGTERM to the main process only."""
    # A shell starts a background job with SIGINT ignored and children inherit that, so
    # under `cmd &` (CI launched in the background) the Ctrl-C below would be dropped. A
    # terminal's Ctrl-C reaches a process whose SIGINT is default: a handler installed here
    # is reset to SIG_DFL in the child by exec.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "snake.cli", *argv], cwd=cwd,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    lines: list[str] = []
    seen = threading.Event()

    def read():
        for line in proc.stderr:
            lines.append(line)
            if marker in line:
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert seen.wait(240), "".join(lines)
        time.sleep(after_s)
        if sig == signal.SIGINT:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, sig)
        code = proc.wait(120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        reader.join(10)
        proc.stderr.close()
    return code, "".join(lines)


def test_ctrl_c_in_run_vents_then_exits_130(tmp_path):
    # the sim robot fits its chip models ("fitted ...") just before the host loop starts
    code, err = _interrupt(["run", "--robot", "sim", "--duration", "600"], "fitted", 3.0,
                           tmp_path)
    assert code == 130, err
    assert "Traceback" not in err
    assert "interrupted: all chambers vented; the head reports the safe state" in err
    assert err.rstrip().endswith("ERROR snake: interrupted")


def test_sigterm_in_run_vents_then_exits_143(tmp_path):
    # `kill` (or a service manager's stop) takes Ctrl-C's path: the host vents every
    # chamber itself instead of leaving it to the head's 100 ms watchdog
    code, err = _interrupt(["run", "--robot", "sim", "--duration", "600"], "fitted", 3.0,
                           tmp_path, signal.SIGTERM)
    assert code == 143, err
    assert "Traceback" not in err
    assert "interrupted: all chambers vented; the head reports the safe state" in err
    assert err.rstrip().endswith("ERROR snake: terminated")


def test_ctrl_c_in_train_exits_130(tmp_path):
    pytest.importorskip("stable_baselines3")
    run_dir = tmp_path / "run"
    code, err = _interrupt(["train", "c1", "--run-dir", str(run_dir), "--n-envs", "2",
                            "--warm-start", "none", "--steps", "1000000", "--no-progress"],
                           "curriculum level", 2.0, tmp_path)
    assert code == 130, err
    assert "Traceback" not in err and "interrupted at" in err


def test_sigterm_in_train_keeps_checkpoints_and_exits_143(tmp_path):
    pytest.importorskip("stable_baselines3")
    run_dir = tmp_path / "run"
    # SIGTERM reaches the main process only; its workers must be stopped by it, not left
    code, err = _interrupt(["train", "c1", "--run-dir", str(run_dir), "--n-envs", "2",
                            "--warm-start", "none", "--steps", "1000000", "--no-progress"],
                           "curriculum level", 2.0, tmp_path, signal.SIGTERM)
    assert code == 143, err
    assert "Traceback" not in err and "interrupted at" in err


# ---- checkpoints -----------------------------------------------------------------------
def test_unreadable_checkpoints_are_an_error_unless_restart(tmp_path, caplog):
    pytest.importorskip("stable_baselines3")
    from snake.learning.train import TrainConfig, list_checkpoints, train

    config = TrainConfig(algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1,
                                      "device": "cpu"})
    kw = {"n_envs": 1, "seed": 0, "log_dir": tmp_path, "checkpoint_every": 32,
          "vec_env": "dummy", "progress": False}
    env = "support.toy_envs:RegimeGear-v0"
    train(config, env, 64, **kw)
    ckpts = list_checkpoints(tmp_path / "checkpoints")
    assert ckpts
    for _, path in ckpts:
        path.write_bytes(b"PK\x03\x04 corrupted")
    # was: 3 logged errors, then random weights and exit 0
    with pytest.raises(ValueError, match=r"none of the .* checkpoints can be read.*--restart"):
        train(config, env, 128, **kw)
    with caplog.at_level(logging.WARNING):
        model = train(config, env, 64, restart=True, **kw)
    assert "moved the checkpoints" in caplog.text and model.num_timesteps == 64
    aside = [p for p in tmp_path.iterdir() if p.name.startswith("checkpoints.old-")]
    assert len(aside) == 1 and len(list(aside[0].iterdir())) == len(ckpts)


def test_warm_start_skip_is_logged(tmp_path, caplog):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from support.toy_envs import make_regime_gear_env

    from snake.training.warm_start import ReflexWarmStart

    (tmp_path / "ckpt_000000000064.zip").write_bytes(b"x")

    # a resumed run: the clone is skipped, and says so
    warm = ReflexWarmStart(make_regime_gear_env, np.ones(1), {}, checkpoint_dir=tmp_path)
    venv = make_vec_env(make_regime_gear_env, n_envs=1)
    with caplog.at_level(logging.INFO):
        warm(venv, seed=0)
    venv.close()
    assert "warm start skipped: resuming from the checkpoints" in caplog.text


# ---- env actions ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def maze():
    import gymnasium

    env = gymnasium.make("snake/ContactMaze-v0", preset="paper", action_space="dict",
                         feedback_owner="local", randomization=None)
    env.reset(seed=0)
    yield env
    env.close()


def _action(option, termination):
    return {"tonic": np.zeros(4, np.float32), "option": option,
            "termination": np.asarray([termination], np.float32)}


@pytest.mark.parametrize("option", [-1, 5, 7, 1.5, np.nan])
def test_option_index_must_be_in_range(maze, option):
    # -1 became the last option, 7 raised IndexError
    with pytest.raises(ValueError, match=r"option must be an integer index in \[0, 4\]"):
        maze.step(_action(option, 0.0))


def test_termination_must_be_finite(maze):
    with pytest.raises(ValueError, match="termination must be finite"):
        maze.step(_action(0, np.nan))  # put NaN into the observation
    obs, *_ = maze.step(_action(np.int64(4), 1.5))
    assert np.all(np.isfinite(obs)) and maze.unwrapped.prev_termination == 1.0


# ---- core arrays ----------------------------------------------------------------------
def test_core_takes_real_arrays_of_the_exact_shape():
    net = snake.MatsuokaNetwork(4)
    before = net.state
    for bad, message in [(np.zeros((1, 4)), r"shape \(1, 4\), expected \(4,\)"),
                         (np.zeros(4, complex), "real number"),
                         ([1j, 0, 0, 0], "real number"),
                         (np.array(["1", "2", "3", "4"]), "real number"),
                         (np.zeros(5), "shape")]:
        with pytest.raises(ValueError, match=message):
            net.step(0.01, bad, 0.0)
        with pytest.raises(ValueError, match=message):
            net.rollout(0.01, 3, bad, 0.0)
    np.testing.assert_array_equal(net.state, before)
    net.step(0.01, np.ones(4, np.int32), np.zeros(4, bool))  # ints and bools are real
    batch = snake.MatsuokaBatch(2, 4)
    with pytest.raises(ValueError, match="real number"):
        batch.step(0.01, np.zeros((2, 4), complex), 0.0)
    with pytest.raises(ValueError, match="real number"):
        snake.local_reflex(np.zeros(5, complex))


def test_core_input_magnitude_is_bounded():
    net = snake.MatsuokaNetwork(4)
    # a finite 1e300 left the CPG state near 1e298
    for kwargs in ({"u_e": 1e300, "u_f": 0.0}, {"u_e": 0.5, "u_f": 0.5, "p_e": 1e7},
                   {"u_e": 0.5, "u_f": 0.5, "kf": 1e7}):
        with pytest.raises(ValueError, match="input bound"):
            net.step(0.01, **kwargs)
    with pytest.raises(ValueError, match="input bound"):
        snake.MatsuokaBatch(2, 4).step(0.01, np.full((2, 4), -2e6), 0.0)
    for _ in range(300):
        net.step(0.01, 1e6, 0.0)  # the bound itself is accepted
    # Matsuoka dynamics are positively homogeneous: the state scales with the input
    assert np.all(np.isfinite(net.state)) and np.abs(net.state).max() <= 2e6
