"""The typed experiment config: `ExperimentConfig`, resolved once at the edge and passed as it is.

Every entry point (the CLI, the Python API, a sweep's cells, a results folder's config.yaml) builds one
with `resolve_config` (preset < config file < `--set key=value` overrides) or `ExperimentConfig.from_dict`;
the runner, the backends and the trainer take it typed. Its `agent` is the algorithm's own Config
dataclass, whose fields are static (structure: they fix the compiled program) or traced (data: floats
in the carry, batched over runs and sweep cells; `agents.core.fields`). `compile_group` is the static
part, computed here and nowhere else.

config.yaml holds `to_dict()`::

    {algo, env, preset, runs, episodes, seed, chunk_episodes, agent: {every Config field}}

(a sweep's compile group adds `cells` and `hp`). `--set` values are YAML (`hidden=[128,128]`,
`double_q=true`), then every value is coerced to its field's type and checked on the value the program
will see: floats finite in float32 and 0 or normal there, whole numbers within int32 (the seed within 63
bits); every problem is a ValueError or an ExperimentError with a one-line message.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from gymlab.agents.core.fields import static_fields, traced_fields
from gymlab.configs import algorithms
from gymlab.errors import ExperimentError, did_you_mean
from gymlab.store.files import load_yaml_config

EXPERIMENT_DEFAULTS: dict[str, int] = {"runs": 20, "episodes": 1000, "seed": 0, "chunk_episodes": 50}
EXPERIMENT_MINIMA: dict[str, int] = {"runs": 1, "episodes": 1, "seed": 0, "chunk_episodes": 1}
EXPERIMENT_HELP: dict[str, str] = {  # the config reference page's words for each (docs/_scripts/gen_reference.py)
    "runs": "independent runs; run i starts from the key (seed, i)",
    "episodes": "episodes per run (a preset may set its own budget)",
    "seed": "experiment seed, 0 to 2**63 - 1",
    "chunk_episodes": "episodes per compiled chunk: a checkpoint after each (resume loses at most one)",
}
SEED_MAX = 2**63 - 1  # PRNG seeds are 64-bit integers
INT32_MAX = 2**31 - 1  # counts, sizes and steps are int32 in the compiled program
FLOAT32_MAX = 3.4028234663852886e38  # the largest finite float32: traced values are float32 in the carry
FLOAT32_TINY = 1.1754943508222875e-38  # the smallest normal float32: below it a value is a denormal, or 0
IDENTITY_KEYS = ("algo", "env", "preset")


@dataclasses.dataclass(frozen=True)
class CompileGroup:
    """What fixes an experiment's compiled program: the algorithm, the env and the agent's static fields
    (runs, episodes, seed and traced values do not). Hashable: a cache key and a sweep's grouping."""

    algo: str
    env: str
    static: tuple[tuple[str, Any], ...]


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: `runs` independent runs of `algo` on `env` for `episodes` episodes each.

    Run i starts from `run_key(seed, i)`; episodes train in chunks of `chunk_episodes` (a checkpoint after
    each). `agent` is the algorithm's Config. `cells`/`hp` are set only for a sweep's compile group (the
    runner's experiment of several cells): the cells' folder names, and each traced field's value per cell.
    """

    algo: str
    env: str
    preset: str
    agent: Any
    runs: int = EXPERIMENT_DEFAULTS["runs"]
    episodes: int = EXPERIMENT_DEFAULTS["episodes"]
    seed: int = EXPERIMENT_DEFAULTS["seed"]
    chunk_episodes: int = EXPERIMENT_DEFAULTS["chunk_episodes"]
    cells: tuple[str, ...] = ()
    hp: Mapping[str, tuple[float, ...]] | None = None

    def __post_init__(self):
        for key, minimum in EXPERIMENT_MINIMA.items():
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{key} expects a whole number, got {value!r}")
            if value < minimum:
                raise ValueError(f"{key} must be >= {minimum}, got {value}")
            if key != "seed" and value > INT32_MAX:
                raise ValueError(f"{key} must be <= 2**31 - 1 = {INT32_MAX}, got {value}")
        if self.seed > SEED_MAX:
            raise ValueError(f"seed must be <= 2**63 - 1 = {SEED_MAX}, got {self.seed}")
        _check_program_values(self.agent)

    def to_dict(self) -> dict[str, Any]:
        """The mapping config.yaml holds (tuples as lists; `cells`/`hp` only for a sweep's compile group)."""
        out = {"algo": self.algo, "env": self.env, "preset": self.preset, "runs": self.runs,
               "episodes": self.episodes, "seed": self.seed, "chunk_episodes": self.chunk_episodes,
               "agent": tuples_as_lists(dataclasses.asdict(self.agent))}
        if self.cells:
            out["cells"] = list(self.cells)
        if self.hp is not None:
            out["hp"] = {k: list(v) for k, v in self.hp.items()}
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ExperimentConfig:
        """The config of a config.yaml mapping (what `to_dict` wrote), coerced and checked."""
        algo = algorithms.get_algo(data["algo"])
        hints = typing.get_type_hints(algo.Config)
        agent = algo.Config(**{k: coerce(f"agent.{k}", v, hints[k]) for k, v in (data.get("agent") or {}).items()})
        hp = data.get("hp")
        return cls(algo=data["algo"], env=data["env"], preset=data.get("preset", "default"), agent=agent,
                   **{k: coerce(k, data[k], int) for k in EXPERIMENT_DEFAULTS if k in data},
                   cells=tuple(data.get("cells") or ()),
                   hp=None if hp is None else {k: tuple(float(x) for x in v) for k, v in hp.items()})

    def replace(self, **changes: Any) -> ExperimentConfig:
        """A copy with `changes` (checked again)."""
        return dataclasses.replace(self, **changes)

    def with_agent(self, **values: Any) -> ExperimentConfig:
        """A copy whose agent Config has `values` (checked by the Config)."""
        return dataclasses.replace(self, agent=dataclasses.replace(self.agent, **values))

    @property
    def traced_fields(self) -> tuple[str, ...]:
        """The agent's traced fields (data in the carry); the rest of the agent is static."""
        return traced_fields(type(self.agent))


def compile_group(cfg: ExperimentConfig) -> CompileGroup:
    """The static part of `cfg`: what its compiled program depends on (the one definition)."""
    static = tuple((name, _hashable(getattr(cfg.agent, name))) for name in static_fields(type(cfg.agent)))
    return CompileGroup(cfg.algo, cfg.env, static)


def structure(agent: Any) -> Any:
    """`agent` with every traced field at its Config default: the trainer of its compile group, whose
    programs are the same for any traced values (they arrive in the carry)."""
    defaults = type(agent)()
    return dataclasses.replace(agent, **{k: getattr(defaults, k) for k in traced_fields(type(agent))})


def _hashable(value: Any) -> Any:
    return tuple(_hashable(v) for v in value) if isinstance(value, (list, tuple)) else value


def _check_program_values(agent: Any) -> None:
    """Refuse values the compiled program cannot hold: floats that overflow float32 (traced values are
    float32 in the carry, static ones become float32 constants), non-zero floats it would hold as a denormal
    or 0, and whole numbers beyond int32."""
    for f in dataclasses.fields(agent):
        value = getattr(agent, f.name)
        for v in value if isinstance(value, tuple) else (value,):
            if isinstance(v, float) and (not math.isfinite(v) or abs(v) > FLOAT32_MAX):
                raise ValueError(f"{f.name}={v!r} does not fit in float32 (the compiled program computes in float32)")
            if isinstance(v, float) and 0 < abs(v) < FLOAT32_TINY:
                raise ValueError(f"{f.name}={v!r} is too small for float32 (below {FLOAT32_TINY:.3g} the compiled "
                                 "program would compute with a denormal or 0)")
            if isinstance(v, int) and not isinstance(v, bool) and abs(v) > INT32_MAX:
                raise ValueError(f"{f.name}={v!r} does not fit in int32 (the compiled program counts in int32)")


def resolve_config(
    algo: str,
    env: str,
    *,
    preset: str | None = None,
    config_file: str | Path | None = None,
    overrides: list[tuple[str, Any]] | tuple = (),
) -> ExperimentConfig:
    """The experiment config of `algo` on `env`: preset < config file < overrides (module docstring)."""
    from gymlab.envs.specs import get_spec

    module = algorithms.get_algo(algo)
    get_spec(env)
    algorithms.check_env(algo, env)
    file_values = load_yaml_config(config_file) if config_file is not None else {}
    file_values = _check_identity(file_values, algo, env, config_file)
    preset = preset if preset is not None else file_values.pop("preset", None)
    file_values.pop("preset", None)
    preset_name, preset_values = algorithms.get_preset(algo, env, preset)

    hints = typing.get_type_hints(module.Config)
    fields = [f.name for f in dataclasses.fields(module.Config)]
    values: dict[str, Any] = dict(EXPERIMENT_DEFAULTS)
    agent: dict[str, Any] = {}
    layers = [("preset", preset_values), ("config file", file_values), ("--set", dict(overrides))]
    for _, layer in layers:
        for raw_key, value in _flatten_layer(layer):
            key = canonical_key(raw_key, fields)
            if key in EXPERIMENT_DEFAULTS:
                values[key] = coerce(key, value, int)
            else:
                name = key.removeprefix("agent.")
                agent[name] = coerce(key, value, hints[name])
    return ExperimentConfig(algo=algo, env=env, preset=preset_name, agent=module.Config(**agent), **values)


def parse_set(items: list[str]) -> list[tuple[str, str]]:
    """`["lr=1e-3", "runs=4"]` as (key, value) pairs; ValueError for an item without '='."""
    pairs = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set expects key=value, got {item!r}")
        pairs.append((key.strip(), value.strip()))
    return pairs


def config_differences(saved: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Dotted keys whose values differ between two resolved configs (agent fields as agent.<name>)."""
    flat_a, flat_b = dict(_flatten_layer(saved)), dict(_flatten_layer(new))
    return sorted(k for k in flat_a.keys() | flat_b.keys()
                  if tuples_as_lists(flat_a.get(k)) != tuples_as_lists(flat_b.get(k)))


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


def canonical_key(key: str, fields: list[str]) -> str:
    """`key` as an experiment key or agent.<field>; ExperimentError with the nearest match otherwise."""
    if key in EXPERIMENT_DEFAULTS:
        return key
    name = key.removeprefix("agent.")
    if name in fields:
        return f"agent.{name}"
    known = list(EXPERIMENT_DEFAULTS) + fields
    if key in IDENTITY_KEYS:
        raise ExperimentError(f"{key!r} cannot be overridden here; give it on the command line")
    raise ExperimentError(f"unknown config key {key!r}{did_you_mean(name, known, 'known keys: ' + ', '.join(known))}")


def coerce(key: str, value: Any, hint: Any) -> Any:
    """`value` (from YAML or a command-line string) as type `hint`; ValueError naming `key` otherwise."""
    if isinstance(value, str) and hint is not str:
        value = _yaml_value(key, value)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null", "~")):
            if type(None) in args:
                return None
        return coerce(key, value, next(a for a in args if a is not type(None)))
    if origin is typing.Literal:
        if value not in args:
            raise ValueError(f"{key} must be one of {', '.join(map(repr, args))}, got {value!r}")
        return value
    if origin is tuple:
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            items = [items]  # a single number for a one-element tuple
        elem = args[0] if args else str
        return tuple(coerce(key, v.strip() if isinstance(v, str) else v, elem) for v in items)
    if hint is bool:
        return to_bool(key, value)
    if hint is int:
        return to_int(key, value)
    if hint is float:
        return to_float(key, value)
    if hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{key} expects a string, got {value!r}")
        return value
    return value


def _yaml_value(key: str, text: str) -> Any:
    """A command-line value read as YAML (`[128, 128]` a list, `true` a bool), else the text itself.

    Texts YAML leaves as strings stay as typed, so "1e-3" (a string in YAML 1.1) is still parsed by
    `to_float`, and "128,128" by the tuple split."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise ValueError(f"{key} expects a YAML value, got {text!r}") from None
    return text.strip() if isinstance(value, str) else value


def to_bool(key: str, value: Any) -> bool:
    """A YAML or command-line boolean."""
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("true", "yes", "on", "1"):
        return True
    if text in ("false", "no", "off", "0"):
        return False
    raise ValueError(f"{key} expects true or false, got {value!r}")


def to_float(key: str, value: Any) -> float:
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


def to_int(key: str, value: Any) -> int:
    """A whole number; "1e5" and 100000.0 are accepted, 2.5 is not; long digit strings stay exact."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lstrip("+-").isdigit():
        return int(value)
    try:
        number = to_float(key, value)
    except ValueError:
        raise ValueError(f"{key} expects a whole number, got {value!r}") from None
    if not number.is_integer():
        raise ValueError(f"{key} expects a whole number, got {value!r}")
    return int(number)


def tuples_as_lists(obj: Any) -> Any:
    """Tuples as lists, recursively (what YAML round-trips to)."""
    if isinstance(obj, dict):
        return {k: tuples_as_lists(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [tuples_as_lists(v) for v in obj]
    return obj
