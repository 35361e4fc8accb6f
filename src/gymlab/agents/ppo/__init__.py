"""PPO (Schulman et al. 2017) for discrete actions, as CleanRL's ppo.py defines it: `ppo.Config`, `ppo.loop`."""

from gymlab.agents.ppo.config import Config

__all__ = ["Config"]
