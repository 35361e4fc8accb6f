"""DQN with experience replay (Mnih et al. 2015, as in the PyTorch DQN tutorial the study follows).

`config.Config` (no JAX), `loop` (the trainer, read top to bottom), `replay`, `losses`, `exploration`.
Importing this package does not import JAX.
"""
