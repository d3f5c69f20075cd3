"""New R2 training uses the training settings' action mapping (independent), not its C1's.

Whatever R2 fields a C1's record carries, the R2 recipe's env, its reflex-clone teacher and
the run's recorded settings all use the training defaults (the independent mapping), as the
shipped R2 policies do.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import snake
from snake.control.adapters import MAZE_OBS_SCALE
from snake.control.registry import policy_path
from snake.control.settings import ControllerSettings, policy_settings
from snake.training import train_tasks
from snake.training.configs import load_recipe
from snake.training.train_tasks import make_r2_env, run_recipe, task_settings
from snake.training.warm_start import ReflexTeacher

C1 = str(policy_path("c1"))


def test_r2_settings_take_the_regulator_fields_from_the_training_defaults(tmp_path):
    # a C1 whose record carries other R2 fields (the paper's mapping, the global trigger):
    # R2 and C1+ runs on it still take R2's fields from the training defaults
    meta = json.loads(Path(C1).with_suffix(".json").read_text())
    meta["settings"].update(regulator_action="paper", regulator_scale=6.0, trigger="global")
    other = tmp_path / "c1.json"
    other.write_text(json.dumps(meta))
    (tmp_path / "c1.safetensors").write_bytes(Path(C1).read_bytes())
    c1_path = str(tmp_path / "c1.safetensors")
    c1 = policy_settings(c1_path)
    assert (c1.regulator_action, c1.regulator_scale, c1.trigger) == ("paper", 6.0, "global")
    defaults = ControllerSettings()
    for task in ("r2", "c1+"):
        s = task_settings(task, c1_path)
        assert (s.regulator_action, s.regulator_scale, s.trigger) == ("independent", 2.0,
                                                                      "link")
        # everything C1 acts with stays the C1's
        assert s == dataclasses.replace(c1, trigger=defaults.trigger,
                                        regulator_action=defaults.regulator_action,
                                        regulator_scale=defaults.regulator_scale)
    # the shipped R2 policies were trained with the independent mapping
    shipped = policy_settings(policy_path("r2_af"))
    assert (shipped.regulator_action, shipped.regulator_scale) == ("independent", 2.0)


def test_teacher_actions_decode_to_the_reflex_where_the_trigger_fires():
    """In the recipe's R2 env (8 actions), the p the env applies is the reflex's exactly."""
    env = make_r2_env(C1, "af")
    settings = task_settings("r2", C1)
    teacher = ReflexTeacher(settings.regulator_scale,
                            regulator_action=settings.regulator_action)
    base = env.unwrapped
    fired = 0
    try:
        assert base.config.regulator_action == "independent"
        assert base.config.regulator_scale == 2.0
        assert env.action_space.shape == (9,)  # 8 actions and the (single) option
        assert snake.regulator_action_size("independent") == 8
        obs, _ = env.reset(seed=3)
        for _ in range(900):
            a, option, _ = teacher(obs * MAZE_OBS_SCALE)
            assert a.shape == (8,) and option == 0
            n = (obs * MAZE_OBS_SCALE)[14:19].astype(float)
            obs, _, terminated, truncated, _ = env.step(np.append(a, 0).astype(np.float32))
            gate = base.action_used[:4]
            r_e, r_f = snake.local_reflex(n)
            p_e, p_f = base.feedback_p
            # triggered links get the reflex's p; the float32 action rounds p/2 (< 6e-8)
            np.testing.assert_allclose(p_e[gate], np.asarray(r_e)[gate], atol=1e-6, rtol=0)
            np.testing.assert_allclose(p_f[gate], np.asarray(r_f)[gate], atol=1e-6, rtol=0)
            np.testing.assert_array_equal(p_e[~gate], 0.0)
            fired += int(gate.sum())
            if terminated or truncated:
                obs, _ = env.reset()
    finally:
        env.close()
    assert fired > 20  # the maze's cans were touched: the check ran on triggered links


def test_paper_teacher_keeps_the_reflex_share():
    teacher = ReflexTeacher(6.0, regulator_action="paper")
    rng = np.random.default_rng(4)
    n = rng.uniform(-1, 1, (200, 5)) * (rng.uniform(size=(200, 5)) < 0.4)
    obs = np.zeros((200, 19))
    obs[:, 14:19] = n
    for row, o in zip(n, obs, strict=True):
        a, _, _ = teacher(o)
        assert a.shape == (4,)
        r_e, r_f = snake.local_reflex(row)
        p_e, _ = snake.decode_regulator_action(6.0 * a, "paper")
        total = np.asarray(r_e) + np.asarray(r_f)
        touched = total > 0
        share = np.clip(np.asarray(r_e)[touched] / total[touched], 0.02, 0.98)
        np.testing.assert_allclose(p_e[touched], share, atol=1e-9)
        np.testing.assert_array_equal(a[~touched], 0.0)
    with pytest.raises(ValueError, match="regulator_action"):
        ReflexTeacher(regulator_action="sigmoid")


def test_r2_recipe_clones_and_records_the_independent_mapping(tmp_path, monkeypatch):
    monkeypatch.setattr(train_tasks, "R2_CLONE_STEPS", 600)  # the recipe: 24 000
    run = tmp_path / "r2"
    m = run_recipe("r2", run, total_timesteps=512, n_envs=2, vec_env="dummy",
                   progress=False, recipe=load_recipe("r2"))
    assert m.action_space.shape == (9,) and m.n_options == 1
    recipe = json.loads((run / "recipe.json").read_text())
    assert recipe["settings"]["regulator_action"] == "independent"
    assert recipe["settings"]["regulator_scale"] == 2.0
    for ckpt in sorted((run / "checkpoints").glob("ckpt_*.zip")):
        s = policy_settings(ckpt)
        assert (s.regulator_action, s.regulator_scale) == ("independent", 2.0)
    warm = json.loads((run / "warm_start.json").read_text())
    assert warm["teacher"]["regulator_action"] == "independent"
    assert warm["teacher"]["regulator_scale"] == 2.0
