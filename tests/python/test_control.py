"""Controllers (snake.control): adapters, frozen C1, the five methods, training recipes."""

from __future__ import annotations

import dataclasses
import json
import logging

import gymnasium as gym
import numpy as np
import pytest

import snake
import snake.envs
from snake.control.adapters import (
    C1_OBS_SCALE,
    MAZE_OBS_SCALE,
    OBS_CLIP,
    FlatOptionAction,
    ScaledObservation,
)
from snake.control.controllers import METHODS, load_controller
from snake.control.registry import available_policies, policy_metadata, policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.training.configs import load_recipe
from snake.training.train_tasks import C1_OPTIONS, TRAINING_SETTINGS, make_c1_env, run_recipe

SHIPPED = available_policies()


def test_flat_option_action_maps_to_the_env_dict():
    env = gym.make("snake/ContactMaze-v0", preset="paper", action_space="dict",
                   feedback_owner="local")
    try:
        w = FlatOptionAction(env)
        assert w.action_space.shape == (5,)
        assert w.action_space.high[-1] == len(env.unwrapped.config.options) - 1
        w.termination = 0.3
        a = w.action(np.array([2.0, -0.5, 0.1, 0.0, 3.4], np.float32))
        # primitive clipped to the env's [-1, 1]; option rounded to the nearest index
        np.testing.assert_allclose(a["tonic"], [1.0, -0.5, 0.1, 0.0])
        assert a["option"] == 3
        np.testing.assert_allclose(a["termination"], [0.3])
    finally:
        env.close()


def test_scaled_observation_divides_and_clips():
    env = make_c1_env(level=0)
    try:
        raw_env = env.unwrapped
        obs, _ = env.reset(seed=1)
        raw = raw_env._compute_obs()
        np.testing.assert_allclose(obs, np.clip(raw / C1_OBS_SCALE, -OBS_CLIP, OBS_CLIP),
                                   rtol=1e-6)
        assert env.observation_space.contains(obs)
        assert MAZE_OBS_SCALE.shape == (19,)
        with pytest.raises(ValueError, match="does not fit"):
            ScaledObservation(env, MAZE_OBS_SCALE)
    finally:
        env.close()


def test_task_level_changes_accepting_radius():
    env = make_c1_env(level=0)
    try:
        env.reset(seed=0)
        assert env.unwrapped.config.reward.accept_radius == pytest.approx(0.5)
        env.get_wrapper_attr("set_level")(6)
        assert env.get_wrapper_attr("get_level")() == 6
        assert env.unwrapped.config.reward.accept_radius == pytest.approx(0.15)
        # the K_f options of the learned controllers replace the env default
        assert tuple(env.unwrapped.config.options) == C1_OPTIONS
    finally:
        env.close()


def test_shipped_c1_has_provenance():
    assert "c1" in SHIPPED, "the C1 policy must be shipped"
    meta = policy_metadata("c1")
    assert meta["command"].startswith("snake train c1")
    assert meta["seed"] == meta["recipe"]["seed"]
    # the shipped C1 is the behaviour clone (0 PPOC steps): its cloning log is recorded
    assert meta["num_timesteps"] > 0 or meta["warm_start"]["samples"] > 0
    assert meta["training_wall_time_s"] > 0
    assert policy_path("c1").stat().st_size < 1_000_000
    assert policy_path("c1").with_name(meta["files"]["curve"]).is_file()


def test_c1_policy_is_deterministic_and_keeps_its_option():
    ctrl = load_controller("c1")
    env = ctrl.make_env("free")
    try:
        obs, info = env.reset(seed=2)
        ctrl.reset(2)
        a1 = ctrl.act(obs, info)
        ctrl.reset(2)
        a2 = ctrl.act(obs, info)
        np.testing.assert_array_equal(a1["tonic"], a2["tonic"])
        assert a1["option"] == a2["option"]
        options, betas = [], []
        for _ in range(200):
            a = ctrl.act(obs, info)
            assert env.action_space.contains(a)
            obs, *_, info = env.step(a)
            options.append(a["option"])
            betas.append(ctrl.policy.beta)
        # call-and-return with deterministic termination: the option can change at step k
        # only if the option active at step k - 1 had beta > 0.5 there
        for k in range(1, len(options)):
            if options[k] != options[k - 1]:
                assert betas[k - 1] > 0.5
    finally:
        env.close()


@pytest.mark.parametrize("method", METHODS)
def test_every_method_drives_its_maze_env(method):
    try:
        ctrl = load_controller(method)
    except FileNotFoundError as err:
        # only components that were not trained to target may be missing
        assert method in ("af-learning", "mpf-learning", "c1+"), err
        assert "snake train" in str(err)
        return
    env = ctrl.make_env("maze")
    try:
        base = env.unwrapped
        feedback, owner = {"c1": ("af", "none"), "af-local": ("af", "local"),
                           "mpf-local": ("mpf", "local"), "af-learning": ("af", "regulator"),
                           "mpf-learning": ("mpf", "regulator"),
                           "c1+": ("none", "none")}[method]
        assert (base.config.feedback, base.feedback_owner) == (feedback, owner)
        obs, info = env.reset(seed=5)
        ctrl.reset(5)
        for _ in range(100):
            a = ctrl.act(obs, info)
            assert env.action_space.contains(a)
            obs, _, term, trunc, info = env.step(a)
            if owner == "none":  # no sensory feedback into the CPG
                assert not np.any(info["feedback_p_e"]) and not np.any(info["feedback_p_f"])
            if term or trunc:
                break
    finally:
        env.close()


def test_local_reflex_feedback_follows_contacts():
    """AF-local in a maze: p = local_reflex(N) of the previous step's contacts, and some
    contact happens within 40 s for seed 0 (the maze lies between start and goal)."""
    ctrl = load_controller("af-local")
    env = ctrl.make_env("maze")
    try:
        obs, info = env.reset(seed=0)
        ctrl.reset(0)
        n_contact = 0
        for _ in range(2000):
            contact = info["contact"].copy()
            obs, _, term, trunc, info = env.step(ctrl.act(obs, info))
            p_e, p_f = snake.local_reflex(contact)
            np.testing.assert_allclose(info["feedback_p_e"], p_e, atol=1e-12)
            np.testing.assert_allclose(info["feedback_p_f"], p_f, atol=1e-12)
            n_contact += bool(np.any(np.abs(contact) > 0))
            if term or trunc:
                break
        assert n_contact > 0
    finally:
        env.close()


def test_unknown_method_is_rejected():
    with pytest.raises(ValueError, match="method must be one of"):
        load_controller("af-global")


def test_c1_smoke_training_writes_checkpoints_and_resumes(tmp_path, caplog, monkeypatch):
    import functools

    from snake.training import train_tasks
    from snake.training.warm_start import SteeringWarmStart

    # 1000 teacher steps per level (the default: 3000) keep the smoke run short
    monkeypatch.setattr(train_tasks, "SteeringWarmStart",
                        functools.partial(SteeringWarmStart, steps_per_level=1000))
    run = tmp_path / "c1"
    with caplog.at_level(logging.INFO, logger="snake.training.warm_start"):
        # max_level 2: 3 levels of demonstrations keep the smoke run short (the recipe: 0-12)
        m = run_recipe("c1", run, total_timesteps=1024, n_envs=2, vec_env="dummy",
                       progress=False, checkpoint_every=1024, max_level=2)
    assert m.num_timesteps == 1024
    assert (run / "checkpoints" / "ckpt_000000001024.zip").is_file()
    assert (run / "checkpoints" / "ckpt_000000000000.zip").is_file()  # the warm start
    state = json.loads((run / "curriculum.json").read_text())
    assert state["level"] == 0
    recipe = json.loads((run / "recipe.json").read_text())
    assert recipe["task"] == "c1" and recipe["n_envs"] == 2
    assert recipe["warm_start"] == "steering"  # the recipe's default
    with caplog.at_level(logging.INFO, logger="snake.training.warm_start"):
        m2 = run_recipe("c1", run, total_timesteps=2048, n_envs=2, vec_env="dummy",
                        progress=False, checkpoint_every=1024)
    clones = [r for r in caplog.records if r.getMessage().startswith("warm start:")]
    assert len(clones) == 1, "a resumed run loads its checkpoint instead of cloning again"
    # the clone itself is checkpoint 0 and ships with its cloning log as the curve
    from snake.training import ship

    warm = json.loads((run / "warm_start.json").read_text())
    assert warm["samples"] == 3 * 1000 and len(warm["losses"]) == warm["epochs"]
    assert warm["losses"][-1]["mean_mse"] < 0.1 * warm["losses"][0]["mean_mse"]
    dest = tmp_path / "policies"
    dest.mkdir()
    ship.ship_policy("c1", run, "ckpt_000000000000.zip", "snake train c1", dest=dest)
    meta = json.loads((dest / "c1.json").read_text())
    assert meta["num_timesteps"] == 0 and meta["warm_start"]["samples"] == warm["samples"]
    assert meta["training_wall_time_s"] == pytest.approx(warm["wall_time_s"])
    assert (dest / "c1_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for task, bad in (("c1", "bc"), ("r2", "steering"), ("c1+", "none")):
        with pytest.raises(ValueError, match="warm_start"):
            run_recipe(task, tmp_path / "x", total_timesteps=1024, n_envs=2, vec_env="dummy",
                       progress=False, warm_start=bad)
    assert not (tmp_path / "x").exists()  # rejected before anything is written
    # resumed from 1024 rather than restarted: one more rollout of 512 x 2 steps
    assert m2.num_timesteps == 2048
    assert len(list((run / "logs").glob("run_*"))) == 2


def test_ship_cli_exports_the_checkpoint_with_provenance(tmp_path):
    from snake.training import ship

    run = tmp_path / "c1"
    run_recipe("c1", run, total_timesteps=1024, n_envs=2, vec_env="dummy", progress=False,
               checkpoint_every=1024, warm_start="none")
    dest = tmp_path / "policies"
    dest.mkdir()
    command = f"snake train c1 --run-dir {run} --steps 1024"
    assert ship.main(["c1", "--run-dir", str(run), "--checkpoint", "ckpt_000000001024.zip",
                      "--command", command, "--dest", str(dest), "--notes", "smoke"]) == 0
    src = run / "checkpoints" / "ckpt_000000001024.zip"
    assert not (dest / "c1.zip").exists()  # shipped as tensors, no pickle
    from snake.learning.policy_file import load_policy
    from snake.learning.ppoc import PPOC

    shipped = load_policy(dest / "c1.safetensors").state_dict()
    trained = PPOC.load(src, device="cpu").policy.state_dict()
    assert shipped.keys() == trained.keys()
    assert all(bool((shipped[k] == trained[k]).all()) for k in shipped)  # the same weights
    meta = json.loads((dest / "c1.json").read_text())
    assert meta["files"]["policy"] == "c1.safetensors"
    assert meta["command"] == command and meta["num_timesteps"] == 1024
    assert meta["recipe"]["task"] == "c1" and meta["notes"] == "smoke"
    # the shipped metadata carries the run's settings (new C1s: the training defaults)
    assert meta["settings"] == TRAINING_SETTINGS.to_dict()
    assert (dest / "c1_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_r2_smoke_training_starts_from_the_reflex_clone(tmp_path, monkeypatch):
    import torch as th

    from snake.learning.ppoc import PPOC
    from snake.training import train_tasks
    from snake.training.warm_start import ReflexTeacher

    monkeypatch.setattr(train_tasks, "R2_CLONE_STEPS", 1500)  # the recipe: 24 000
    run = tmp_path / "r2"
    m = run_recipe("r2", run, total_timesteps=1024, n_envs=2, vec_env="dummy",
                   progress=False, feedback="mpf",
                   recipe=load_recipe("r2", None,
                                      ["failure=terminate", "mask_unused_actions=true"]))
    assert m.num_timesteps == 1024
    # the trigger's discarded actions were masked: some of the rollout's, not all
    used = m.rollout_buffer.action_masks
    assert m.mask_unused_actions and 0.0 < used.mean() < 1.0
    # the PPOC envs end an episode at a failure; the reflex demonstrations kept the default
    assert [e.config.failure for e in m.get_env().get_attr("unwrapped")] == ["terminate"] * 2
    # R2 acts on the 19 maze observations with 8 actions (independent mapping), one option
    assert m.observation_space.shape == (19,)
    assert m.action_space.shape == (9,) and m.n_options == 1
    recipe = json.loads((run / "recipe.json").read_text())
    assert recipe["feedback"] == "mpf" and recipe["warm_start"] == "reflex"
    assert recipe["ppoc"]["mask_unused_actions"] is True
    assert recipe["c1_path"] == "snake/policies/c1.safetensors"  # shipped C1, package-relative
    # the run's settings travel with its checkpoints: the frozen C1's, R2's own trigger,
    # action mapping and scale
    c1_settings = policy_settings(policy_path("c1"))
    expected = dataclasses.replace(c1_settings, trigger="link",
                                   regulator_action="independent", regulator_scale=2.0)
    assert recipe["settings"] == expected.to_dict()
    assert policy_settings(run / "checkpoints" / "ckpt_000000000000.zip") == expected
    warm = json.loads((run / "warm_start.json").read_text())
    assert warm["teacher"]["teacher"] == "local_reflex" and warm["samples"] == 1500
    assert warm["action_noise"] == train_tasks.R2_CLONE_NOISE
    # checkpoint 0 is the clone: on maze states it acts as the reflex teacher does
    clone = PPOC.load(run / "checkpoints" / "ckpt_000000000000.zip", device="cpu")
    env = train_tasks.make_r2_env(str(policy_path("c1")), "mpf")
    teacher, rows = ReflexTeacher(), []
    try:
        obs, _ = env.reset(seed=50)
        for _ in range(600):
            a, _, _ = teacher(obs * MAZE_OBS_SCALE)
            rows.append((obs, a))
            obs, *_ = env.step(np.append(a, 0).astype(np.float32))
    finally:
        env.close()
    x = th.as_tensor(np.array([o for o, _ in rows]))
    target = np.array([a for _, a in rows])
    with th.no_grad():
        heads = clone.policy.heads(x)
        mean = heads.mean[:, 0].numpy()
    # the clone's critic is fitted to the run's task-reward returns (terminal +-1, shaping
    # summing to 0 over a goal), not to the paper's (about 70 at gamma 0.99)
    assert float(heads.q.abs().max()) < 3.0
    err = float(((mean - target) ** 2).mean())
    # a zero action scores mean(target^2) (the reflex's p / 2 on the touched links);
    # < 0.7x of it on these unseen states shows the reflex was learnt, with room for the
    # small training set (1 500 samples; measured 0.54x behind the C1 of 2026-12-25)
    assert err < 0.7 * float((target ** 2).mean()), (err, float((target ** 2).mean()))


def test_r2_trains_from_random_weights_without_warm_start(tmp_path):
    run = tmp_path / "r2"
    m = run_recipe("r2", run, total_timesteps=1024, n_envs=2, vec_env="dummy",
                   progress=False, warm_start="none", learning_rate=1e-4)
    assert m.num_timesteps == 1024 and m.learning_rate == 1e-4
    assert json.loads((run / "recipe.json").read_text())["ppoc"]["learning_rate"] == 1e-4
    assert not (run / "warm_start.json").exists()
    assert not (run / "checkpoints" / "ckpt_000000000000.zip").exists()
    with pytest.raises(ValueError, match="learning_rate"):
        run_recipe("r2", tmp_path / "y", total_timesteps=1024, learning_rate=0.0)


def test_regulator_runs_with_the_settings_it_was_trained_with(tmp_path):
    """snake eval / load_controller build an R2's env from the settings of its record."""
    import shutil

    from snake.control.controllers import LearnedRegulatorController

    shipped = policy_path("r2_af")
    assert policy_settings(shipped).trigger == "link"  # shipped r2_af.json
    # a checkpoint in a run dir recorded before `settings` existed: its env_overrides, at
    # the 50 Hz of that time; without the trigger field, the paper's global rule
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    ckpt = run / "checkpoints" / "ckpt_000000020480.safetensors"
    shutil.copy(shipped, ckpt)
    # the weights' network description only: the settings come from the run's record
    network = {"network": json.loads(shipped.with_suffix(".json").read_text())["network"]}
    ckpt.with_suffix(".json").write_text(json.dumps(network))
    # (the shipped R2's K_f options and its 8-value action mapping, which the env
    # overrides of that time could carry)
    legacy = {"alpha_scale": 0.5, "options": [0.5, 0.6, 0.75], "jam_grace": 3.0,
              "randomization": None, "feedback_gain": 0.1, "regulator_action": "independent",
              "regulator_scale": 2.0}
    (run / "recipe.json").write_text(json.dumps({"env_overrides": legacy}))
    settings = policy_settings(ckpt)
    assert settings.trigger == "global" and settings.control_dt == 0.02
    ctrl = LearnedRegulatorController("af-learning", model_path=ckpt)
    env = ctrl.make_env()
    try:
        cfg = env.unwrapped.config
        assert cfg.regulator_trigger == "global" and cfg.sim.control_dt == 0.02
        assert cfg.options == (0.5, 0.6, 0.75) and cfg.feedback_gain == 0.1
    finally:
        env.close()
    # a frozen C1 with other K_f options than R2's training is refused
    (run / "recipe.json").write_text(json.dumps({"env_overrides": {**legacy,
                                                                   "options": [0.5, 1.0]}}))
    with pytest.raises(ValueError, match="K_f options"):
        LearnedRegulatorController("af-learning", model_path=ckpt)
    # no record anywhere: the defaults of new policies
    bare = tmp_path / "r2.safetensors"
    shutil.copy(shipped, bare)
    bare.with_suffix(".json").write_text(json.dumps(network))
    assert policy_settings(bare) == ControllerSettings()


def test_settings_round_trip_and_strict_schema(tmp_path):
    s = ControllerSettings(control_dt=0.02, kf_options=(0.3, 0.6), trigger="global")
    assert ControllerSettings.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert s.rate_hz == pytest.approx(50.0) and s.initial_kf == 0.6
    assert s.obs_scale(19).shape == (19,) and s.obs_scale(13)[0] == np.float32(1.5)
    good = s.to_dict()
    for bad, match in (({**good, "extra": 1}, "unknown"),
                       ({**good, "control_dt": -1}, "control_dt"),
                       ({**good, "kf_options": "0.5"}, "kf_options"),
                       ({**good, "alpha_scale": True}, "alpha_scale"),
                       ({**good, "trigger": "any"}, "trigger"),
                       ({k: v for k, v in good.items() if k != "control_dt"}, "lack")):
        with pytest.raises(ValueError, match=match):
            ControllerSettings.from_dict(bad)
    meta = tmp_path / "p.json"
    meta.write_text(json.dumps({"settings": {**good, "feedback_gain": "x"}}))
    with pytest.raises(ValueError, match="feedback_gain"):
        policy_settings(tmp_path / "p.zip")


def test_shipped_policies_record_their_training_settings():
    """Each shipped policy's settings are what its run recorded (the run's recipe.json)."""
    from snake.control.registry import POLICY_NAMES, policy_metadata

    for name in POLICY_NAMES:
        meta = policy_metadata(name)
        s = policy_settings(policy_path(name))
        assert s == ControllerSettings.from_dict(meta["recipe"]["settings"])
        # trained on the identified simulator at the robot's 30 Hz link (docs/controllers.md)
        assert s.control_dt == pytest.approx(1.0 / 30.0)
        assert s.alpha_scale == 2.0 and s.feedback_gain == 0.2  # the envelope's scale
        assert s.contact_on_force == 0.03 and s.contact_off_force == 0.015


def test_c1plus_warm_start_acts_like_c1():
    """C1+ starts from C1: zero weights on the 6 new inputs, C1's weights elsewhere, so the
    two give the same action means, option logits and betas on any observation; its log std
    is the recipe's."""
    import torch as th
    from stable_baselines3.common.vec_env import DummyVecEnv

    from snake.learning.policy_file import load_policy
    from snake.training.train_tasks import RECIPES, _WarmStartFromC1, make_maze_agent_env

    venv = DummyVecEnv([make_maze_agent_env])
    try:
        plus = _WarmStartFromC1(str(policy_path("c1")), RECIPES["c1+"]["ppoc"])(venv, seed=0)
    finally:
        venv.close()
    c1 = load_policy(policy_path("c1"))
    rng = np.random.default_rng(0)
    x19 = th.as_tensor(rng.uniform(-2, 2, size=(8, 19)).astype(np.float32))
    with th.no_grad():
        h_plus = plus.policy.heads(x19)
        h_c1 = c1.heads(x19[:, :13])
    for name in h_plus._fields:
        if name == "log_std":  # exploration is the recipe's (test_training_episodes.py)
            continue
        th.testing.assert_close(getattr(h_plus, name), getattr(h_c1, name), rtol=1e-5,
                                atol=1e-6)
    log_std = RECIPES["c1+"]["ppoc"]["policy_kwargs"]["log_std_init"]
    assert th.allclose(h_plus.log_std, th.full_like(h_plus.log_std, log_std))
