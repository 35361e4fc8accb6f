"""Names of results for figures and reports: the algorithm as the study writes it, and labels from what
differs between the configs of several results folders."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

ALGO_NAMES = {"reinforce": "REINFORCE", "dqn": "DQN", "ppo": "PPO"}


def display_name(algo: str) -> str:
    """"REINFORCE" / "DQN" as the study writes them (and "PPO"); other names unchanged."""
    return ALGO_NAMES.get(algo, algo)


def _flatten(config: dict, prefix: str = "") -> dict[str, Any]:
    """Nested config as {"agent.lr": 0.001, ...}."""
    flat: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def varying_values(configs: Sequence[dict], ignore: Sequence[str] = ()) -> list[dict[str, Any]]:
    """For each config, its values of the (flattened) keys, except `ignore`, that are not the same in all."""
    flats = [{k: v for k, v in _flatten(c).items() if k not in ignore} for c in configs]
    keys = sorted(set().union(*flats)) if flats else []
    varying = [k for k in keys if len({repr(f.get(k)) for f in flats}) > 1]
    return [{k: f.get(k) for k in varying} for f in flats]


def difference_labels(results: Sequence[Any], ignore: Sequence[str] = ()) -> list[str]:
    """Labels such as "agent.lr=0.001" from what differs between the configs of `results` (anything with
    `config` and `path`, as `store.results.Results`); the folder name otherwise."""
    folders = [r.path.name if r.path is not None else "" for r in results]
    diffs = varying_values([r.config for r in results], ignore)
    labels = [", ".join(f"{k}={v}" for k, v in d.items()) or folder for d, folder in zip(diffs, folders)]
    if len(set(labels)) < len(labels):  # identical configs: only the folder tells them apart
        labels = [f"{lab} ({folder})" if lab != folder else lab for lab, folder in zip(labels, folders)]
    return labels
