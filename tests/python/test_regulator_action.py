"""R2's action mappings: the paper's (p_e + p_f = 1) and the independent one (zero included).

The independent mapping must hold "no feedback", the local reflex exactly and graded bends;
the env must report which actions acted; shipped policies must keep the mapping they were
trained with (their metadata records none: the paper's).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import snake
from snake.control import load_controller
from snake.control.registry import policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.envs.base import EnvConfig
from snake.envs.contact_maze import ContactMazeEnv


def test_independent_mapping_holds_zero_the_reflex_and_graded_bends():
    rng = np.random.default_rng(3)
    contacts = rng.uniform(-1.0, 1.0, (200, 5)) * (rng.uniform(size=(200, 5)) < 0.5)
    p_e, p_f = snake.local_reflex(contacts)
    a = snake.encode_regulator_action(p_e, p_f, "independent")
    assert a.shape == (200, 8)
    back_e, back_f = snake.decode_regulator_action(a, "independent")
    # the reflex itself, exactly (clip of values already in [0, 1])
    np.testing.assert_array_equal(back_e, p_e)
    np.testing.assert_array_equal(back_f, p_f)
    none_e, none_f = snake.decode_regulator_action(np.full(8, -0.2), "independent")
    assert not none_e.any() and not none_f.any()
    grad_e, _ = snake.decode_regulator_action(np.r_[0.1, 0.3, 0.6, 0.9, np.zeros(4)],
                                              "independent")
    np.testing.assert_allclose(grad_e, [0.1, 0.3, 0.6, 0.9], atol=0)
    # the paper's mapping cannot give p = 0 on a triggered link
    paper_e, paper_f = snake.decode_regulator_action(rng.uniform(-50, 50, (100, 4)))
    np.testing.assert_allclose(paper_e + paper_f, 1.0, atol=1e-12)
    with pytest.raises(ValueError, match="mapping"):
        snake.decode_regulator_action(np.zeros(4), "signed")
    with pytest.raises(ValueError):
        snake.decode_regulator_action(np.zeros(4), "independent")


def test_paper_encoding_is_the_reflex_teachers_action():
    # the warm start's ReflexTeacher writes the reflex's share as logit(q) (q in [0.02, 0.98])
    p_e, p_f = snake.local_reflex(np.array([0.7, 0.6, 0.2, 0.0, -0.6]))
    a = snake.encode_regulator_action(p_e, p_f, "paper", 0.02)
    total = p_e + p_f
    q = np.clip(p_e / np.maximum(total, 1e-12), 0.02, 0.98)
    np.testing.assert_allclose(a, np.where(total > 0, np.log(q / (1 - q)), 0.0), atol=1e-12)


def _env(**overrides) -> ContactMazeEnv:
    return ContactMazeEnv(feedback_owner="regulator", randomization=None, **overrides)


def test_env_decodes_the_independent_mapping_and_reports_the_used_actions():
    env = _env(regulator_action="independent", regulator_scale=2.0, regulator_trigger="link")
    try:
        assert env.action_space.shape == (8,)
        env.reset(seed=0)
        # B3's left sensor touches: links 2 and 3 (D2, D3) fire with the per-link trigger
        env.sigma_left = np.array([0, 0, 0, 0.3, 0, 0.0])
        env.sigma_right = np.zeros(6)
        action = np.array([0.25, 0.5, -0.4, 0.3, 0.1, 0.0, 0.2, 0.4])
        *_, p_e, p_f = env._preprocess_action(action)
        np.testing.assert_allclose(p_e, [0.0, 1.0, 0.0, 0.0])  # 2 * 0.5, clip(2 * -0.4)
        np.testing.assert_allclose(p_f, [0.0, 0.0, 0.4, 0.0])
        used = env._compute_info()["action_used"]
        # link 3's extensor chose p = 0: still an action that acted
        np.testing.assert_array_equal(used, [False, True, True, False] * 2)
        obs, *_ = env.step(np.zeros(8, np.float32))
        assert obs.shape == (19,)
    finally:
        env.close()


def test_env_paper_mapping_is_unchanged():
    env = _env()
    try:
        assert EnvConfig().regulator_action == "paper"
        assert env.action_space.shape == (4,)
        env.reset(seed=0)
        env.sigma_left = np.array([0, 0, 0, 0.3, 0, 0.0])
        env.sigma_right = np.zeros(6)
        *_, p_e, p_f = env._preprocess_action(np.array([0.0, 0.5, -0.5, 1.0]))
        expected = 1 / (1 + np.exp(-6.0 * np.array([0.0, 0.5, -0.5, 1.0])))
        np.testing.assert_allclose(p_e, expected, atol=1e-12)  # the global trigger: all links
        np.testing.assert_allclose(p_e + p_f, 1.0, atol=1e-12)
        assert env._compute_info()["action_used"].all()
    finally:
        env.close()
    with pytest.raises(ValueError, match="regulator_action"):
        EnvConfig(regulator_action="signed")


def test_new_settings_default_to_the_independent_mapping_and_round_trip():
    s = ControllerSettings()
    assert (s.regulator_action, s.regulator_scale) == ("independent", 2.0)
    assert ControllerSettings.from_dict(s.to_dict()) == s
    assert s.env_overrides()["regulator_action"] == "independent"
    old = {k: v for k, v in s.to_dict().items()
           if k not in ("regulator_action", "regulator_scale")}
    legacy = ControllerSettings.from_dict(old)
    assert (legacy.regulator_action, legacy.regulator_scale) == ("paper", 6.0)
    with pytest.raises(ValueError, match="regulator_action"):
        ControllerSettings.from_dict({**s.to_dict(), "regulator_action": 1})


@pytest.mark.parametrize("name", ["r2_af", "r2_mpf"])
def test_shipped_r2_policies_run_with_the_independent_mapping(name):
    path = policy_path(name)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["settings"]["regulator_action"] == "independent"  # trained after the choice
    settings = policy_settings(path)
    assert (settings.regulator_action, settings.regulator_scale) == ("independent", 2.0)
    controller = load_controller("af-learning" if name == "r2_af" else "mpf-learning",
                                 model_path=path)
    env = controller.make_env("maze")
    try:
        assert env.unwrapped.config.regulator_action == "independent"
        assert env.action_space.shape == (8,) == (controller.policy.net.primitive_dim,)
        obs, info = env.reset(seed=5)
        controller.reset(seed=5)
        for _ in range(20):
            obs, *_ = env.step(controller.act(obs, info))
    finally:
        env.close()


def test_a_record_without_the_mapping_loads_as_the_papers(tmp_path):
    """Policies recorded before the choice existed (no ``regulator_action``) are the paper's."""
    meta = json.loads(policy_path("r2_af").with_suffix(".json").read_text())
    del meta["settings"]["regulator_action"], meta["settings"]["regulator_scale"]
    old = tmp_path / "old_r2.json"
    old.write_text(json.dumps(meta))
    settings = policy_settings(old)
    assert (settings.regulator_action, settings.regulator_scale) == ("paper", 6.0)


def test_the_robot_host_decodes_the_mapping_of_the_policys_settings():
    # the host (snake.hw.policies) runs the env's decoder with R2's recorded mapping
    from snake.hw.policies import LearnedRegulatorPolicy, Observation

    action = np.array([0.5, 0.1, -0.3, 0.2, 0.0, 0.4, 0.3, -1.0])

    class FakeRegulator:  # a fixed R2 action and C1 output in place of the policy files
        settings = ControllerSettings(control_dt=0.02, trigger="link")  # independent, 2

        def reset(self, seed=None):
            pass

        def act(self, obs):
            return action

        def tonic(self, c1_obs):
            return np.zeros(4), 0, 0.0

    policy = LearnedRegulatorPolicy(FakeRegulator())
    policy(Observation(np.zeros(8), np.zeros(5), "sim"))
    sigma = np.r_[0.0, 0.0, 0.0, 0.3, np.zeros(8)]  # B3's left sensor: links 2 and 3 fire
    p_e, p_f = policy.feedback(sigma)
    np.testing.assert_allclose(p_e, [0.0, 0.2, 0.0, 0.0])
    np.testing.assert_allclose(p_f, [0.0, 0.8, 0.6, 0.0])


def test_ppoc_trains_r2_with_the_independent_mapping_and_masks_per_side():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from snake.learning.ppoc import PPOC
    from snake.training.train_tasks import make_r2_env

    c1 = str(policy_path("c1"))
    # the escape start: the robot bent and touching inside the pocket, so the trigger fires
    venv = DummyVecEnv([lambda: make_r2_env(c1, "af", regulator_action="independent",
                                            regulator_scale=2.0, regulator_trigger="link",
                                            task="escape")])
    assert venv.action_space.shape == (9,)  # 8 actions and the option
    model = PPOC("MlpPolicy", venv, seed=0, n_steps=96, batch_size=32, n_epochs=1,
                 mask_unused_actions=True, device="cpu")
    model.learn(96)
    masks = model.rollout_buffer.action_masks.reshape(-1, 8)
    # a link's two sides act together (both 1 or both 0)
    np.testing.assert_array_equal(masks[:, :4], masks[:, 4:])
    assert 0 < masks.mean() < 1  # touching links acted, the others did not
    venv.close()
