"""Experiment configs: the shipped YAML files, ``--config FILE``, ``--set key=value``.

Each experiment of :data:`snake.experiments.EXPERIMENTS` has one YAML file in
``snake/configs/experiments/`` (``maze.yml``, ``escape.yml``, ...), rl-baselines3-zoo style:
a top-level entry named after the experiment holding its settings (the keyword arguments
of its ``run_*`` function, e.g. ``goals``, ``methods``, ``max_steps``) and a ``quick``
mapping with the values ``--quick`` replaces. ``null`` means the task's own value (the
120 s limit of escape and waypoints, Table I's c).

The effective settings are, later entries winning: the shipped entry, then the entry of a
``--config FILE`` (the same layout, any subset of keys), then, under ``--quick``, the
shipped and the user file's ``quick`` mappings, then ``--set key=value`` (the value is
YAML: ``--set methods=[c1,af-local]``), then the command's own flags (``--goals 50``).
Every value is checked by the same argparse type and choices as its flag. The run writes
them to ``<out>/config.yml`` next to its results (a re-run into the same directory
replaces both); ``--print-config`` prints them and exits.

The ``run_*`` functions take the same keys as keyword arguments; an argument left at
``None`` takes the shipped value, so the YAML file is the one place a default is written.
"""

from __future__ import annotations

import argparse
import copy
import functools
import logging
import os
import sys
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from snake.configfile import parse_assignment, read_entry
from snake.reproducibility import host_facts

log = logging.getLogger(__name__)

__all__ = ["CONFIG_DIR", "add_config_arguments", "config_command", "dump_config",
           "load_config", "settle", "shipped_config", "write_config"]

#: Key of the host facts in a results folder's ``config.yml``.
HOST_KEY = "host"
#: Where the shipped experiment configs live inside the package.
CONFIG_DIR = "snake/configs/experiments"
#: Options of an experiment's parser that are not settings (never read from or written to a
#: config).
_NOT_SETTINGS = {"help", "quick", "out", "config", "set", "print_config", "resume"}


def _file_name(name: str) -> str:
    return name.replace("-", "_") + ".yml"


def _read(path: str, text: str, name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(settings, quick settings)`` of the ``name`` entry of a config file's text."""
    # a results folder's config.yml also holds the run's host facts (not settings)
    entry = read_entry(path, text, name, others=(HOST_KEY,))
    quick = entry.pop("quick", {}) or {}
    if not isinstance(quick, dict):
        raise ValueError(f"{path}: {name}.quick must be a mapping")
    return entry, quick


def shipped_config(name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The shipped ``(settings, quick settings)`` of experiment ``name`` (a fresh copy).

    Raises
    ------
    ValueError
        If no config file is shipped for ``name``.
    """
    return copy.deepcopy(_shipped(name))


@functools.cache
def _shipped(name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    file = _file_name(name)
    try:
        text = (resources.files("snake.configs") / "experiments" / file).read_text()
    except FileNotFoundError:
        raise ValueError(f"no shipped config for experiment {name!r} ({CONFIG_DIR}/{file})") \
            from None
    return _read(f"{CONFIG_DIR}/{file}", text, name)


def settle(name: str, quick: bool, given: dict[str, Any],
           out: str | os.PathLike | None = None) -> dict[str, Any]:
    """The shipped settings (with ``quick`` ones under ``quick``) overlaid by ``given``.

    For the Python API: a value of ``None`` in ``given`` keeps the shipped one. With
    ``out``, the result is also written to ``<out>/config.yml`` (:func:`write_config`).

    Raises
    ------
    TypeError
        On a key that is not a setting of ``name``.
    """
    base, fast = shipped_config(name)
    unknown = set(given) - set(base)
    if unknown:
        raise TypeError(f"experiment {name!r} has no settings {sorted(unknown)}")
    settings = {**base, **(fast if quick else {})}
    settings.update({k: v for k, v in given.items() if v is not None})
    if out is not None:
        write_config(out, name, settings, quick)
    return settings


def _check(action: argparse.Action, value: Any, nullable: bool) -> Any:
    """``value`` (from YAML) checked by the flag's own type and choices."""
    if value is None:
        if nullable:
            return None
        raise ValueError("must not be null")
    if isinstance(action, argparse._StoreTrueAction):
        if not isinstance(value, bool):
            raise ValueError("must be true or false")
        return value
    many = action.nargs in ("+", "*") or isinstance(action, argparse._AppendAction)
    if many and not isinstance(value, list):
        raise ValueError("must be a list")
    if not many and isinstance(value, list | dict):
        raise ValueError("must be a single value")

    def one(item: Any) -> Any:
        if isinstance(item, list | dict) or isinstance(item, bool):
            raise ValueError(f"got {item!r}")
        if action.type is not None:
            try:
                item = action.type(str(item))
            except argparse.ArgumentTypeError as err:
                raise ValueError(str(err)) from None
        else:
            item = str(item)
        if action.choices is not None and item not in action.choices:
            raise ValueError(f"must be one of {list(action.choices)}, got {item!r}")
        return item

    return [one(v) for v in value] if many else one(value)


def _settings_actions(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {a.dest: a for a in parser._actions if a.dest not in _NOT_SETTINGS}


def _checked(parser, name: str, entry: dict[str, Any], source: str) -> dict[str, Any]:
    actions = _settings_actions(parser)
    base, _ = shipped_config(name)
    unknown = set(entry) - set(actions)
    if unknown:
        raise ValueError(f"{source}: unknown keys {sorted(unknown)} for experiment {name!r} "
                         f"(allowed: {sorted(actions)})")
    out = {}
    for key, value in entry.items():
        try:
            out[key] = _check(actions[key], value, base.get(key) is None)
        except ValueError as err:
            raise ValueError(f"{source}: {key} {err}") from None
    return out


def load_config(parser: argparse.ArgumentParser, name: str, args: argparse.Namespace
                ) -> dict[str, Any]:
    """The effective settings of a ``snake experiment NAME`` command line (module doc).

    Raises
    ------
    ValueError
        On an unreadable file, an unknown key or a bad value (naming where it came from).
    """
    base, fast = shipped_config(name)
    layers = [base]
    user, user_fast = {}, {}
    if args.config is not None:
        path = Path(args.config)
        try:
            text = path.read_text()
        except OSError as err:
            raise ValueError(f"cannot read --config {path}: {err}") from err
        user, user_fast = _read(str(path), text, name)
        user = _checked(parser, name, user, str(path))
        user_fast = _checked(parser, name, user_fast, f"{path} (quick)")
    layers.append(user)
    if args.quick:
        layers += [fast, user_fast]
    for assignment in args.set or ():
        keys, value = parse_assignment(assignment)
        if len(keys) != 1:
            raise ValueError(f"--set {assignment}: experiment settings are not nested")
        layers.append(_checked(parser, name, {keys[0]: value}, f"--set {assignment}"))
    layers.append({k: getattr(args, k) for k in _settings_actions(parser) if hasattr(args, k)})
    out: dict[str, Any] = {}
    for layer in layers:
        out.update(layer)
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def dump_config(name: str, settings: dict[str, Any]) -> str:
    """YAML text of ``settings`` in the shipped layout (without a ``quick`` mapping)."""
    return yaml.safe_dump({name: {k: _plain(v) for k, v in settings.items()}},
                          sort_keys=False, default_flow_style=None)


def write_config(out: str | os.PathLike, name: str, settings: dict[str, Any],
                 quick: bool) -> Path:
    """Write the effective settings to ``<out>/config.yml`` (with the command line).

    The file also holds the host's facts under ``host``
    (:func:`snake.reproducibility.host_facts`): what decides the results' last bits.
    """
    path = Path(out) / "config.yml"
    path.parent.mkdir(parents=True, exist_ok=True)
    head = (f"# snake experiment {name}: effective settings of this run"
            f"{' (--quick)' if quick else ''}\n# argv: {' '.join(sys.argv)}\n")
    host = yaml.safe_dump({HOST_KEY: host_facts()}, sort_keys=False)
    path.write_text(head + dump_config(name, settings) + host)
    return path


def add_config_arguments(parser: argparse.ArgumentParser, name: str) -> None:
    """``--config``, ``--set``, ``--print-config``; the settings' flags lose their defaults.

    Call after every flag of ``name`` is added. Each settings flag's help ends with its
    shipped default; the flag's own default becomes "not given", so that a config file's
    value is not overwritten by it.
    """
    base, fast = shipped_config(name)
    actions = _settings_actions(parser)
    if set(actions) != set(base):
        raise AssertionError(f"{name}: flags {sorted(actions)} != config keys {sorted(base)}")
    for dest, action in actions.items():
        action.default = argparse.SUPPRESS
        shown = "the task's" if base[dest] is None else _plain(base[dest])
        if isinstance(shown, list):
            shown = " ".join(map(str, shown)) or "none"
        quick = f"; --quick: {_plain(fast[dest])}" if dest in fast else ""
        action.help = f"{action.help or dest} (default: {shown}{quick})"
    parser.add_argument("--config", metavar="FILE",
                        help=f"YAML settings in the layout of {CONFIG_DIR}/{_file_name(name)}")
    parser.add_argument("--set", action="append", metavar="KEY=VALUE",
                        help="override one setting (value in YAML), repeatable")
    parser.add_argument("--print-config", action="store_true",
                        help="print the effective settings as YAML and exit")


def config_command(parser: argparse.ArgumentParser, name: str,
                   run: Callable[[argparse.Namespace, dict[str, Any]], int]
                   ) -> Callable[[argparse.Namespace], int]:
    """The ``func`` of ``snake experiment NAME``: settings from the config, then ``run``."""
    def command(args: argparse.Namespace) -> int:
        try:
            settings = load_config(parser, name, args)
        except ValueError as err:
            parser.error(str(err))
        if args.print_config:
            sys.stdout.write(dump_config(name, settings))
            return 0
        return run(args, settings)
    return command
