"""The contact gate before sigma(F): noise never drives the reflex, and the reflex releases
the step a contact ends (snake.tactile.ContactSignals, the step the envs and the host share)."""

from __future__ import annotations

import numpy as np
import pytest

import snake
from snake.hw.tactile_frontend import default_tactile_model
from snake.tactile import CONTACT_OFF_FORCE, CONTACT_ON_FORCE, ContactSignals, DipoleTactileSensor

FORCE_GAIN = 4.0  # ControllerSettings().force_gain


def _rest_forces(n: int, seed: int) -> np.ndarray:
    """At-rest force readings (n, 12) [N] of 12 default dipole sensors through the force model."""
    sensor, model = DipoleTactileSensor(), default_tactile_model()
    rng = np.random.default_rng(seed)
    out = np.empty((n, 12))
    for k in range(12):
        _, field = sensor.measure(np.arange(n) / 30.0, np.zeros((n, 3)), rng)
        out[:, k] = np.asarray(model.magnitude(field), float)
    return out


def test_sensor_noise_drives_the_ungated_reflex_but_not_the_gated_one() -> None:
    rest = _rest_forces(300, seed=3)
    assert rest.max() < CONTACT_ON_FORCE  # the margin the threshold is chosen with
    gated = ContactSignals(FORCE_GAIN)
    ungated = ContactSignals(FORCE_GAIN, on_force=0.0, off_force=0.0)
    p_gated, p_ungated = [], []
    for f in rest:
        for signals, out in ((gated, p_gated), (ungated, p_ungated)):
            _, _, contact = signals(f[:6], f[6:])
            p_e, p_f = snake.local_reflex(contact)
            out.append(np.maximum(p_e, p_f).max())
    assert max(p_gated) == 0.0
    # the reflex is scale-free: readings of a few mN give nearly full feedback without the gate
    assert np.median(p_ungated) > 0.5


def test_reflex_releases_the_step_the_contact_ends() -> None:
    signals = ContactSignals(FORCE_GAIN)
    noise = _rest_forces(40, seed=4)
    force = noise.copy()
    force[10:20, 0] = 0.5  # B1's first left sensor pressed for 10 steps
    force[20, 0] = 0.02    # falling through the hysteresis band: still touching
    p_e_link1 = []
    for f in force:
        _, _, contact = signals(f[:6], f[6:])
        p_e, _ = snake.local_reflex(contact)
        p_e_link1.append(float(p_e[0]))
    p_e_link1 = np.asarray(p_e_link1)
    assert (p_e_link1[:10] == 0).all()
    # left head contact -> p_e of L1 = 1 (J_1 = -1: same side), to within the reflex's delta
    assert p_e_link1[10:21] == pytest.approx(1.0, abs=1e-4)
    assert (p_e_link1[21:] == 0).all()


def test_thresholds_are_ordered_and_checked() -> None:
    assert 0 < CONTACT_OFF_FORCE < CONTACT_ON_FORCE
    with pytest.raises(ValueError, match="on_force"):
        ContactSignals(FORCE_GAIN, on_force=0.01, off_force=0.02)
    with pytest.raises(ValueError, match="expected \\(12,\\)"):
        ContactSignals(FORCE_GAIN)(np.zeros(5), np.zeros(6))
