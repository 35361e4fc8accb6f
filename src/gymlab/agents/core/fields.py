"""Config fields, static (structure) or traced (data), and their validation, without JAX (so configs and
presets load fast)."""

from __future__ import annotations

import dataclasses
from typing import Any


def hp(default: Any, help: str) -> Any:
    """A static config field (structure: it fixes the compiled program) with a default and the one-line
    `help` the CLI shows."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("config defaults must be immutable (use a tuple)")
    return dataclasses.field(default=default, metadata={"help": help, "traced": False})


def traced(default: float, help: str, added_in: str | None = None) -> Any:
    """A traced config field (data): a float that travels in the carry (`carry["hp"]`, float32), so runs
    and sweep cells that differ only in traced fields share one compiled program. `added_in`: the gymlab
    version that added it; a carry saved before has no value for it and was trained with `default`."""
    if not isinstance(default, float):
        raise TypeError("traced fields are floats")
    return dataclasses.field(default=default, metadata={"help": help, "traced": True, "added_in": added_in})


def traced_fields(config_cls: type) -> tuple[str, ...]:
    """The names of `config_cls`'s traced fields, in field order (none for a Config without marks)."""
    return tuple(f.name for f in dataclasses.fields(config_cls) if f.metadata.get("traced"))


def added_traced_fields(config_cls: type) -> tuple[str, ...]:
    """The traced fields added after the first folders were written (`traced(..., added_in=...)`)."""
    return tuple(f.name for f in dataclasses.fields(config_cls) if f.metadata.get("added_in"))


def static_fields(config_cls: type) -> tuple[str, ...]:
    """The names of `config_cls`'s static fields: everything that is not traced."""
    return tuple(f.name for f in dataclasses.fields(config_cls) if not f.metadata.get("traced"))


def require(ok: bool, message: str) -> None:
    """Raise ValueError(message) unless `ok`; the message names the offending field."""
    if not ok:
        raise ValueError(message)


def check_positive(name: str, value: float) -> None:
    """`name` must be > 0."""
    require(value > 0, f"{name} must be > 0, got {value!r}")


def check_unit(name: str, value: float) -> None:
    """`name` must lie in [0, 1]."""
    require(0.0 <= value <= 1.0, f"{name} must be in [0, 1], got {value!r}")


def check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """`name` must be one of `choices`."""
    require(value in choices, f"{name} must be one of {', '.join(choices)}; got {value!r}")


def check_hidden(name: str, value: tuple[int, ...]) -> None:
    """`name` must be a non-empty tuple of positive layer widths."""
    ok = isinstance(value, tuple) and len(value) > 0 and all(isinstance(h, int) and h > 0 for h in value)
    require(ok, f"{name} must be a non-empty tuple of positive ints, got {value!r}")
