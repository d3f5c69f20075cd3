"""Training configs: the shipped YAML files, ``--config FILE``, ``--set key=value``, run records.

Each recipe of :mod:`snake.training.train_tasks` has one YAML file in :mod:`snake.configs`
(``c1.yml``, ``r2.yml``, ``c1plus.yml``), rl-baselines3-zoo style: a top-level entry named
after the recipe holding the run keys (``env_id``, ``algo``, ``policy``, ``n_envs``,
``n_timesteps``, ``checkpoint_every``, ``eval_every``, ``eval_goals``, ``max_level``,
``warm_start``, ``teacher_kf``, ``failure``, ``episode``, ``reward``, ``goal_timeout``,
``max_obstacle_level``) and the PPOC hyperparameters (keyword arguments of
:class:`snake.learning.ppoc.PPOC`, among them the hygiene switches ``normalize_reward``,
``reward_clip``, ``clip_grad_per_head``, ``normalize_termination_advantage``,
``value_warmup_steps``, ``value_warmup_learning_rate`` and ``numpy_rollouts``;
``policy_kwargs`` as a mapping with ``net_arch``, ``log_std_init``, ``ortho_init`` and
``action_distribution``). :func:`load_recipe`
reads the shipped file, then a user file (``--config``: the same layout, any subset of
keys), then ``--set`` assignments (``learning_rate=1e-4``,
``policy_kwargs.net_arch=[128,128]``; values are YAML), and checks every key and value.

A run records its effective recipe once, in ``<run>/recipe.json``, when it starts; a
resume leaves it alone and appends a line to ``<run>/history.jsonl`` (time, command line,
step count, and the keys whose values differ from the record). Resuming with other
controller settings, task, CPG form or C1 is refused: the checkpoints were trained with
the recorded ones (:func:`record_run`).
"""

from __future__ import annotations

import copy
import datetime as _dt
import json
import math
import os
import sys
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from snake.configfile import parse_assignment, read_entry
from snake.control.settings import ControllerSettings
from snake.envs.base import FAILURE_RULES
from snake.envs.curriculum import OBSTACLE_CURRICULUM
from snake.envs.reward import REWARD_KINDS
from snake.learning.policies import ACTION_DISTRIBUTIONS
from snake.learning.train import list_checkpoints

__all__ = [
    "CONFIG_FILES",
    "EPISODES",
    "IDENTITY_KEYS",
    "dump_config",
    "load_recipe",
    "record_run",
]

#: Shipped config file of each recipe (in :mod:`snake.configs`).
CONFIG_FILES = {"c1": "c1.yml", "r2": "r2.yml", "c1+": "c1plus.yml"}
#: Record keys a resume must not change (the checkpoints were trained with them).
IDENTITY_KEYS = ("task", "feedback", "c1_path", "settings")
#: Run keys of each recipe besides ``env_id, algo, policy, n_envs, n_timesteps,
#: checkpoint_every``.
_MAZE_KEYS = ("episode", "reward", "goal_timeout", "max_obstacle_level")
_TASK_KEYS = {"c1": ("max_level", "warm_start", "teacher_kf", "reward", "goal_timeout"),
              "r2": ("warm_start", "failure", *_MAZE_KEYS),
              "c1+": ("failure", "attract_weight", *_MAZE_KEYS)}
_RUN_KEYS = ("env_id", "algo", "policy", "n_envs", "n_timesteps", "checkpoint_every",
             "eval_every", "eval_goals")
#: Values of the maze recipes' ``episode``: one goal in a fresh obstacle field of the
#: obstacle curriculum, or the paper's episode (goals resampled in one maze).
EPISODES = ("goal", "paper")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _int(lo: int, hi: int | None = None):
    def check(v: Any) -> int:
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo
                and (hi is None or v <= hi)):
            raise ValueError(f"must be an integer >= {lo}" + (f" and <= {hi}" if hi else ""))
        return v
    return check


def _num(lo: float, hi: float | None = None, lo_open: bool = False, none: bool = False):
    def check(v: Any) -> float | None:
        if v is None and none:
            return None
        if not _is_number(v) or (v <= lo if lo_open else v < lo) or (hi is not None and v > hi):
            raise ValueError(f"must be a number {'>' if lo_open else '>='} {lo}"
                             + (f" and <= {hi}" if hi is not None else "")
                             + (" or null" if none else ""))
        return float(v)
    return check


def _bool(v: Any) -> bool:
    if not isinstance(v, bool):
        raise ValueError("must be true or false")
    return v


def _kf_option(v: Any) -> float:
    options = ControllerSettings().kf_options
    if not (_is_number(v) and float(v) in options):
        raise ValueError(f"must be one of C1's K_f options {list(options)}")
    return float(v)


def _choice(*values: str):
    def check(v: Any) -> str:
        if v not in values:
            raise ValueError(f"must be one of {list(values)}")
        return v
    return check


def _layers(v: Any) -> list[int]:
    if not (isinstance(v, list) and len(v) <= 16
            and all(isinstance(x, int) and not isinstance(x, bool) and 0 < x <= 4096
                    for x in v)):
        raise ValueError("must be a list of at most 16 layer sizes in 1..4096")
    return list(v)


def _net_arch(v: Any):
    if isinstance(v, dict):
        if not set(v) <= {"pi", "vf", "opt"}:
            raise ValueError("keys must be among pi, vf, opt")
        return {k: _layers(x) for k, x in v.items()}
    return _layers(v)


#: PPOC keyword arguments a config may set, with their checks.
_PPOC_KEYS = {
    "learning_rate": _num(0.0, 1.0, lo_open=True),
    "n_steps": _int(2, 1 << 20),
    "batch_size": _int(2, 1 << 24),
    "n_epochs": _int(1, 1000),
    "gamma": _num(0.0, 1.0, lo_open=True),
    "gae_lambda": _num(0.0, 1.0),
    "clip_range": _num(0.0, lo_open=True),
    "clip_range_vf": _num(0.0, lo_open=True, none=True),
    "normalize_advantage": _bool,
    "ent_coef": _num(0.0),
    "option_ent_coef": _num(0.0),
    "vf_coef": _num(0.0),
    "option_coef": _num(0.0),
    "termination_coef": _num(0.0),
    "option_critic_coef": _num(0.0),
    "deliberation_cost": _num(0.0),
    "normalize_termination_advantage": _bool,
    "normalize_reward": _bool,
    "reward_clip": _num(0.0, lo_open=True),
    "clip_grad_per_head": _bool,
    "value_warmup_steps": _int(0),
    "value_warmup_learning_rate": _num(0.0, 1.0, lo_open=True, none=True),
    "numpy_rollouts": _bool,
    "max_grad_norm": _num(0.0, lo_open=True),
    "target_kl": _num(0.0, lo_open=True, none=True),
    "mask_unused_actions": _bool,
    "stats_window_size": _int(1, 100_000),
    "device": _choice("cpu", "cuda", "auto"),
}
_POLICY_KWARGS = {"log_std_init": _num(-20.0, 2.0), "net_arch": _net_arch,
                  "ortho_init": _bool, "action_distribution": _choice(*ACTION_DISTRIBUTIONS)}


def _read_yaml(path: Path | str, text: str, task: str) -> dict[str, Any]:
    # a recipe file may hold the other recipes' entries too
    return read_entry(str(path), text, task, others=CONFIG_FILES)


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else v
    return out


def _check(task: str, entry: dict[str, Any], source: str) -> dict[str, Any]:
    allowed = set(_RUN_KEYS) | set(_TASK_KEYS[task]) | set(_PPOC_KEYS) | {"policy_kwargs"}
    unknown = set(entry) - allowed
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)} for recipe {task!r} "
                         f"(allowed: {sorted(allowed)})")
    checks = {"n_envs": _int(1, 256), "n_timesteps": _int(0), "checkpoint_every": _int(1),
              "eval_every": _int(0), "eval_goals": _int(1, 100_000),
              "max_level": _int(0, 1000), "goal_timeout": _num(0.0, lo_open=True),
              "max_obstacle_level": _int(0, len(OBSTACLE_CURRICULUM) - 1), **_PPOC_KEYS}
    out: dict[str, Any] = {}
    for key, value in entry.items():
        label, shown = key, value  # the (dotted) key and value an error names
        try:
            if key in checks:
                out[key] = checks[key](value)
            elif key == "policy_kwargs":
                if not isinstance(value, dict) or set(value) - set(_POLICY_KWARGS):
                    raise ValueError(f"must be a mapping with keys among "
                                     f"{sorted(_POLICY_KWARGS)}")
                out[key] = {}
                for name, v in value.items():
                    label, shown = f"{key}.{name}", v
                    out[key][name] = _POLICY_KWARGS[name](v)
            elif key == "warm_start":
                out[key] = _choice("steering", "reflex", "none")(value)
            elif key == "failure":
                out[key] = _choice(*FAILURE_RULES)(value)
            elif key == "teacher_kf":
                out[key] = _kf_option(value)
            elif key == "attract_weight":
                out[key] = _num(0.0)(value)
            elif key == "episode":
                out[key] = _choice(*EPISODES)(value)
            elif key == "reward":
                out[key] = _choice(*REWARD_KINDS)(value)
            else:
                out[key] = value
        except ValueError as err:
            raise ValueError(f"{source}: {label} {err}, got {shown!r}") from err
    if out.get("mask_unused_actions") and task != "r2":
        raise ValueError(f"{source}: mask_unused_actions is for r2 only (its event trigger "
                         f"discards actions; every action of {task} acts)")
    return out


def _shipped(task: str) -> tuple[str, str]:
    name = CONFIG_FILES[task]
    return f"snake/configs/{name}", (resources.files("snake.configs") / name).read_text()


def load_recipe(task: str, config: str | os.PathLike | None = None,
                sets: Sequence[str] = ()) -> dict[str, Any]:
    """The effective recipe of ``task``: shipped YAML, then ``config``, then ``sets``.

    Parameters
    ----------
    task : {"c1", "r2", "c1+"}
    config : str or os.PathLike, optional
        A YAML file in the shipped layout (``{task: {key: value}}``, any subset of keys).
    sets : sequence of str
        ``key=value`` assignments (dotted keys into ``policy_kwargs``).

    Returns
    -------
    dict
        ``env_id``, ``n_envs``, ``total_timesteps``, ``checkpoint_every``, ``eval_every``
        (0: no evaluation during training), ``eval_goals``, ``ppoc`` (PPOC keyword
        arguments) and, per recipe, ``max_level``, ``warm_start``, ``teacher_kf``,
        ``failure``, ``attract_weight``, ``episode``, ``reward``, ``goal_timeout`` and
        ``max_obstacle_level``.

    Raises
    ------
    ValueError
        On an unknown recipe, key or a bad value (naming the file or ``--set``).
    """
    if task not in CONFIG_FILES:
        raise ValueError(f"task must be one of {sorted(CONFIG_FILES)}, got {task!r}")
    name, text = _shipped(task)
    base = _check(task, _read_yaml(name, text, task), name)
    entry = copy.deepcopy(base)
    if config is not None:
        path = Path(config)
        try:
            text = path.read_text()
        except OSError as err:
            raise ValueError(f"cannot read --config {path}: {err}") from err
        entry = _merge(entry, _check(task, _read_yaml(path, text, task), str(path)))
    for assignment in sets:
        keys, value = parse_assignment(assignment)
        node: dict = {}
        over = node
        for k in keys[:-1]:
            over = over.setdefault(k, {})
        over[keys[-1]] = value
        entry = _merge(entry, _check(task, node, f"--set {assignment}"))
    for key, expected in (("env_id", base["env_id"]), ("algo", "ppoc"),
                          ("policy", "MlpPolicy")):
        if entry.get(key) != expected:
            raise ValueError(f"recipe {task!r}: {key} must be {expected!r}, got "
                             f"{entry.get(key)!r}")
    recipe = {"env_id": entry["env_id"], "n_envs": entry["n_envs"],
              "total_timesteps": entry["n_timesteps"],
              "checkpoint_every": entry["checkpoint_every"],
              "eval_every": entry.get("eval_every", 0),
              "eval_goals": entry.get("eval_goals", 50),
              "ppoc": {k: v for k, v in entry.items()
                       if k in _PPOC_KEYS or k == "policy_kwargs"}}
    for key in _TASK_KEYS[task]:
        if key in entry:
            recipe[key] = entry[key]
    return recipe


def dump_config(task: str, recipe: dict[str, Any]) -> str:
    """The YAML text of ``recipe`` in the shipped layout (``snake train --print-config``)."""
    entry = {"env_id": recipe["env_id"], "algo": "ppoc", "policy": "MlpPolicy",
             "n_envs": recipe["n_envs"], "n_timesteps": recipe["total_timesteps"],
             "checkpoint_every": recipe["checkpoint_every"],
             "eval_every": recipe["eval_every"], "eval_goals": recipe["eval_goals"]}
    entry.update({k: recipe[k] for k in _TASK_KEYS[task] if k in recipe})
    entry.update(recipe["ppoc"])
    return yaml.safe_dump({task: entry}, sort_keys=False)


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}."))
    return out if out or not prefix else {prefix[:-1]: {}}


def _changes(old: dict, new: dict) -> dict[str, list]:
    a = {k.rstrip("."): v for k, v in _flat(old).items()}
    b = {k.rstrip("."): v for k, v in _flat(new).items()}
    return {k: [a.get(k), b.get(k)] for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}


def _same_policy(key: str, old: Any, new: Any) -> bool:
    """A shipped C1 converted from its zip to safetensors is the same C1."""
    return (key == "c1_path" and isinstance(old, str) and isinstance(new, str)
            and old.startswith("snake/policies/") and old.endswith(".zip")
            and Path(old).with_suffix("") == Path(new).with_suffix(""))


def record_run(root: str | os.PathLike, record: dict[str, Any], restart: bool = False,
               argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Save the run's effective recipe once and append this start to its history.

    ``<root>/recipe.json`` is written when the run starts (no checkpoints yet, or
    ``restart``); otherwise it is kept and compared with ``record``.
    ``<root>/history.jsonl`` gets one JSON line per call: ``event`` ("start", "restart"
    or "resume"), ``utc``, ``argv``, ``num_timesteps`` (newest checkpoint) and ``changes``
    (``{dotted key: [recorded, now]}``).

    Parameters
    ----------
    root : str or os.PathLike
        The run directory.
    record : dict
        JSON-able effective recipe (task, settings, ppoc, ...).
    restart : bool
        The run starts afresh (``snake train --restart``).
    argv : sequence of str, optional
        Command line to record (default ``sys.argv``).

    Returns
    -------
    dict
        The history entry.

    Raises
    ------
    ValueError
        If a resume changes one of :data:`IDENTITY_KEYS`.
    """
    root = Path(root)
    path = root / "recipe.json"
    record = json.loads(json.dumps(record, default=str))
    ckpts = list_checkpoints(root / "checkpoints")
    steps = ckpts[-1][0] if ckpts else 0
    entry: dict[str, Any] = {
        "utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "argv": list(sys.argv if argv is None else argv), "num_timesteps": steps}
    saved = json.loads(path.read_text()) if path.is_file() else None
    if saved is None or restart or not ckpts:
        entry["event"] = "restart" if saved is not None else "start"
        entry["changes"] = _changes(saved, record) if saved is not None else {}
        path.write_text(json.dumps(record, indent=2) + "\n")
    else:
        changes = _changes(saved, record)
        fixed = sorted(k for k, (old, new) in changes.items()
                       if k.split(".")[0] in IDENTITY_KEYS and not _same_policy(k, old, new))
        if fixed:
            detail = "; ".join(f"{k}: {changes[k][0]!r} -> {changes[k][1]!r}" for k in fixed)
            raise ValueError(
                f"{root} was started with other {', '.join(fixed)} than this command "
                f"({detail}; recorded in {path.name}); its checkpoints belong to those. "
                "Resume with the recorded ones, use another --run-dir, or --restart.")
        entry["event"] = "resume"
        entry["changes"] = changes
    with (root / "history.jsonl").open("a") as f:
        f.write(json.dumps(entry) + "\n")
    return entry
