"""Tactile force model: MLX90393 units, fits on dipole-sensor data, save / load."""

import json

import numpy as np
import pytest

import snake
from snake.tactile import (
    DipoleTactileSensor,
    Mlx90393Config,
    TactileModel,
    block_split,
    full_scale,
    press_sequence,
    relative_rmse,
)


@pytest.fixture(scope="module")
def dipole_data():
    """60 presses (~2.5 min at 100 Hz) of the default dipole sensor, with noise."""
    rng = np.random.default_rng(11)
    t, force = press_sequence(60, rng)
    _, field = DipoleTactileSensor().measure(t, force, rng)
    train, test = block_split(t)
    return t, field, force, train, test


def test_mlx90393_units_from_python():
    c = Mlx90393Config(gain_sel=5, res_x=0, res_y=0, res_z=1)
    np.testing.assert_allclose(c.sensitivity(), [0.250, 0.250, 0.403 * 2])
    words = c.to_words(np.array([[100.0, -100.0, 1000.0]]))
    # Quantization error is at most half an LSB per axis.
    back = c.to_microtesla(words)
    assert np.all(np.abs(back - [[100.0, -100.0, 1000.0]]) <= 0.5 * c.sensitivity())
    with pytest.raises(ValueError, match="must be an integer"):
        c.to_microtesla(np.array([1.5, 0.0, 0.0]))
    with pytest.raises(ValueError, match="gain_sel"):
        Mlx90393Config(gain_sel=9)


@pytest.mark.parametrize("method", ["poly", "mls"])
def test_heldout_error_on_dipole_sensor(dipole_data, method):
    _t, field, force, train, test = dipole_data
    model = TactileModel.fit(field[train], force[train], order=3, method=method)
    err = relative_rmse(model.predict(field[test]), force[test], full_scale(force[train]))
    # Issue target: held-out RMSE <= 3 % of full scale per axis; this sensor
    # (0.06 mm magnet misalignment, 10 ms creep, chip noise) measures ~1-1.5 %.
    assert np.all(err <= 3.0), err
    # A model that ignores the field (predicting the mean force) is far worse:
    # the test would catch a fit that silently degenerated.
    trivial = relative_rmse(
        np.broadcast_to(force[train].mean(0), force[test].shape),
        force[test],
        full_scale(force[train]),
    )
    assert np.all(err < 0.3 * trivial)


def test_predict_shapes_and_magnitude(dipole_data):
    _, field, force, train, _ = dipole_data
    model = snake.TactileModel.fit(field[train], force[train], method="mls", h=0.4)
    batch = model.predict(field[:5])
    assert batch.shape == (5, 3)
    np.testing.assert_allclose(model.predict(field[3]), batch[3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.magnitude(field[:5]), np.linalg.norm(batch, axis=1))
    # Zero shear field after baseline removal: finite, no shear force.
    pure = model.conditioning.baseline + np.array([0.0, 0.0, 800.0])
    out = model.predict(pure)
    assert np.all(np.isfinite(out)) and abs(out[0]) < 1e-12 and abs(out[1]) < 1e-12


def test_save_load_round_trip(tmp_path, dipole_data):
    _, field, force, train, test = dipole_data
    model = TactileModel.fit(
        field[train],
        force[train],
        order=2,
        method="mls",
        h=0.3,
        sensor=Mlx90393Config(gain_sel=1, osr=1, dig_filt=2),
    )
    path = tmp_path / "s0.json"
    model.save(path)
    doc = json.loads(path.read_text())
    assert doc["format"] == "snake.tactile_model" and doc["version"] == 1
    assert doc["sensor"]["dig_filt"] == 2 and doc["units"]["F"] == "N"
    loaded = TactileModel.load(path)
    assert (loaded.method, loaded.order, loaded.h) == ("mls", 2, 0.3)
    np.testing.assert_array_equal(loaded.predict(field[test]), model.predict(field[test]))
    doc["version"] = 99
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="unsupported"):
        TactileModel.load(path)
    path.write_text("{ not json")
    with pytest.raises(ValueError, match=r"s0\.json"):
        TactileModel.load(path)


def test_failed_save_leaves_old_file(tmp_path, dipole_data):
    _, field, force, train, _ = dipole_data
    model = TactileModel.fit(field[train], force[train], method="poly")
    path = tmp_path / "m.json"
    path.write_text("old")
    model.stats["bad"] = object()  # not JSON-serializable -> save fails
    with pytest.raises(TypeError):
        model.save(path)
    assert path.read_text() == "old"
    assert list(tmp_path.iterdir()) == [path]


def test_bad_input_raises(dipole_data):
    _, field, force, train, _ = dipole_data
    with pytest.raises(ValueError, match="NaN"):
        bad = field[train].copy()
        bad[5, 1] = np.nan
        TactileModel.fit(bad, force[train])
    with pytest.raises(ValueError, match="shape"):
        TactileModel.fit(field[train, :2], force[train])
    with pytest.raises(ValueError, match="fewer samples"):
        TactileModel.fit(field[:8], force[:8], method="poly", baseline=None)
    with pytest.raises(ValueError, match="no-contact"):
        pressed = force[train] + [0.0, 0.0, 0.5]
        TactileModel.fit(field[train], pressed)
    with pytest.raises(ValueError, match="method"):
        TactileModel.fit(field[train], force[train], method="spline", h=0.3)
    model = TactileModel.fit(field[train], force[train], method="poly")
    with pytest.raises(ValueError):
        model.predict(np.ones((4, 2)))


def test_rezero_removes_offset_jump(dipole_data):
    _, field, force, train, test = dipole_data
    model = TactileModel.fit(field[train], force[train], method="poly")
    before = model.predict(field[test])
    jump = np.array([60.0, -40.0, 150.0])  # e.g. a re-seated sensor
    idle = np.linalg.norm(force[test], axis=1) == 0.0
    model.rezero(field[test][idle] + jump)
    # Re-zeroing from fresh idle samples recovers the predictions to within
    # the baseline's estimation noise (noise 2.5-4 uT / sqrt(n) << 1 uT).
    np.testing.assert_allclose(model.predict(field[test] + jump), before, atol=2e-3)


def test_temperature_compensation_helps():
    rng = np.random.default_rng(5)
    t, force = press_sequence(60, rng)
    temp = 25.0 + 12.0 * np.sin(2 * np.pi * t / t[-1])  # slow 13..37 degC swing
    sensor = DipoleTactileSensor()
    _, field = sensor.measure(t, force, rng, temp)
    train, test = block_split(t)
    fs = full_scale(force[train])
    plain = TactileModel.fit(field[train], force[train], method="poly")
    comp = TactileModel.fit(
        field[train], force[train], method="poly", temperature=temp[train], alpha=-0.0012
    )
    e_plain = relative_rmse(plain.predict(field[test]), force[test], fs)
    e_comp = relative_rmse(comp.predict(field[test], temp[test]), force[test], fs)
    # The magnet's -0.12 %/degC over +-12 degC moves the ~14 mT rest field by
    # ~200 uT, several % of the contact signal: compensation must cut F_z's error
    # (measured: 3.1 -> 2.4 % FS; the rest is the model's error at constant T
    # plus the baseline drift fit's error).
    assert e_comp[2] < 0.85 * e_plain[2], (e_plain, e_comp)
    assert np.all(e_comp <= 3.0)


def test_robot_sensor_configuration_keeps_the_design_load_in_range():
    """The one configuration (sensor_config.h) holds rest + the largest contact force."""
    from snake.tactile import design_field_envelope

    c = Mlx90393Config()
    assert (c.gain_sel, c.res_x, c.res_y, c.res_z, c.hallconf, c.osr, c.dig_filt) == (
        3, 2, 2, 2, 0xC, 2, 2)
    rest, peak = design_field_envelope()
    assert 13000 < rest[2] < 15000  # the dipole model's resting Bz, ~14 mT
    # margin: at least 30 % of headroom on every axis over the design load
    assert np.all(peak * 1.3 <= c.word_range()), (peak, c.word_range())
    # the old firmware (GAIN_SEL 7, RES 0) overflows Z at rest; the old host gain 1
    # overflows Z under the design load
    assert rest[2] > Mlx90393Config(gain_sel=7, res_x=0, res_y=0, res_z=0).word_range()[2]
    assert peak[2] > Mlx90393Config(gain_sel=1, res_x=0, res_y=0, res_z=0).word_range()[2]


def test_saturation_is_flagged_and_res0_overflow_wraps():
    c = Mlx90393Config()  # RES 2: usable +-22000 LSB
    s = c.sensitivity()
    inside = c.to_words(np.array([21999.0, -21999.0, 0.0]) * s)
    beyond = c.to_words(np.array([0.0, 0.0, 30000.0]) * s)
    assert not c.saturated(inside)
    assert c.saturated(beyond)
    np.testing.assert_array_equal(c.saturated(np.vstack([inside, beyond])), [False, True])
    # RES 0: 5 counts past +32767 wraps to -32764 (two's complement), as the chip does
    r0 = Mlx90393Config(res_x=0, res_y=0, res_z=0)
    w = r0.to_words(np.array([(32767 + 5) * r0.sensitivity()[0], 0.0, 0.0]))
    assert w[0] == 32768 + 4
    with pytest.raises(ValueError, match="not permitted"):
        Mlx90393Config(osr=0, dig_filt=0)


def test_front_end_rejects_a_model_fitted_under_other_settings():
    from snake.hw.tactile_frontend import TactileFrontEnd

    rng = np.random.default_rng(5)
    other = Mlx90393Config(gain_sel=1, res_x=0, res_y=0, res_z=0)
    sensor = DipoleTactileSensor(config=other)
    t, force = press_sequence(8, rng)
    _, field = sensor.measure(t, force, rng)
    model = TactileModel.fit(field, force, order=2, method="poly", sensor=other)
    with pytest.raises(ValueError, match="recalibrate"):
        TactileFrontEnd(model)
    TactileFrontEnd(model, chip=other)  # consistent: accepted
