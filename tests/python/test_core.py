"""Python-side behaviour of the compiled CPG network and reflex functions."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import snake

DT = 0.02  # the control step of the envs [s]


def test_table_one_defaults() -> None:
    p = snake.MatsuokaParams()
    assert (p.a, p.b, p.tau_r, p.tau_a) == (4.6062, 10.0355, 0.7696, 1.7728)
    assert (p.c, p.a_psi, p.w_desc, p.w_asc) == (0.5, 2.0935, 8.8669, 0.7844)
    assert pickle.loads(pickle.dumps(p)) == p
    assert snake.MatsuokaParams(c=0.2) != p
    w = snake.default_coupling(4)
    np.testing.assert_array_equal(np.diag(w, -1), [8.8669] * 3)
    np.testing.assert_array_equal(np.diag(w, 1), [0.7844] * 3)
    custom = snake.MatsuokaParams(w_desc=2.0, w_asc=0.5)
    np.testing.assert_array_equal(snake.head_leading_coupling(5, custom),
                                  np.asarray(snake.default_coupling(5, custom)).T)


def test_network_shapes_and_defaults() -> None:
    net = snake.MatsuokaNetwork()
    assert net.n_links == 4 and net.feedback == "af"
    assert net.state.shape == (4, 4)
    z = net.step(DT, np.full(4, 0.5), [0.5] * 4)
    assert z.shape == (4,)
    np.testing.assert_array_equal(z, net.output)
    batch = snake.MatsuokaBatch(16, feedback="mpf")
    assert batch.state.shape == (16, 4, 4)
    assert batch.step(DT, np.zeros((16, 4)), np.zeros((16, 4)), kf=np.ones(16)).shape == (16, 4)


def test_rollout_equals_repeated_steps() -> None:
    rng = np.random.default_rng(3)
    u_e, u_f = rng.uniform(0, 1, (2, 200, 4))
    p_e = rng.uniform(0, 1, (200, 4))
    kf = rng.uniform(0.5, 1.5, 200)
    a, b = snake.MatsuokaNetwork(), snake.MatsuokaNetwork()
    z_roll = a.rollout(DT, 200, u_e, u_f, p_e=p_e, kf=kf)
    z_step = np.array([b.step(DT, u_e[t], u_f[t], p_e=p_e[t], kf=kf[t]) for t in range(200)])
    np.testing.assert_array_equal(z_roll, z_step)  # same kernel, bit-identical
    np.testing.assert_array_equal(a.state, b.state)


def test_missing_feedback_means_zero_feedback() -> None:
    # Many calls, so stale memory read in place of the default would show up.
    rng = np.random.default_rng(8)
    for feedback in ("af", "mpf"):
        a, b = snake.MatsuokaNetwork(feedback=feedback), snake.MatsuokaNetwork(feedback=feedback)
        for _ in range(300):
            u_e, u_f, p = rng.uniform(0, 1, (3, 4))
            np.testing.assert_array_equal(
                a.step(DT, u_e, u_f, p_e=p), b.step(DT, u_e, u_f, p_e=p, p_f=np.zeros(4))
            )
            np.testing.assert_array_equal(
                a.step(DT, u_e, u_f, p_f=p), b.step(DT, u_e, u_f, p_e=np.zeros(4), p_f=p)
            )
        batch_a = snake.MatsuokaBatch(3, feedback=feedback)
        batch_b = snake.MatsuokaBatch(3, feedback=feedback)
        for _ in range(100):
            u, p = rng.uniform(0, 1, (2, 3, 4))
            np.testing.assert_array_equal(
                batch_a.step(DT, u, u, p_e=p), batch_b.step(DT, u, u, p, np.zeros((3, 4)))
            )


def test_batch_rows_are_independent_networks() -> None:
    rng = np.random.default_rng(5)
    batch = snake.MatsuokaBatch(5, feedback="af")
    nets = [snake.MatsuokaNetwork(feedback="af") for _ in range(5)]
    for _ in range(100):
        u_e, u_f, p_e, p_f = rng.uniform(0, 1, (4, 5, 4))
        kf = rng.uniform(0.5, 1.5, 5)
        z = batch.step(DT, u_e, u_f, p_e, p_f, kf)
        for k, net in enumerate(nets):
            np.testing.assert_array_equal(z[k], net.step(DT, u_e[k], u_f[k], p_e[k], p_f[k], kf[k]))


def test_state_is_assignable_but_not_mutable_in_place() -> None:
    net = snake.MatsuokaNetwork(n_links=2)
    new = np.arange(8.0).reshape(4, 2)
    net.state = new
    np.testing.assert_array_equal(net.state, new)
    with pytest.raises(ValueError, match="read-only"):
        net.state[0, 0] = 1.0  # a silent edit of a copy would be a trap
    batch = snake.MatsuokaBatch(3, n_links=2)
    batch.state = np.ones((3, 4, 2))
    np.testing.assert_array_equal(batch.state, 1.0)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda n: n.step(0.0, 0.5, 0.5), "dt must be > 0"),
        (lambda n: n.step(-DT, 0.5, 0.5), "dt must be > 0"),
        (lambda n: n.step(np.nan, 0.5, 0.5), "dt must be finite"),
        (lambda n: n.step(DT, [0.5, np.nan, 0, 0], 0.5), "u_e contains NaN"),
        (lambda n: n.step(DT, 0.5, 0.5, p_f=[np.inf] * 4), "p_f contains NaN or inf"),
        (lambda n: n.step(DT, 0.5, 0.5, kf=0.0), "kf must be > 0"),
        (lambda n: n.step(DT, np.zeros(3), 0.5), r"u_e has shape \(3,\), expected \(4,\)"),
        (lambda n: n.step(DT, np.zeros((2, 4)), 0.5), "u_e has shape"),
        (lambda n: n.step(DT, "abc", 0.5), "u_e must be a real number"),
        (lambda n: n.rollout(DT, 10, np.zeros((9, 4)), 0.5), "u_e has shape"),
        (lambda n: n.rollout(DT, 10, 0.5, 0.5, kf=np.ones(3)), "kf must be a scalar"),
        (lambda n: n.rollout(DT, 0, 0.5, 0.5), "n_steps must be >= 1"),
        (lambda n: setattr(n, "state", np.zeros((4, 3))), "state has shape"),
        (lambda n: setattr(n, "state", np.full((4, 4), np.nan)), "state contains NaN"),
        (lambda n: n.step(1e200, 0.5, 0.5), "integration produced NaN or inf"),
    ],
)
def test_bad_input_raises_and_keeps_state(call, message: str) -> None:
    net = snake.MatsuokaNetwork()
    net.rollout(DT, 50, 0.5, 0.5)
    before = net.state.copy()
    with pytest.raises(ValueError, match=message):
        call(net)
    np.testing.assert_array_equal(net.state, before)


def test_bad_construction_raises() -> None:
    with pytest.raises(ValueError, match="unknown feedback form 'AFF'"):
        snake.MatsuokaNetwork(feedback="AFF")
    with pytest.raises(ValueError, match="tau_r must be > 0"):
        snake.MatsuokaNetwork(params=snake.MatsuokaParams(tau_r=0.0))
    with pytest.raises(ValueError, match="tau_a must be > 0"):
        snake.MatsuokaParams(tau_a=-1.0)
    with pytest.raises(ValueError, match=r"coupling has shape \(3, 3\), expected \(4, 4\)"):
        snake.MatsuokaNetwork(coupling=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="coupling contains NaN"):
        snake.MatsuokaNetwork(coupling=np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match=r"params must be a snake\.MatsuokaParams"):
        snake.MatsuokaNetwork(params={"a": 1.0})
    with pytest.raises(ValueError, match="batch must be >= 1"):
        snake.MatsuokaBatch(0)


def test_batch_bad_input_keeps_state() -> None:
    batch = snake.MatsuokaBatch(4)
    before = batch.state.copy()
    with pytest.raises(ValueError, match=r"u_e has shape \(3, 4\), expected \(4, 4\)"):
        batch.step(DT, np.zeros((3, 4)), np.zeros((4, 4)))
    with pytest.raises(ValueError, match=r"kf must be a scalar or have shape \(4,\)"):
        batch.step(DT, np.zeros((4, 4)), np.zeros((4, 4)), kf=np.ones(2))
    with pytest.raises(ValueError, match="kf must be > 0"):
        batch.step(DT, np.zeros((4, 4)), np.zeros((4, 4)), kf=[1.0, 1.0, -1.0, 1.0])
    np.testing.assert_array_equal(batch.state, before)


def test_custom_coupling_changes_the_phase_pattern() -> None:
    # Without coupling, identically started links stay in lock-step; the default
    # descending coupling must make them differ (a travelling wave needs that).
    n_steps = 1500
    free = snake.MatsuokaNetwork(coupling=np.zeros((4, 4)), feedback="none")
    z_free = free.rollout(DT, n_steps, 0.5, 0.5)
    np.testing.assert_array_equal(z_free[:, 0], z_free[:, 3])
    chain = snake.MatsuokaNetwork(feedback="none")
    z_chain = chain.rollout(DT, n_steps, 0.5, 0.5)
    assert np.abs(z_chain[-500:, 0] - z_chain[-500:, 3]).max() > 0.05


# ---- reflex path ------------------------------------------------------------


def test_normalize_force_reading() -> None:
    f = np.array([0.0, 0.1, 1.0, 10.0])
    sigma = snake.normalize_force(f, 2.0)
    np.testing.assert_allclose(sigma, 2.0 / (1.0 + np.exp(-2.0 * f)) - 1.0, rtol=1e-14, atol=0)
    assert sigma[0] == 0.0 and np.all(np.diff(sigma) > 0) and sigma[-1] < 1.0
    assert isinstance(snake.normalize_force(0.3, 1.0), float)
    assert snake.normalize_force(np.ones((2, 3)), 1.0).shape == (2, 3)
    with pytest.raises(ValueError, match="a must be > 0"):
        snake.normalize_force(1.0, -1.0)
    with pytest.raises(ValueError, match="force contains NaN"):
        snake.normalize_force([1.0, np.nan], 1.0)


def test_contact_vector_single_and_batch() -> None:
    left = np.array([0.5, 0.25, 0.0, 0.3, 0.0, 0.0])
    right = np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.9])
    np.testing.assert_allclose(snake.contact_vector(left, right), [0.75, -0.2, 0.3, 0.0, -0.9])
    batch = snake.contact_vector(np.stack([left, right]), np.stack([right, left]))
    np.testing.assert_allclose(batch[1], -batch[0])
    with pytest.raises(ValueError, match=r"left must have shape \(6,\) or \(B, 6\)"):
        snake.contact_vector(np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError, match="must have the same shape"):
        snake.contact_vector(np.zeros((2, 6)), np.zeros((3, 6)))


def test_local_reflex_batch_matches_single() -> None:
    rng = np.random.default_rng(11)
    contacts = rng.uniform(-1, 1, (20, 5)) * (rng.uniform(size=(20, 5)) < 0.5)
    p_e, p_f = snake.local_reflex(contacts)
    assert p_e.shape == p_f.shape == (20, 4)
    for k in range(20):
        e, f = snake.local_reflex(contacts[k])
        np.testing.assert_array_equal(e, p_e[k])
        np.testing.assert_array_equal(f, p_f[k])
    # Normalized by the total contact: each side in [0, 1] and the two sum to <= 1.
    assert p_e.min() >= 0 and p_f.min() >= 0 and (p_e + p_f).max() <= 1.0


def test_decoder_and_trigger() -> None:
    p_e, p_f = snake.decode_regulator_action(np.array([[0.0, 1.0, -1.0, 30.0]] * 2))
    np.testing.assert_allclose(p_e[0], 1 / (1 + np.exp(-np.array([0.0, 1.0, -1.0, 30.0]))))
    np.testing.assert_allclose(p_e + p_f, 1.0)
    assert snake.contact_triggered([0.0, 0.0, 0.0], 0.0) is False
    assert snake.contact_triggered([0.0, 0.1], 0.05) is True
    hits = snake.contact_triggered(np.array([[0.0, 0.0], [0.3, 0.4]]), 0.45)
    np.testing.assert_array_equal(hits, [False, True])
    with pytest.raises(ValueError, match="eps must be >= 0"):
        snake.contact_triggered([1.0], -0.1)
    with pytest.raises(ValueError, match=r"regulator action must have|a must have shape"):
        snake.decode_regulator_action(np.zeros(3))


def test_regulator_feedback_per_link_trigger() -> None:
    """R2's p: decoded everywhere at any contact (global) or only on the touched links."""
    left, right = np.zeros(6), np.zeros(6)
    left[5] = 0.4  # B5 (tail): reflex sets D3 = {B3, B4, B5} and D4 = {B5}
    np.testing.assert_array_equal(snake.link_contact_triggered(left, right, 0.05),
                                  [False, False, True, True])
    a = np.array([3.0, -1.0, 0.5, -6.0])
    d_e, d_f = snake.decode_regulator_action(a)
    g_e, g_f = snake.regulator_feedback(a, left, right, 0.05)  # default: the paper's trigger
    np.testing.assert_array_equal(g_e, d_e)
    np.testing.assert_array_equal(g_f, d_f)
    l_e, l_f = snake.regulator_feedback(a, left, right, 0.05, "link")
    np.testing.assert_array_equal(l_e, [0, 0, d_e[2], d_e[3]])
    np.testing.assert_array_equal(l_f, [0, 0, d_f[2], d_f[3]])
    batch = snake.regulator_feedback(np.stack([a, a]), np.stack([left, 0 * left]),
                                     np.zeros((2, 6)), 0.05, "link")
    np.testing.assert_array_equal(batch[0], [l_e, np.zeros(4)])
    assert snake.link_contact_triggered(np.zeros((3, 6)), np.zeros((3, 6)), 0.0).shape == (3, 4)
    with pytest.raises(ValueError, match="trigger must be"):
        snake.regulator_feedback(a, left, right, 0.05, "links")
    with pytest.raises(ValueError, match="both be single samples"):
        snake.regulator_feedback(np.stack([a]), left, right, 0.05)
