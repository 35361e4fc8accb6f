"""REINFORCE with a learned state-value baseline (Sutton & Barto 2nd ed. §13.4, episodic).

`config.Config` (no JAX), `loop` (the trainer, read top to bottom), `losses`. Importing this package does
not import JAX.
"""
