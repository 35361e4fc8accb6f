"""Pure JAX environments (`make`) and their Gymnasium classes, sharing one source of the dynamics.

Importing this package registers `gymlab/CartPole-v0`, `gymlab/CartPole-v1` and `gymlab/Acrobot-v1`
with Gymnasium. See docs/architecture.md (envs) for the contract.
"""

from gymlab.envs.core import Environment
from gymlab.envs.registry import make, register_gymnasium
from gymlab.envs.rendering import render_frame
from gymlab.envs.specs import get_spec

register_gymnasium()

__all__ = ["Environment", "get_spec", "make", "register_gymnasium", "render_frame"]
