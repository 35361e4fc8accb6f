"""Sweeps: the specification of a grid or random search, its compile groups, and the sweep run."""
