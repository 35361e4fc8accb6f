"""Pure JAX environments (`make`) and their Gymnasium classes, sharing one source of the dynamics.

`import gymlab` registers `gymlab/CartPole-v0`, `gymlab/CartPole-v1` and `gymlab/Acrobot-v1` with
Gymnasium. The names below load on first use, so the Gymnasium classes (NumPy) import without JAX.
See docs/architecture.md (envs) for the contract.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "Environment": "gymlab.envs.core",
    "make": "gymlab.envs.registry",
    "register_gymnasium": "gymlab.envs.registry",
    "render_frame": "gymlab.envs.rendering",
    "get_spec": "gymlab.envs.specs",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'gymlab.envs' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__all__ = ["Environment", "get_spec", "make", "register_gymnasium", "render_frame"]
