"""Greedy evaluation and rendering of a results folder's final parameters."""
