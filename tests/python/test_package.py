"""The package as the ecosystem uses it (issue 18, points 1-4, 8, 9).

Ids registered by a bare ``import snake`` (also in SubprocVecEnv workers), tuned defaults
and the ``paper`` preset, Box actions that plain SB3 trains on, YAML configs with
``--config`` / ``--set`` and run records, policy files without pickles, umask-following modes.
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import json
import os
import pickle
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from snake.configfile import parse_assignment
from snake.control.option_policy import OptionPolicy
from snake.control.registry import POLICY_NAMES, available_policies, policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.envs import ENV_SPECS, TASK_SPECS
from snake.learning.policy_file import (
    UntrustedPolicyError,
    is_run_checkpoint,
    load_policy,
    parse_network_spec,
    save_policy,
)
from snake.training.configs import dump_config, load_recipe, record_run
from snake.training.registered_envs import PAPER_SETTINGS, preset_overrides
from snake.training.ship import convert_policy
from snake.training.train_tasks import (
    C1_ENV_OVERRIDES,
    C1_TEACHER_KF,
    RECIPES,
    TRAINING_SETTINGS,
    c1_teacher,
)

IDS = sorted([*ENV_SPECS, *TASK_SPECS])
ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


def _run(code: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    script = cwd / "script.py"
    script.write_text(textwrap.dedent(code))
    return subprocess.run([sys.executable, str(script)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=ENV)


# ------------------------------------------------------------------ 1. registration
def test_bare_import_registers_every_id_without_pybullet_or_torch(tmp_path):
    res = _run("""
        import sys
        import gymnasium
        import snake
        ids = sorted(k for k in gymnasium.registry if k.startswith("snake/"))
        print(ids, "pybullet" in sys.modules, "torch" in sys.modules)
    """, tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("]")[0] + "]" == str(IDS)
    assert res.stdout.split("]")[1].split() == ["False", "False"]


@pytest.mark.slow
def test_plain_sb3_ppo_trains_on_every_id_in_subprocess_workers(tmp_path):
    # a user's script: `import snake`, then SB3's own make_vec_env with SubprocVecEnv (its
    # workers only find the ids if they register on import) and plain PPO: per id one
    # worker (each starts a fresh interpreter, the test's main cost) and 128 steps, two
    # rollouts of 64 with a PPO update between them
    res = _run("""
        import gymnasium
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv

        import snake

        if __name__ == "__main__":
            for env_id in sorted(k for k in gymnasium.registry if k.startswith("snake/")):
                venv = make_vec_env(env_id, n_envs=1, seed=0, vec_env_cls=SubprocVecEnv)
                model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1,
                            seed=0, device="cpu")
                model.learn(128)
                print(env_id, venv.action_space.shape, model.num_timesteps, flush=True)
                venv.close()
    """, tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    # (PyBullet prints its banner to stdout too)
    rows = [line.split() for line in res.stdout.splitlines() if line.startswith("snake/")]
    assert [r[0] for r in rows] == IDS
    assert all(int(r[-1]) >= 128 for r in rows)
    shapes = {r[0]: r[1] for r in rows}
    assert shapes["snake/GoalTracking-v0"] == "(5,)"  # 4 tonic actions + the option
    # R2's actions in the training preset's independent mapping: [p_e (4), p_f (4)]
    assert shapes["snake/ContactMaze-v0"] == "(8,)"


# ------------------------------------------------------------------ 2. presets
@pytest.mark.parametrize("env_id", IDS)
def test_registered_ids_default_to_the_tuned_settings(env_id):
    env = gym.make(env_id)
    try:
        cfg = env.unwrapped.config
        # the values of the training recipe (snake.training.train_tasks), not copies
        for key in ("alpha_scale", "jam_grace", "feedback_gain", "regulator_trigger",
                    "coupling", "c", "u_max", "randomization"):
            assert getattr(cfg, key) == C1_ENV_OVERRIDES[key], key
        assert cfg.options == TRAINING_SETTINGS.kf_options
        assert cfg.sim.control_dt == pytest.approx(TRAINING_SETTINGS.control_dt)
        if getattr(env.unwrapped, "feedback_owner", None) == "regulator":
            # R2's maze runs C1's teacher along the CPG's steering pattern
            assert env.unwrapped.tonic_policy == c1_teacher()
    finally:
        env.close()


def test_paper_preset_is_the_papers_literal_values():
    env = gym.make("snake/ContactMaze-v0", preset="paper")
    try:
        cfg = env.unwrapped.config
        assert cfg.sim.control_dt == pytest.approx(0.02)  # "each time step is about 20 ms"
        assert cfg.options == (0.5, 0.75, 1.0, 1.25, 1.5)
        assert cfg.alpha_scale == 4.0
        assert cfg.feedback_gain == 1.0  # p enters the CPG equations unscaled
        assert cfg.regulator_trigger == "global"  # ||f|| > eps fires R2 on every link
        assert cfg.jam_grace == 0.0 and cfg.jam_time == pytest.approx(0.9)  # 900 ms
        assert cfg.randomization is not None  # Table II ranges on
    finally:
        env.close()
    assert PAPER_SETTINGS != ControllerSettings()  # the two presets differ
    assert preset_overrides("tuned") == C1_ENV_OVERRIDES


def test_keyword_arguments_override_the_preset_and_bad_values_are_refused():
    env = gym.make("snake/GoalTracking-v0", preset="paper", alpha_scale=1.5)
    assert env.unwrapped.config.alpha_scale == 1.5
    assert env.unwrapped.config.options == (0.5, 0.75, 1.0, 1.25, 1.5)
    env.close()
    with pytest.raises(ValueError, match="preset must be one of"):
        gym.make("snake/GoalTracking-v0", preset="fast")
    with pytest.raises(ValueError, match="action_space must be one of"):
        gym.make("snake/GoalTracking-v0", action_space="tuple")
    from snake.envs.goal_tracking import make_config

    with pytest.raises(ValueError, match="either preset or a full config"):
        gym.make("snake/GoalTracking-v0", preset="paper", config=make_config())


# ------------------------------------------------------------------ 3. Box actions
def test_box_action_maps_its_last_entry_to_the_option():
    env = gym.make("snake/ContactMaze-v0", feedback_owner="local")
    try:
        assert isinstance(env.action_space, gym.spaces.Box)
        assert env.action_space.shape == (5,)
        options = env.unwrapped.config.options
        assert env.action_space.high[-1] == len(options) - 1
        env.reset(seed=0)
        for raw, index in ((1.4, 1), (0.6, 1), (9.0, len(options) - 1), (-2.0, 0)):
            obs, *_ = env.step(np.array([0, 0, 0, 0, raw], np.float32))
            assert obs[12] == pytest.approx(options[index])  # zeta_13: the K_f in use
    finally:
        env.close()


def test_dict_action_is_a_constructor_option():
    env = gym.make("snake/GoalTracking-v0", action_space="dict")
    try:
        assert isinstance(env.action_space, gym.spaces.Dict)
        env.reset(seed=0)
        last = len(env.unwrapped.config.options) - 1
        obs, *_ = env.step({"tonic": np.zeros(4, np.float32), "option": last})
        assert obs[12] == pytest.approx(env.unwrapped.config.options[last])
    finally:
        env.close()


# ------------------------------------------------------------------ 8. policy files
@pytest.fixture(scope="module")
def run_checkpoint(tmp_path_factory) -> Path:
    """A PPOC checkpoint in a run directory, of a model built on the registered Box id."""
    from snake.control.adapters import ScaledObservation
    from snake.learning.ppoc import PPOC
    from snake.training.train_tasks import C1_OBS_SCALE

    run = tmp_path_factory.mktemp("run")
    env = ScaledObservation(gym.make("snake/GoalTracking-v0"), C1_OBS_SCALE)
    model = PPOC("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=3,
                 policy_kwargs={"net_arch": [16, 16], "log_std_init": -0.5}, device="cpu")
    model.learn(32)  # one update: weights away from the initialization
    env.close()
    (run / "checkpoints").mkdir()
    (run / "recipe.json").write_text(json.dumps({"settings": ControllerSettings().to_dict()}))
    path = run / "checkpoints" / "ckpt_000000000032.zip"
    model.save(path)
    return path


def test_converted_policy_acts_exactly_like_its_zip(run_checkpoint, tmp_path):
    weights = convert_policy(run_checkpoint, tmp_path / "mine")
    meta = json.loads((tmp_path / "mine.json").read_text())
    assert weights.name == "mine.safetensors" and meta["files"]["policy"] == weights.name
    assert meta["converted_from"]["file"] == run_checkpoint.name
    assert len(meta["converted_from"]["sha256"]) == 64
    assert policy_settings(weights) == ControllerSettings()
    a, b = OptionPolicy(run_checkpoint), OptionPolicy(weights)
    rng = np.random.default_rng(0)
    for _ in range(30):
        x = rng.normal(size=13).astype(np.float32)
        ra, rb = a(x), b(x)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:] == rb[1:]


def test_shipped_policies_are_safetensors_with_metadata():
    folder = policy_path("c1").parent
    assert not list(folder.glob("*.zip")), "convert with tools/convert_policies.py"
    assert available_policies() == list(POLICY_NAMES)
    for name in POLICY_NAMES:
        path = policy_path(name)
        meta = json.loads(path.with_suffix(".json").read_text())
        assert meta["files"]["policy"] == path.name
        parse_network_spec(meta["network"])
        ControllerSettings.from_dict(meta["settings"])
        policy = OptionPolicy(path)
        assert policy.obs_dim == (13 if name == "c1" else 19)


class _Payload:
    """Pickles as ``open(marker, "w")``: unpickling it creates ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _crafted_zip(src: Path, dest: Path, marker: Path) -> Path:
    """``src`` with its observation space replaced by the pickled payload."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "data":
                meta = json.loads(data)
                meta["observation_space"][":serialized:"] = base64.b64encode(
                    pickle.dumps(_Payload(marker))).decode()
                data = json.dumps(meta).encode()
            zout.writestr(item, data)
    return dest


def test_crafted_zip_is_refused_by_snake_eval_and_does_not_run(run_checkpoint, tmp_path):
    marker = tmp_path / "pwned"
    evil = _crafted_zip(run_checkpoint, tmp_path / "policy.zip", marker)
    res = subprocess.run([sys.executable, "-m", "snake.cli", "eval", "--method", "c1",
                          "--task", "free", "--episodes", "1", "--model", str(evil)],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300, env=ENV)
    assert res.returncode != 0
    assert "refusing to load" in res.stderr and "--trust" in res.stderr
    assert not marker.exists()
    # the payload is real: with --trust the same file runs it
    subprocess.run([sys.executable, "-c", "import sys; from snake.learning.policy_file import "
                    "load_policy; load_policy(sys.argv[1], trust=True)", str(evil)],
                   cwd=tmp_path, capture_output=True, timeout=300, env=ENV)
    assert marker.exists()


def test_training_refuses_an_untrusted_c1_zip_before_writing(run_checkpoint, tmp_path):
    from snake.training.train_tasks import run_recipe

    marker = tmp_path / "pwned"
    evil = _crafted_zip(run_checkpoint, tmp_path / "c1.zip", marker)
    for task in ("r2", "c1+"):
        with pytest.raises(UntrustedPolicyError, match="--trust"):
            run_recipe(task, tmp_path / "run", total_timesteps=64, c1_path=str(evil),
                       vec_env="dummy", progress=False)
    assert not marker.exists() and not (tmp_path / "run").exists()


def test_only_own_run_checkpoints_load_without_trust(run_checkpoint, tmp_path):
    assert is_run_checkpoint(run_checkpoint)
    load_policy(run_checkpoint)
    copy = tmp_path / "checkpoints" / run_checkpoint.name
    copy.parent.mkdir()
    copy.write_bytes(run_checkpoint.read_bytes())
    assert not is_run_checkpoint(copy)  # no recipe.json: not a run directory
    with pytest.raises(UntrustedPolicyError):
        load_policy(copy)
    (tmp_path / "recipe.json").write_text("{}")
    copy.chmod(0o646)
    assert not is_run_checkpoint(copy)  # writable by others
    copy.chmod(0o644)
    assert is_run_checkpoint(copy)
    load_policy(copy, trust=True)


def test_safetensors_metadata_is_checked(run_checkpoint, tmp_path):
    weights = convert_policy(run_checkpoint, tmp_path / "p")
    meta_path = tmp_path / "p.json"
    good = json.loads(meta_path.read_text())
    bad_cases = [
        ({**good["network"], "net_arch": [32, 16]}, "do not match|expected float32"),
        ({**good["network"], "extra": 1}, "network keys"),
        ({**good["network"], "activation": "os.system"}, "activation"),
        ({**good["network"], "format": "pickle"}, "format"),
        ({**good["network"], "action_low": [float("nan")] * 5}, "finite"),
    ]
    for network, match in bad_cases:
        meta_path.write_text(json.dumps({**good, "network": network}))
        with pytest.raises(ValueError, match=match):
            load_policy(weights)
    meta_path.write_text(json.dumps(good))
    weights.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not a header}")
    with pytest.raises(ValueError, match="not a readable safetensors"):
        load_policy(weights)
    with pytest.raises(ValueError, match="a policy file is"):
        load_policy(tmp_path / "p.pt")


# ------------------------------------------------------------------ 4. configs
def test_shipped_configs_are_the_recipes(tmp_path):
    for task in ("c1", "r2", "c1+"):
        recipe = load_recipe(task)
        assert recipe == RECIPES[task]
        # 8 envs x 256 steps: the rollout of 2048 transitions the recipes were tuned at
        assert recipe["n_envs"] == 8 and recipe["ppoc"]["n_steps"] * recipe["n_envs"] == 2048
        assert recipe["env_id"] in ENV_SPECS
        # the printed YAML reads back as the same recipe
        path = tmp_path / f"{task}.yml"
        path.write_text(dump_config(task, recipe))
        assert load_recipe(task, path) == recipe
    assert RECIPES["r2"]["ppoc"]["learning_rate"] == pytest.approx(3e-5)
    assert RECIPES["c1"]["warm_start"] == "steering"


def test_config_file_and_set_override_in_order(tmp_path):
    cfg = tmp_path / "mine.yml"
    cfg.write_text("r2:\n  n_epochs: 7\n  learning_rate: 1.0e-5\n"
                   "  policy_kwargs:\n    net_arch: [32, 32]\n")
    r = load_recipe("r2", cfg, ["learning_rate=2e-5", "policy_kwargs.log_std_init=-1",
                                "n_timesteps=5000"])
    assert r["ppoc"]["n_epochs"] == 7
    assert r["ppoc"]["learning_rate"] == pytest.approx(2e-5)  # --set after --config
    assert r["ppoc"]["policy_kwargs"] == {"log_std_init": -1.0, "net_arch": [32, 32]}
    assert r["total_timesteps"] == 5000
    assert r["ppoc"]["batch_size"] == RECIPES["r2"]["ppoc"]["batch_size"]  # kept
    assert parse_assignment("a.b=[1, 2]") == (["a", "b"], [1, 2])
    for sets, match in ((["gamma=1.5"], "gamma must be"), (["lr=1"], "unknown keys"),
                        (["n_envs=0"], "n_envs must be"), (["max_level=3"], "unknown keys"),
                        (["policy_kwargs.activation_fn=os.system"], "policy_kwargs must"),
                        (["env_id=CartPole-v1"], "env_id must be"), (["gamma"], "key=value"),
                        (["failure=stop"], "failure must be")):
        with pytest.raises(ValueError, match=match):
            load_recipe("r2", None, sets)
    # the failure rule is a key of the maze recipes; the paper's resampling by default
    assert RECIPES["r2"]["failure"] == RECIPES["c1+"]["failure"] == "resample"
    assert load_recipe("c1+", None, ["failure=terminate"])["failure"] == "terminate"
    with pytest.raises(ValueError, match="unknown keys"):
        load_recipe("c1", None, ["failure=terminate"])
    # C1+'s weight of the shaping term R_att: the env's own by default, >= 0, C1+ only
    from snake.envs.contact_maze import ContactMazeEnv

    assert RECIPES["c1+"]["attract_weight"] == ContactMazeEnv.default_config().reward.w_att
    assert load_recipe("c1+", None, ["attract_weight=0"])["attract_weight"] == 0.0
    with pytest.raises(ValueError, match="attract_weight must be a number >= 0"):
        load_recipe("c1+", None, ["attract_weight=-1"])
    for task in ("c1", "r2"):
        with pytest.raises(ValueError, match="unknown keys"):
            load_recipe(task, None, ["attract_weight=0"])
    # masking the actions the event trigger discarded: R2's key (off by default); C1 and
    # C1+ own every action they take
    assert RECIPES["r2"]["ppoc"]["mask_unused_actions"] is False
    assert load_recipe("r2", None, ["mask_unused_actions=true"])["ppoc"]["mask_unused_actions"]
    for task in ("c1", "c1+"):
        with pytest.raises(ValueError, match="mask_unused_actions is for r2 only"):
            load_recipe(task, None, ["mask_unused_actions=true"])
    # C1's teacher K_f: a key of the c1 recipe, one of the options C1 can select
    assert RECIPES["c1"]["teacher_kf"] == C1_TEACHER_KF
    assert load_recipe("c1", None, ["teacher_kf=0.6"])["teacher_kf"] == 0.6
    with pytest.raises(ValueError, match="teacher_kf must be one of C1's K_f options"):
        load_recipe("c1", None, ["teacher_kf=0.3"])
    for task in ("r2", "c1+"):
        with pytest.raises(ValueError, match="unknown keys"):
            load_recipe(task, None, ["teacher_kf=0.6"])
    cfg.write_text("c1:\n  n_epochs: 2\n")
    with pytest.raises(ValueError, match="expected a mapping with the entry 'r2'"):
        load_recipe("r2", cfg)
    cfg.write_text("r2: [1, 2\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_recipe("r2", cfg)


def test_cli_prints_the_effective_config(tmp_path):
    from snake.cli import main

    out = tmp_path / "out.yml"
    with out.open("w") as f, contextlib.redirect_stdout(f):
        assert main(["train", "c1", "--print-config", "--set", "n_epochs=9"]) == 0
    text = out.read_text()
    assert "n_epochs: 9" in text and text.startswith("c1:\n")
    assert load_recipe("c1", out)["ppoc"]["n_epochs"] == 9


def test_record_is_written_once_and_resumes_are_appended(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    base = {"task": "c1", "settings": ControllerSettings().to_dict(),
            "ppoc": {"learning_rate": 3e-4}, "total_timesteps": 100}
    first = record_run(run, base, argv=["snake", "train", "c1"])
    assert first["event"] == "start"
    (run / "checkpoints").mkdir()
    (run / "checkpoints" / "ckpt_000000000064.zip").write_bytes(b"")
    later = {**base, "ppoc": {"learning_rate": 1e-4}, "total_timesteps": 200}
    second = record_run(run, later, argv=["snake", "train", "c1", "--steps", "200"])
    assert second["event"] == "resume" and second["num_timesteps"] == 64
    assert second["changes"] == {"ppoc.learning_rate": [3e-4, 1e-4],
                                 "total_timesteps": [100, 200]}
    assert json.loads((run / "recipe.json").read_text()) == base  # saved once
    # a run on the shipped C1 recorded while it was a zip resumes on its safetensors form
    r2 = run.parent / "r2"
    (r2 / "checkpoints").mkdir(parents=True)
    record_run(r2, {**base, "c1_path": "snake/policies/c1.zip"})
    (r2 / "checkpoints" / "ckpt_000000000064.zip").write_bytes(b"")
    assert record_run(r2, {**base, "c1_path": "snake/policies/c1.safetensors"})["event"] == \
        "resume"
    with pytest.raises(ValueError, match="c1_path"):
        record_run(r2, {**base, "c1_path": "runs/c1/checkpoints/ckpt_000000000064.zip"})
    other = {**base, "settings": {**base["settings"], "alpha_scale": 4.0}}
    with pytest.raises(ValueError, match=r"settings\.alpha_scale"):
        record_run(run, other)
    assert record_run(run, other, restart=True)["event"] == "restart"
    lines = [json.loads(line) for line in (run / "history.jsonl").read_text().splitlines()]
    assert [e["event"] for e in lines] == ["start", "resume", "restart"]
    assert lines[1]["argv"][-1] == "200"


@pytest.mark.slow
def test_run_recipe_saves_its_config_once_and_records_the_resume(tmp_path):
    from snake.training.train_tasks import run_recipe

    run = tmp_path / "c1"
    small = ["n_steps=64", "batch_size=64", "n_epochs=1", "warm_start=none"]
    run_recipe("c1", run, total_timesteps=64, n_envs=1, vec_env="dummy", progress=False,
               recipe=load_recipe("c1", None, small))
    saved = (run / "recipe.json").read_text()
    run_recipe("c1", run, total_timesteps=128, n_envs=1, vec_env="dummy", progress=False,
               recipe=load_recipe("c1", None, [*small, "learning_rate=1e-4"]))
    assert (run / "recipe.json").read_text() == saved
    history = [json.loads(x) for x in (run / "history.jsonl").read_text().splitlines()]
    assert [h["event"] for h in history] == ["start", "resume"]
    # the C1 config's learning rate (configs/c1.yml) -> the --set one
    assert history[1]["changes"]["ppoc.learning_rate"] == [
        load_recipe("c1")["ppoc"]["learning_rate"], 1e-4]
    assert history[1]["num_timesteps"] >= 64


@pytest.mark.slow
def test_run_recipe_trains_in_an_env_with_the_recipes_failure_rule(tmp_path):
    from snake.envs.contact_maze import ContactMazeEnv
    from snake.training.train_tasks import run_recipe

    run = tmp_path / "c1plus"
    small = ["n_steps=64", "batch_size=64", "n_epochs=1", "failure=terminate",
             "attract_weight=0.5"]
    model = run_recipe("c1+", run, total_timesteps=64, n_envs=1, vec_env="dummy",
                       progress=False, recipe=load_recipe("c1+", None, small))
    config = model.get_env().envs[0].unwrapped.config
    assert config.failure == "terminate"
    # the reward's kind, discount and shaping weight from the recipe, the rest of the maze's
    # reward kept
    default_reward = ContactMazeEnv.default_config().reward
    assert config.reward == dataclasses.replace(default_reward, w_att=0.5, kind="task",
                                                gamma=load_recipe("c1+")["ppoc"]["gamma"])
    recorded = json.loads((run / "recipe.json").read_text())
    assert recorded["failure"] == "terminate" and recorded["attract_weight"] == 0.5
    # checkpoint 0 is C1+ before any update: C1's weights on the 13 inputs they share
    from snake.control.registry import policy_path
    from snake.learning.policy_file import load_policy
    from snake.learning.ppoc import PPOC

    start = PPOC.load(run / "checkpoints" / "ckpt_000000000000.zip", device="cpu")
    assert start.num_timesteps == 0
    c1 = load_policy(policy_path("c1")).state_dict()
    widened = {k: v for k, v in start.policy.state_dict().items()
               if k in c1 and v.shape != c1[k].shape}
    assert widened  # the first layers, 13 -> 19 inputs
    for name, weight in widened.items():
        assert (weight[:, :13] == c1[name]).all() and not weight[:, 13:].any()


# ------------------------------------------------------------------ 9. file modes
@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_written_files_follow_the_umask(mask, run_checkpoint, tmp_path):
    from snake.fileio import atomic_write_text
    from snake.learning.train import _atomic_save

    old = os.umask(mask)
    try:
        atomic_write_text(tmp_path / "a.json", "{}")
        weights = save_policy(load_policy(run_checkpoint), tmp_path / "p")
        from snake.learning.ppoc import PPOC

        model = PPOC.load(run_checkpoint, device="cpu")
        _atomic_save(model, tmp_path / "ckpt.zip")
    finally:
        os.umask(old)
    want = 0o666 & ~mask
    for path in (tmp_path / "a.json", weights, tmp_path / "p.json", tmp_path / "ckpt.zip"):
        assert path.stat().st_mode & 0o777 == want, (path.name, oct(path.stat().st_mode))
