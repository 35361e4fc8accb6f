"""The `gymlab` command spreads runs over every core: JAX must see one host device per core."""

import os
import subprocess
import sys


def test_the_cli_module_sets_up_one_device_per_core_before_jax_is_imported():
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    code = "import gymlab.cli, jax; print(jax.device_count())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert int(out.stdout.strip()) == (os.cpu_count() or 1)
