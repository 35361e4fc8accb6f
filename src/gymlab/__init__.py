"""gymlab: multi-seed REINFORCE and DQN baselines on CartPole-v0 and Acrobot-v1, compiled with JAX.

    import gymlab
    res = gymlab.train("reinforce", "CartPole-v0", runs=4, episodes=300)   # a Results
    res.plot(); res.curves(); res.summary; res.evaluate()
    res = gymlab.load("runs/reinforce-CartPole-v0-...")

`train`, `load`, `reproduce`, `Results` (gymlab.workflows.api) and `GymlabError` are imported on first
use, so `import gymlab` stays light and does not import JAX.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "train": "gymlab.workflows.api",
    "load": "gymlab.workflows.api",
    "reproduce": "gymlab.workflows.api",
    "Results": "gymlab.workflows.api",
    "GymlabError": "gymlab.errors",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    """The lazy attributes of `_LAZY`, imported (and cached here) on first access."""
    if name not in _LAZY:
        raise AttributeError(f"module 'gymlab' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
