"""The experiment config: one dict resolved from a preset, a YAML file and `--set key=value` overrides.

Resolved form (what `config.yaml` holds and what the runner takes)::

    {algo, env, preset, runs, episodes, seed, chunk_episodes, agent: {every Config field}}

Precedence: preset < config file < overrides. `--set` values are YAML (`hidden=[128,128]`, `double_q=true`),
then every value is coerced to its field's type and checked (floats must be finite; the seed fits in
63 bits); all problems are a ValueError or an ExperimentError with a one-line message.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from pathlib import Path
from typing import Any

import yaml

from gymlab.configs import algorithms as backend
from gymlab.errors import ExperimentError

EXPERIMENT_DEFAULTS: dict[str, int] = {"runs": 20, "episodes": 1000, "seed": 0, "chunk_episodes": 50}
EXPERIMENT_MINIMA: dict[str, int] = {"runs": 1, "episodes": 1, "seed": 0, "chunk_episodes": 1}
SEED_MAX = 2**63 - 1  # PRNG seeds are 64-bit integers
IDENTITY_KEYS = ("algo", "env", "preset")


def resolve_config(
    algo: str,
    env: str,
    *,
    preset: str | None = None,
    config_file: str | Path | None = None,
    overrides: list[tuple[str, str]] | tuple = (),
) -> dict[str, Any]:
    """The resolved experiment config of `algo` on `env` (see the module docstring)."""
    from gymlab.envs.specs import get_spec

    module = backend.get_algo(algo)
    get_spec(env)
    file_values = load_yaml_config(config_file) if config_file is not None else {}
    file_values = _check_identity(file_values, algo, env, config_file)
    preset = preset if preset is not None else file_values.pop("preset", None)
    file_values.pop("preset", None)
    preset_name, preset_values = backend.get_preset(algo, env, preset)

    hints = typing.get_type_hints(module.Config)
    fields = [f.name for f in dataclasses.fields(module.Config)]
    values: dict[str, Any] = dict(EXPERIMENT_DEFAULTS)
    agent: dict[str, Any] = {}
    layers = [("preset", preset_values), ("config file", file_values), ("--set", dict(overrides))]
    for _, layer in layers:
        for raw_key, value in _flatten_layer(layer):
            key = _canonical_key(raw_key, fields)
            if key in EXPERIMENT_DEFAULTS:
                values[key] = _coerce(key, value, int)
            else:
                name = key.removeprefix("agent.")
                agent[name] = _coerce(key, value, hints[name])
    for key, minimum in EXPERIMENT_MINIMA.items():
        if values[key] < minimum:
            raise ValueError(f"{key} must be >= {minimum}, got {values[key]}")
    if values["seed"] > SEED_MAX:
        raise ValueError(f"seed must be <= 2**63 - 1 = {SEED_MAX}, got {values['seed']}")
    cfg = module.Config(**agent)
    resolved = {"algo": algo, "env": env, "preset": preset_name, **values, "agent": _plain(dataclasses.asdict(cfg))}
    return resolved


def agent_config(exp_config: dict[str, Any]) -> Any:
    """The algorithm's Config dataclass of a resolved experiment config."""
    module = backend.get_algo(exp_config["algo"])
    hints = typing.get_type_hints(module.Config)
    values = {k: _coerce(f"agent.{k}", v, hints[k]) for k, v in exp_config["agent"].items()}
    return module.Config(**values)


def parse_set(items: list[str]) -> list[tuple[str, str]]:
    """`["lr=1e-3", "runs=4"]` as (key, value) pairs; ValueError for an item without '='."""
    pairs = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set expects key=value, got {item!r}")
        pairs.append((key.strip(), value.strip()))
    return pairs


def load_yaml_config(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML config file; ExperimentError if it is missing, malformed or not a mapping."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ExperimentError(f"config file not found: {path}") from None
    except OSError as e:
        raise ExperimentError(f"cannot read config file {path}: {e.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ExperimentError(f"malformed YAML in {path}{where}: {problem}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ExperimentError(f"config file {path} must hold a mapping of keys to values")
    return data


def config_differences(saved: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Dotted keys whose values differ between two resolved configs (agent fields as agent.<name>)."""
    flat_a, flat_b = dict(_flatten_layer(saved)), dict(_flatten_layer(new))
    return sorted(k for k in flat_a.keys() | flat_b.keys() if _plain(flat_a.get(k)) != _plain(flat_b.get(k)))


def _check_identity(values: dict[str, Any], algo: str, env: str, path: Any) -> dict[str, Any]:
    """Drop algo/env from a config file's values; they must agree with the command line."""
    values = dict(values)
    for key, expected in (("algo", algo), ("env", env)):
        if key in values:
            found = values.pop(key)
            if found != expected:
                raise ExperimentError(f"config file {path} is for {key} {found!r}, not {expected!r}")
    return values


def _flatten_layer(layer: dict[str, Any]) -> list[tuple[str, Any]]:
    """(key, value) pairs with an `agent:` mapping spelled as agent.<name> keys."""
    pairs = []
    for key, value in layer.items():
        if key == "agent" and isinstance(value, dict):
            pairs += [(f"agent.{k}", v) for k, v in value.items()]
        else:
            pairs.append((str(key), value))
    return pairs


def _canonical_key(key: str, fields: list[str]) -> str:
    """`key` as an experiment key or agent.<field>; ExperimentError with the nearest match otherwise."""
    if key in EXPERIMENT_DEFAULTS:
        return key
    name = key.removeprefix("agent.")
    if name in fields:
        return f"agent.{name}"
    known = list(EXPERIMENT_DEFAULTS) + fields
    if key in IDENTITY_KEYS:
        raise ExperimentError(f"{key!r} cannot be overridden here; give it on the command line")
    near = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    hint = f"; did you mean {near[0]!r}?" if near else f"; known keys: {', '.join(known)}"
    raise ExperimentError(f"unknown config key {key!r}{hint}")


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """`value` (from YAML or a command-line string) as type `hint`; ValueError naming `key` otherwise."""
    if isinstance(value, str) and hint is not str:
        value = _yaml_value(key, value)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null", "~")):
            if type(None) in args:
                return None
        return _coerce(key, value, next(a for a in args if a is not type(None)))
    if origin is typing.Literal:
        if value not in args:
            raise ValueError(f"{key} must be one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if origin is tuple:
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            items = [items]  # a single number for a one-element tuple
        elem = args[0] if args else str
        return tuple(_coerce(key, v.strip() if isinstance(v, str) else v, elem) for v in items)
    if hint is bool:
        return _to_bool(key, value)
    if hint is int:
        return _to_int(key, value)
    if hint is float:
        return _to_float(key, value)
    if hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{key} expects a string, got {value!r}")
        return value
    return value


def _yaml_value(key: str, text: str) -> Any:
    """A command-line value read as YAML (`[128, 128]` a list, `true` a bool), else the text itself.

    Texts YAML leaves as strings stay as typed, so "1e-3" (a string in YAML 1.1) is still parsed by
    `_to_float`, and "128,128" by the tuple split."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise ValueError(f"{key} expects a YAML value, got {text!r}") from None
    return text.strip() if isinstance(value, str) else value


def _to_bool(key: str, value: Any) -> bool:
    """A YAML or command-line boolean."""
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("true", "yes", "on", "1"):
        return True
    if text in ("false", "no", "off", "0"):
        return False
    raise ValueError(f"{key} expects true or false, got {value!r}")


def _to_float(key: str, value: Any) -> float:
    """A finite number; strings such as "1e-4" are parsed; inf and nan are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"{key} expects a number, got {value!r}")
    try:
        number = float(value)
    except (ValueError, OverflowError):
        raise ValueError(f"{key} expects a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{key} must be a finite number, got {value!r}")
    return number


def _to_int(key: str, value: Any) -> int:
    """A whole number; "1e5" and 100000.0 are accepted, 2.5 is not; long digit strings stay exact."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lstrip("+-").isdigit():
        return int(value)
    try:
        number = _to_float(key, value)
    except ValueError:
        raise ValueError(f"{key} expects a whole number, got {value!r}") from None
    if not number.is_integer():
        raise ValueError(f"{key} expects a whole number, got {value!r}")
    return int(number)


def _plain(obj: Any) -> Any:
    """Tuples as lists, recursively (what YAML round-trips to)."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj
