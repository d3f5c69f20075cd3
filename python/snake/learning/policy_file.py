"""Policy files without unpickling: safetensors weights plus a JSON network description.

A shipped or exported policy is two files with one stem:

* ``<stem>.safetensors`` -- the tensors of the :class:`~snake.learning.policies.OptionCriticPolicy`
  (``state_dict``), float32, read by :func:`safetensors.torch.load_file` (no code runs);
* ``<stem>.json`` -- metadata; its ``"network"`` object (:func:`network_spec`) says how to
  build the policy the tensors belong to: observation and option-action bounds, hidden
  layer sizes, activation, the initial log std and the action distribution (absent in the
  files written before it existed: ``"gaussian"``, what they were trained with). Every field
  is checked (:func:`parse_network_spec`) and the tensors must match the built policy's names,
  shapes and dtypes exactly.

SB3 zips (:meth:`PPOC.load`) unpickle their contents, so a crafted zip runs code. They
remain the training checkpoints of a run directory (``<run>/checkpoints/*.zip`` and
``<run>/final_model.zip``, with ``<run>/recipe.json``, owned by the current user, not
writable by others: :func:`is_run_checkpoint`); any other zip is refused unless the caller trusts it
(``trust=True``, the ``--trust`` flag of the commands).
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from safetensors.torch import load_file, save_file

from snake.fileio import follow_umask
from snake.learning.policies import ACTION_DISTRIBUTIONS, OptionCriticPolicy
from snake.learning.ppoc import PPOC

__all__ = [
    "FINAL_MODEL",
    "NETWORK_FORMAT",
    "POLICY_SUFFIX",
    "UntrustedPolicyError",
    "is_run_checkpoint",
    "load_policy",
    "network_spec",
    "parse_network_spec",
    "save_policy",
]

#: ``network.format`` of the JSON metadata.
NETWORK_FORMAT = "snake-option-critic/1"
#: File name of a run's last model, next to its ``recipe.json`` (written by the training loop).
FINAL_MODEL = "final_model.zip"
#: Suffix of the weights file.
POLICY_SUFFIX = ".safetensors"
#: Activations a network spec may name.
_ACTIVATIONS = {"tanh": th.nn.Tanh, "relu": th.nn.ReLU}
#: Bounds on a spec's sizes (the shipped policies: 13 or 19 inputs, 64 x 64 layers).
_MAX_DIM = 4096
_MAX_LAYERS = 16


class UntrustedPolicyError(PermissionError):
    """A pickle-based policy file (SB3 zip) outside a run directory, without ``trust``."""


def _dumps(data: dict) -> str:
    return json.dumps(data, indent=2)


def network_spec(policy: OptionCriticPolicy) -> dict[str, Any]:
    """The ``"network"`` metadata object of ``policy`` (JSON-able)."""
    activation = next((k for k, v in _ACTIVATIONS.items() if policy.activation_fn is v), None)
    if activation is None:
        raise ValueError(f"activation {policy.activation_fn} has no name in {sorted(_ACTIVATIONS)}")
    obs, act = policy.observation_space, policy.action_space
    net_arch = policy.net_arch
    return {
        "format": NETWORK_FORMAT,
        "observation_low": [float(v) for v in obs.low],
        "observation_high": [float(v) for v in obs.high],
        "action_low": [float(v) for v in act.low],
        "action_high": [float(v) for v in act.high],
        "net_arch": ({k: list(map(int, v)) for k, v in net_arch.items()}
                     if isinstance(net_arch, dict) else list(map(int, net_arch))),
        "activation": activation,
        "log_std_init": float(policy.log_std_init),
        "action_distribution": policy.action_distribution,
    }


def _numbers(data: dict, key: str, finite: bool) -> list[float]:
    v = data.get(key)
    if not (isinstance(v, list) and 0 < len(v) <= _MAX_DIM
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)):
        raise ValueError(f"network.{key} must be a list of 1..{_MAX_DIM} numbers")
    if finite and not all(math.isfinite(x) for x in v):
        raise ValueError(f"network.{key} must be finite")
    return [float(x) for x in v]


def _layers(v: Any, key: str) -> list[int]:
    if not (isinstance(v, list) and len(v) <= _MAX_LAYERS
            and all(isinstance(x, int) and not isinstance(x, bool) and 0 < x <= _MAX_DIM
                    for x in v)):
        raise ValueError(f"network.{key} must be a list of at most {_MAX_LAYERS} layer sizes "
                         f"in 1..{_MAX_DIM}")
    return list(v)


def parse_network_spec(data: Any) -> dict[str, Any]:
    """Strictly check a ``"network"`` object; returns the constructor arguments.

    Returns
    -------
    dict
        ``observation_space``, ``action_space`` (Box), ``net_arch``, ``activation_fn``,
        ``log_std_init``, ``action_distribution`` (``"gaussian"`` when the spec predates it).

    Raises
    ------
    ValueError
        On an unknown format, unknown or missing keys, or bad values.
    """
    if not isinstance(data, dict):
        raise ValueError("network must be a JSON object")
    keys = {"format", "observation_low", "observation_high", "action_low", "action_high",
            "net_arch", "activation", "log_std_init"}
    if not keys <= set(data) <= keys | {"action_distribution"}:
        raise ValueError(f"network keys must be {sorted(keys)} and optionally "
                         f"'action_distribution', got {sorted(data)}")
    distribution = data.get("action_distribution", "gaussian")
    if distribution not in ACTION_DISTRIBUTIONS:
        raise ValueError(f"network.action_distribution must be one of {ACTION_DISTRIBUTIONS}")
    if data["format"] != NETWORK_FORMAT:
        raise ValueError(f"network.format must be {NETWORK_FORMAT!r}, got {data['format']!r}")
    obs_low = _numbers(data, "observation_low", finite=False)
    obs_high = _numbers(data, "observation_high", finite=False)
    act_low = _numbers(data, "action_low", finite=True)
    act_high = _numbers(data, "action_high", finite=True)
    if len(obs_low) != len(obs_high) or len(act_low) != len(act_high):
        raise ValueError("network: low and high bounds differ in length")
    if not all(lo <= hi for lo, hi in zip(obs_low, obs_high, strict=True)):
        raise ValueError("network: observation_low > observation_high")
    arch = data["net_arch"]
    if isinstance(arch, dict):
        if not set(arch) <= {"pi", "vf", "opt"}:
            raise ValueError("network.net_arch keys must be among pi, vf, opt")
        arch = {k: _layers(v, f"net_arch.{k}") for k, v in arch.items()}
    else:
        arch = _layers(arch, "net_arch")
    if data["activation"] not in _ACTIVATIONS:
        raise ValueError(f"network.activation must be one of {sorted(_ACTIVATIONS)}")
    log_std = data["log_std_init"]
    if isinstance(log_std, bool) or not isinstance(log_std, int | float) \
            or not math.isfinite(log_std):
        raise ValueError("network.log_std_init must be a finite number")
    obs_space = spaces.Box(np.array(obs_low, np.float32), np.array(obs_high, np.float32),
                           dtype=np.float32)
    # the option-action interface (its last bounds 0 .. n_options - 1) is checked by the policy
    act_space = spaces.Box(np.array(act_low, np.float32), np.array(act_high, np.float32),
                           dtype=np.float32)
    return {"observation_space": obs_space, "action_space": act_space, "net_arch": arch,
            "activation_fn": _ACTIVATIONS[data["activation"]], "log_std_init": float(log_std),
            "action_distribution": distribution}


def save_policy(policy: OptionCriticPolicy, stem: str | os.PathLike,
                metadata: dict[str, Any] | None = None) -> Path:
    """Write ``<stem>.safetensors`` and ``<stem>.json`` (``metadata`` plus ``"network"``).

    Parameters
    ----------
    policy : OptionCriticPolicy
        E.g. ``PPOC.policy``.
    stem : str or os.PathLike
        Path without suffix.
    metadata : dict, optional
        Other JSON fields (settings, provenance); a ``"network"`` key is replaced.

    Returns
    -------
    Path
        The weights file.
    """
    stem = Path(stem)
    weights = stem.with_name(stem.name + POLICY_SUFFIX)
    tensors = {k: v.detach().to("cpu", th.float32).contiguous()
               for k, v in policy.state_dict().items()}
    save_file(tensors, str(weights), metadata={"format": NETWORK_FORMAT})
    follow_umask(weights)  # safetensors creates its file 0600
    meta = {**(metadata or {}), "network": network_spec(policy)}
    stem.with_name(stem.name + ".json").write_text(_dumps(meta) + "\n")
    return weights


def _load_weights(path: Path) -> OptionCriticPolicy:
    meta_path = path.with_suffix(".json")
    try:
        meta = json.loads(meta_path.read_text())
    except FileNotFoundError as err:
        raise ValueError(f"{path.name} needs its metadata {meta_path.name} next to it") from err
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"cannot read {meta_path}: {err}") from err
    if not isinstance(meta, dict) or "network" not in meta:
        raise ValueError(f"{meta_path}: no 'network' object (convert the policy with "
                         "tools/convert_policies.py)")
    try:
        kwargs = parse_network_spec(meta["network"])
    except ValueError as err:
        raise ValueError(f"{meta_path}: {err}") from err
    policy = OptionCriticPolicy(lr_schedule=lambda _: 0.0, **kwargs)
    try:
        tensors = load_file(str(path), device="cpu")
    except Exception as err:  # safetensors raises its own SafetensorError on bad headers
        raise ValueError(f"{path}: not a readable safetensors file: {err}") from err
    expected = policy.state_dict()
    if set(tensors) != set(expected):
        raise ValueError(f"{path}: tensors {sorted(set(tensors) ^ set(expected))} do not "
                         "match the network of its metadata")
    for name, value in tensors.items():
        if value.shape != expected[name].shape or value.dtype != th.float32:
            raise ValueError(f"{path}: tensor {name} is {value.dtype} {tuple(value.shape)}, "
                             f"expected float32 {tuple(expected[name].shape)}")
        if not th.isfinite(value).all():
            raise ValueError(f"{path}: tensor {name} has non-finite values")
    policy.load_state_dict(tensors, strict=True)
    policy.set_training_mode(False)
    return policy


def is_run_checkpoint(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a checkpoint of one of the user's own training runs.

    True for ``<run>/checkpoints/<file>.zip`` and ``<run>/final_model.zip`` with
    ``<run>/recipe.json`` present, the zip owned by the current user and writable by nobody
    else.
    """
    p = Path(path).resolve()
    if p.suffix != ".zip":
        return False
    if p.parent.name == "checkpoints":
        run = p.parent.parent
    elif p.name == FINAL_MODEL:
        run = p.parent
    else:
        return False
    if not (run / "recipe.json").is_file():
        return False
    st = p.stat()
    return st.st_uid == os.getuid() and not st.st_mode & stat.S_IWOTH


def load_policy(path: str | os.PathLike, trust: bool = False) -> OptionCriticPolicy:
    """The option-critic policy of a policy file, in eval mode on the CPU.

    Parameters
    ----------
    path : str or os.PathLike
        ``<stem>.safetensors`` (with ``<stem>.json``), or an SB3 PPOC zip.
    trust : bool
        Load a zip that is not a run checkpoint (:func:`is_run_checkpoint`). Loading a zip
        unpickles it: only for files you made or trust.

    Raises
    ------
    UntrustedPolicyError
        For a zip outside a run directory without ``trust``.
    ValueError
        For a malformed safetensors file or metadata, or an unknown suffix.
    """
    p = Path(path)
    if p.suffix == POLICY_SUFFIX:
        return _load_weights(p)
    if p.suffix != ".zip":
        raise ValueError(f"{p}: a policy file is <name>{POLICY_SUFFIX} (with <name>.json) or, "
                         "for checkpoints, an SB3 .zip")
    if not p.is_file():
        raise FileNotFoundError(f"no policy file {p}")
    if not (trust or is_run_checkpoint(p)):
        raise UntrustedPolicyError(
            f"refusing to load {p}: an SB3 zip is a pickle and can run code when loaded. "
            "Zips load without --trust only as checkpoints of your own run directory "
            "(<run>/checkpoints/*.zip or <run>/final_model.zip, with <run>/recipe.json). "
            "Pass --trust if you made this file or trust its source, or convert it to "
            "safetensors "
            "(tools/convert_policies.py).")
    policy = PPOC.load(str(p), device="cpu").policy
    policy.set_training_mode(False)
    return policy
