"""PPOC's hygiene keywords and the action distribution are recipe keys (snake.training.configs).

A recipe YAML (``--config``) setting each one reaches the PPOC model the recipe builds; a bad
value is refused with one error naming the file and the key.
"""

from __future__ import annotations

import json
import re

import pytest
import yaml

from snake.learning.ppoc import PPOC
from snake.training.configs import CONFIG_FILES, load_recipe
from snake.training.train_tasks import run_recipe

#: Each key at a value other than PPOC's default, so reaching the model is visible.
NON_DEFAULT = {"normalize_termination_advantage": False, "normalize_reward": False,
               "reward_clip": 5.0, "clip_grad_per_head": False, "value_warmup_steps": 512,
               "value_warmup_learning_rate": 1.0e-3, "numpy_rollouts": False}


def test_the_non_default_values_differ_from_ppocs_defaults():
    import inspect

    defaults = inspect.signature(PPOC.__init__).parameters
    for key, value in NON_DEFAULT.items():
        assert defaults[key].default != value, key


def test_a_recipe_yaml_sets_each_ppoc_key_and_the_action_distribution(tmp_path):
    config = tmp_path / "r2.yml"
    config.write_text(yaml.safe_dump({"r2": {
        **NON_DEFAULT, "policy_kwargs": {"action_distribution": "gaussian"}}}))
    recipe = load_recipe("r2", config)
    for key, value in NON_DEFAULT.items():
        assert recipe["ppoc"][key] == value, key
    # the shipped file's other policy keywords are kept beside the new one
    assert recipe["ppoc"]["policy_kwargs"] == {"log_std_init": -1.5, "net_arch": [64, 64],
                                               "action_distribution": "gaussian"}
    run = tmp_path / "run"
    m = run_recipe("r2", run, total_timesteps=512, n_envs=2, vec_env="dummy",
                   progress=False, warm_start="none", recipe=recipe)
    for key, value in NON_DEFAULT.items():
        assert getattr(m, key) == value, key
    assert m.policy.action_distribution == "gaussian"
    recorded = json.loads((run / "recipe.json").read_text())["ppoc"]
    assert {k: recorded[k] for k in NON_DEFAULT} == NON_DEFAULT
    assert recorded["policy_kwargs"]["action_distribution"] == "gaussian"


@pytest.mark.parametrize(("key", "bad", "message"), [
    ("normalize_termination_advantage", 1, "must be true or false"),
    ("normalize_reward", "yes", "must be true or false"),
    ("reward_clip", 0.0, r"must be a number > 0\.0"),
    ("clip_grad_per_head", None, "must be true or false"),
    ("value_warmup_steps", -1, "must be an integer >= 0"),
    ("value_warmup_steps", 1.5, "must be an integer >= 0"),
    ("value_warmup_learning_rate", 0.0, r"must be a number > 0\.0 and <= 1\.0 or null"),
    ("numpy_rollouts", "true", "must be true or false"),
    ("policy_kwargs.action_distribution", "tanh", r"must be one of \['clipped', 'gaussian'\]"),
])
def test_a_bad_value_is_one_error_naming_the_file_and_key(tmp_path, key, bad, message):
    config = tmp_path / "bad.yml"
    head, _, sub = key.partition(".")
    config.write_text(yaml.safe_dump({"c1": {head: {sub: bad} if sub else bad}}))
    where = re.escape(str(config))
    with pytest.raises(ValueError, match=f"^{where}: {key} {message}, got ") as err:
        load_recipe("c1", config)
    assert str(err.value).count(str(config)) == 1  # one error, not a wrapped chain
    with pytest.raises(ValueError, match=f"^--set {key}="):
        load_recipe("c1", sets=[f"{key}={json.dumps(bad)}"])


@pytest.mark.parametrize("task", sorted(CONFIG_FILES))
def test_the_shipped_recipes_state_ppocs_hygiene_defaults(task):
    import inspect

    defaults = inspect.signature(PPOC.__init__).parameters
    ppoc = load_recipe(task)["ppoc"]
    for key in NON_DEFAULT:
        assert ppoc[key] == defaults[key].default, (task, key)
