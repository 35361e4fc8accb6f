"""gymlab: multi-seed REINFORCE and DQN baselines on CartPole-v0 and Acrobot-v1, compiled with JAX."""

__version__ = "0.1.0"
