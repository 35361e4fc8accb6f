"""Test-wide setup: the same host-device layout the CLI uses, before anything imports JAX."""

from gymlab import _jax_setup

_jax_setup.configure()
