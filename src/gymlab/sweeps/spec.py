"""A sweep's specification: the cells (one experiment config each) of a grid or a seeded random search.

Every cell is resolved exactly as `gymlab train` resolves a config (preset < --config < --set, then the
cell's own values), so a cell's folder is what `train` with those values would write. All problems are
found here, before anything runs, and raised as ExperimentError / ValueError with a one-line message.

Numeric (float) agent fields travel as per-run data; every other field is structural and splits the
cells into compile groups (`group_cells`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
import typing
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.configs import algorithms
from gymlab.configs import experiment as config_mod
from gymlab.configs.experiment import ExperimentConfig, compile_group
from gymlab.errors import ExperimentError

MAX_CELLS = 64  # more cells than this need an explicit yes (--yes)
RANK_BY_DEFAULT = "iqm"  # the IQM over runs of each run's last-100 mean (docs/explanation/sweeps.md)
CONFIRM_SEED_OFFSET = 1_000_003  # confirm runs use seed + this: keys disjoint from the search's
SPEC_KEYS = ("algo", "env", "preset", "config", "set", "grid", "random", "space", "runs", "episodes", "seed",
             "confirm", "chunk_episodes", "halving", "rungs", "rank_by")
DEFAULT_RUNGS = 3
DISTRIBUTIONS = ("log", "uniform", "choice")


@dataclasses.dataclass
class SweepRequest:
    """What a user asked for (CLI options or a spec file), before resolution."""

    algo: str
    env: str
    preset: str | None = None
    config_file: str | None = None
    overrides: list[tuple[str, Any]] = dataclasses.field(default_factory=list)
    grid: dict[str, list[Any]] = dataclasses.field(default_factory=dict)
    random: int = 0
    space: dict[str, str] = dataclasses.field(default_factory=dict)
    confirm: int = 0
    yes: bool = False
    halving: int = 0  # successive halving's ETA (0: every cell trains to the full budget)
    rungs: int | None = None  # successive halving's rungs (None: DEFAULT_RUNGS)
    rank_by: str | None = None  # "iqm" (None: the default) or "mean"


def parse_grid(items: list[str]) -> dict[str, list[str]]:
    """`["lr=1e-4,5e-4", "hidden=64x64,128"]` as {key: [values]}; a tuple value joins its items with x.
    Keys joined by commas ("lr_policy,lr_value=5e-4,1e-3") are tied: they take the same value per cell."""
    grid: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = ",".join(k.strip() for k in key.split(","))
        if not sep or not key.strip(","):
            raise ValueError(f"--grid expects KEY=V1,V2,..., got {item!r}")
        if key in grid:
            raise ValueError(f"--grid names {key!r} twice")
        grid[key] = [v.strip() for v in values.split(",") if v.strip()]
    return grid


def parse_space(items: list[str]) -> dict[str, str]:
    """`["lr=log:1e-4:1e-2"]` as {key: distribution text}."""
    space: dict[str, str] = {}
    for item in items:
        key, sep, dist = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--space expects KEY=log:LO:HI, KEY=uniform:LO:HI or KEY=choice:A,B; got {item!r}")
        space[key.strip()] = dist.strip()
    return space


def load_spec_file(path: str | Path, request: SweepRequest) -> SweepRequest:
    """`request` with the values of a YAML sweep file filled in where the command line left them unset."""
    data = config_mod.load_yaml_config(path)
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise ExperimentError(f"sweep file {path}: unknown key {unknown[0]!r}; known: {', '.join(SPEC_KEYS)}")
    for key in ("algo", "env"):
        if key in data and data[key] != getattr(request, key):
            raise ExperimentError(f"sweep file {path} is for {key} {data[key]!r}, not {getattr(request, key)!r}")
    for key, kind in (("grid", dict), ("space", dict), ("set", dict)):
        if key in data and not isinstance(data[key], kind):
            raise ExperimentError(f"sweep file {path}: {key} must be a mapping")
    grid = {k: (v if isinstance(v, list) else [v]) for k, v in (data.get("grid") or {}).items()}
    sets = [(k, v) for k, v in (data.get("set") or {}).items()]
    sets += [(k, data[k]) for k in ("runs", "episodes", "seed", "chunk_episodes") if k in data]
    return dataclasses.replace(
        request,
        preset=request.preset or data.get("preset"),
        config_file=request.config_file or data.get("config"),
        overrides=sets + list(request.overrides),  # the command line wins
        grid={**grid, **request.grid},
        random=request.random or int(data.get("random") or 0),
        space={**{k: str(v) for k, v in (data.get("space") or {}).items()}, **request.space},
        confirm=request.confirm or int(data.get("confirm") or 0),
        halving=request.halving or _whole(path, "halving", data.get("halving") or 0),
        rungs=request.rungs if request.rungs is not None else (
            None if data.get("rungs") is None else _whole(path, "rungs", data["rungs"])),
        rank_by=request.rank_by or (None if data.get("rank_by") is None else str(data["rank_by"])),
    )


def _whole(path: str | Path, key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ExperimentError(f"sweep file {path}: {key} must be a whole number, got {value!r}")
    return value


def resolve_spec(req: SweepRequest) -> dict[str, Any]:
    """The resolved sweep spec (what DIR/sweep.yaml holds; docs/architecture.md), every cell checked."""
    base = config_mod.resolve_config(req.algo, req.env, preset=req.preset, config_file=req.config_file,
                                     overrides=req.overrides)
    hints = typing.get_type_hints(algorithms.get_algo(req.algo).Config)
    if req.grid and (req.random or req.space):
        raise ExperimentError("give either --grid or --random with --space, not both")
    ties: list[list[str]] = []
    if req.grid:
        mode, groups = "grid", _grid_groups(req.grid, hints)
        keys = [k for group in groups for k in group[0]]
        ties = [list(names) for names, _ in groups if len(names) > 1]
        combos = [{k: v for names, value in zip(groups, c) for k, v in zip(names[0], value)}
                  for c in itertools.product(*(values for _, values in groups))]
    elif req.random or req.space:
        mode = "random"
        if req.random < 1 or not req.space:
            raise ExperimentError("a random search needs --random N (N >= 1) and at least one --space KEY=...")
        space = {_agent_key(k, hints): _parse_distribution(k, d, hints) for k, d in req.space.items()}
        keys = list(space)
        combos = _sample(space, req.random, base.seed)
    else:
        raise ExperimentError("nothing to sweep: give --grid KEY=V1,V2,... or --random N with --space KEY=...")
    clash = sorted(set(keys) & {config_mod.canonical_key(k, list(hints)).removeprefix("agent.")
                                for k, _ in req.overrides})
    if clash:
        raise ExperimentError(f"{clash[0]!r} is both set and swept; give it in one place")
    if len(combos) > MAX_CELLS and not req.yes:
        raise ExperimentError(f"{len(combos)} cells is more than {MAX_CELLS}; pass --yes to run them all")
    if req.confirm < 0 or req.confirm > len(combos):
        raise ExperimentError(f"--confirm must be between 0 and the number of cells ({len(combos)}), got {req.confirm}")
    if req.rank_by not in (None, RANK_BY_DEFAULT, "mean"):
        raise ExperimentError(f"--rank-by takes iqm or mean, got {req.rank_by!r}")
    if req.halving and not _chunk_given(req):
        base = base.replace(chunk_episodes=halving_chunk(req.halving, req.rungs, base.episodes, base.chunk_episodes))
    halving = halving_plan(req.halving, req.rungs, base.episodes, base.chunk_episodes, len(combos))
    if halving and req.confirm > halving["survivors"][-1]:
        raise ExperimentError(f"--confirm must be at most the {halving['survivors'][-1]} cells that reach the "
                              f"last rung, got {req.confirm}")
    cells = [{"name": cell_name(values, ties), "values": config_mod.tuples_as_lists(values)} for values in combos]
    for cell in cells:  # every cell resolved (and so validated) now, before anything runs
        cell_config(base, cell["values"])
    return {"algo": req.algo, "env": req.env, "preset": base.preset, "runs": base.runs,
            "episodes": base.episodes, "seed": base.seed, "chunk_episodes": base.chunk_episodes,
            "mode": mode, "keys": keys, "cells": cells, "base": base.to_dict()["agent"], "confirm": req.confirm,
            **({"ties": ties} if ties else {}), **({"halving": halving} if halving else {}),
            **({"rank_by": "mean"} if req.rank_by == "mean" else {})}


def rank_by(spec: dict[str, Any]) -> str:
    """What ranks a resolved spec's cells: "mean" when asked for (`--rank-by mean`), else "iqm" (a spec
    holds the key only when it is not the default, so older sweep.yaml files read the same)."""
    return spec.get("rank_by", RANK_BY_DEFAULT)


def halving_plan(eta: int, rungs: int | None, episodes: int, chunk: int, cells: int) -> dict[str, Any] | None:
    """Successive halving's plan (sweep.yaml "halving"), None without `eta`: rung r trains the cells still
    in to `episodes // eta^(rungs-1-r)` episodes (rounded down to a multiple of `chunk` where that is at
    least one chunk, so that continuing a cell recomputes nothing), then keeps the best ceil(n / eta)."""
    if not eta:
        if rungs is not None:
            raise ExperimentError("--rungs needs --halving ETA")
        return None
    rungs = DEFAULT_RUNGS if rungs is None else rungs
    if eta < 2:
        raise ExperimentError(f"--halving takes an ETA of at least 2, got {eta}")
    if rungs < 2:
        raise ExperimentError(f"--rungs must be at least 2, got {rungs}")
    budgets = [episodes // eta ** (rungs - 1 - r) for r in range(rungs)]
    budgets = [n // chunk * chunk if n >= chunk else n for n in budgets[:-1]] + [episodes]
    if budgets[0] < 1 or any(a >= b for a, b in zip(budgets, budgets[1:])):
        raise ExperimentError(f"{episodes} episodes cannot make {rungs} rungs with --halving {eta} "
                              f"(rung budgets {budgets}); give more episodes or fewer rungs")
    if budgets[0] % chunk:
        raise ExperimentError(f"rung 1's {budgets[0]} episodes are not a multiple of chunk_episodes {chunk}, so "
                              "every survivor would recompute them; set chunk_episodes to a divisor of "
                              f"{budgets[0]} (--set chunk_episodes=N) or give more episodes")
    survivors = [cells]
    for _ in range(rungs - 1):
        survivors.append(math.ceil(survivors[-1] / eta))
    return {"eta": eta, "rungs": rungs, "episodes": budgets, "survivors": survivors}


def halving_chunk(eta: int, rungs: int | None, episodes: int, chunk: int) -> int:
    """The chunk a halving sweep trains with when none is given: `chunk` (the default), or rung 1's budget
    where that is smaller, so that every rung but the last is a whole number of chunks (halving_plan
    rounds the later ones down to one)."""
    rungs = DEFAULT_RUNGS if rungs is None else rungs
    first = episodes // eta ** (rungs - 1) if eta >= 2 and rungs >= 2 else 0
    return min(chunk, first) if first >= 1 else chunk


def _chunk_given(req: SweepRequest) -> bool:
    """Whether the sweep's chunk_episodes is the user's: set (--set or the sweep file) or in the config file."""
    if any(k == "chunk_episodes" for k, _ in req.overrides):
        return True
    return req.config_file is not None and "chunk_episodes" in config_mod.load_yaml_config(req.config_file)


def _grid_groups(grid: dict[str, list[Any]], hints: dict[str, Any]) -> list[tuple[list[str], list[tuple]]]:
    """The grid as (tied keys, [per-cell value of each key]) groups; a plain key is a group of one."""
    groups, seen = [], set()
    for joined, values in grid.items():
        names = [_agent_key(k.strip(), hints) for k in str(joined).split(",")] if all(
            k.strip() for k in str(joined).split(",")) else None
        if names is None:
            raise ExperimentError(f"--grid {joined}=: a tie names keys joined by single commas, "
                                  "e.g. lr_policy,lr_value")
        again = sorted(set(names) & seen) or sorted({k for k in names if names.count(k) > 1})
        if again:
            raise ExperimentError(f"--grid names {again[0]!r} twice")
        seen.update(names)
        if not values:
            raise ExperimentError(f"--grid {joined}= lists no values")
        if len({hints[k] for k in names}) > 1:
            raise ExperimentError(f"--grid {joined}: tied keys must have one type, got "
                                  f"{', '.join(f'{k} ({_type_name(hints[k])})' for k in names)}")
        per_key = [_distinct(k, [_coerce(k, v, hints) for v in values]) for k in names]
        groups.append((names, list(zip(*per_key))))
    return groups


def cell_config(base: ExperimentConfig, values: dict[str, Any], seed: int | None = None) -> ExperimentConfig:
    """The experiment config of one cell: `base` with the cell's agent values (and `seed`), checked."""
    agent = dict(base.to_dict()["agent"], **values)
    cfg = config_mod.resolve_config(base.algo, base.env, preset=base.preset,
                                    overrides=[(f"agent.{k}", v) for k, v in agent.items()])
    return cfg.replace(runs=base.runs, episodes=base.episodes, chunk_episodes=base.chunk_episodes,
                       seed=base.seed if seed is None else seed)


def spec_base(spec: dict[str, Any]) -> ExperimentConfig:
    """The experiment config of the spec's shared values (the cells add theirs)."""
    return ExperimentConfig.from_dict(
        {k: spec[k] for k in ("algo", "env", "preset", "runs", "episodes", "seed", "chunk_episodes")}
        | {"agent": spec["base"]})


def group_cells(configs: list[ExperimentConfig]) -> list[list[int]]:
    """Indices of the cells that share a compile group (one compiled program each), in order."""
    groups: dict[Any, list[int]] = {}
    for i, cfg in enumerate(configs):
        groups.setdefault(compile_group(cfg), []).append(i)
    return list(groups.values())


def cell_name(values: dict[str, Any], ties: list[list[str]] = ()) -> str:
    """A filesystem-safe name from the values, e.g. "lr=0.0005,gamma=0.99"; tied keys share their value:
    "lr_policy=lr_value=0.0005"."""
    tied = {names[0]: names for names in ties}
    followers = {k for names in ties for k in names[1:]}
    return ",".join("=".join(tied.get(k, [k])) + f"={_fmt(v)}" for k, v in values.items() if k not in followers)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return format(v, ".6g")
    if isinstance(v, (tuple, list)):
        return "x".join(_fmt(x) for x in v)
    return re.sub(r"[^A-Za-z0-9._-]", "_", str(v))


def _agent_key(key: str, hints: dict[str, Any]) -> str:
    """`key` as an agent field name; experiment keys (runs, episodes, ...) cannot be swept."""
    canonical = config_mod.canonical_key(key, list(hints))
    if not canonical.startswith("agent."):
        raise ExperimentError(f"{key!r} cannot be swept; sweep agent hyperparameters "
                              "(runs/episodes/seed are per sweep)")
    return canonical.removeprefix("agent.")


def _distinct(key: str, values: list[Any]) -> list[Any]:
    if len(set(map(repr, values))) != len(values):
        raise ExperimentError(f"--grid {key} lists a value twice")
    return values


def _parse_distribution(key: str, text: str, hints: dict[str, Any]) -> tuple:
    """("log"|"uniform", lo, hi) or ("choice", [values]) for `key`; structural keys take choice only."""
    kind, _, rest = text.partition(":")
    name = key.removeprefix("agent.")
    if kind not in DISTRIBUTIONS:
        raise ExperimentError(f"--space {key}: unknown distribution {kind!r}; "
                              "use log:LO:HI, uniform:LO:HI or choice:A,B")
    if kind == "choice":
        values = [v.strip() for v in rest.split(",") if v.strip()]
        if not values:
            raise ExperimentError(f"--space {key}=choice: lists no values")
        return ("choice", _distinct(key, [_coerce(name, v, hints) for v in values]))
    if hints[name] is not float:
        raise ExperimentError(f"{name} is structural ({_type_name(hints[name])}); "
                              f"it takes choice:A,B or a grid, not {kind}")
    parts = rest.split(":")
    if len(parts) != 2:
        raise ExperimentError(f"--space {key}={text}: expected {kind}:LO:HI")
    lo, hi = (config_mod.to_float(name, p) for p in parts)
    if not lo < hi or (kind == "log" and lo <= 0):
        raise ExperimentError(f"--space {key}={text}: needs LO < HI{' and LO > 0' if kind == 'log' else ''}")
    return (kind, lo, hi)


def _coerce(name: str, value: Any, hints: dict[str, Any]) -> Any:
    """A grid or choice value as the field's type; a tuple written on the command line joins its items
    with x ("64x64"), since commas separate the values."""
    if typing.get_origin(hints[name]) is tuple and isinstance(value, str):
        value = value.replace("x", ",")
    return config_mod.coerce(name, value, hints[name])


def _type_name(hint: Any) -> str:
    return getattr(hint, "__name__", str(hint))


def _sample(space: dict[str, tuple], n: int, seed: int) -> list[dict[str, Any]]:
    """n draws from `space` (seeded by the sweep's seed), floats to 6 significant digits, duplicates dropped."""
    rng = np.random.default_rng([seed, 0x5EE9])
    combos, seen = [], set()
    for _ in range(n):
        values = {}
        for key, dist in space.items():
            if dist[0] == "choice":
                values[key] = dist[1][int(rng.integers(len(dist[1])))]
            else:
                lo, hi = dist[1], dist[2]
                x = math.exp(rng.uniform(math.log(lo), math.log(hi))) if dist[0] == "log" else rng.uniform(lo, hi)
                values[key] = float(format(x, ".6g"))
        name = cell_name(values)
        if name not in seen:
            seen.add(name)
            combos.append(values)
    return combos
