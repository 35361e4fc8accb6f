"""`gymlab` run as a subprocess with a handicap, for the resume tests (see test_resume.py).

GYMLAB_TEST_MODE=gated: every chunk waits 0.3 s first, and after two chunks, until the file
GYMLAB_TEST_GATE exists (the tests hold a process mid-run for as long as they need); with --backend ray,
the driver's chunks wait for it too.
GYMLAB_TEST_MODE=die-in-save: the process SIGKILLs itself while writing its second checkpoint, after
the temporary file is written and before it replaces the old checkpoint.
GYMLAB_TEST_MODE=die-at: GYMLAB_TEST_DIE_AT="module:function:N"; the process SIGKILLs itself on the Nth
call of that function, before it runs (e.g. "gymlab.experiments.runner:finish_folder:7").
"""

from __future__ import annotations

import os
import signal
import sys
import time

from gymlab import _jax_setup

# A background job of a shell without job control starts with SIGINT ignored, and Python then installs
# no KeyboardInterrupt handler: the tests send SIGINT as a terminal's Ctrl-C, whatever started pytest.
signal.signal(signal.SIGINT, signal.default_int_handler)
_jax_setup.configure()

from gymlab import cli  # noqa: E402
from gymlab.configs import algorithms  # noqa: E402
from gymlab.store import files as _io

MODE = os.environ.get("GYMLAB_TEST_MODE", "")


def wait_for_the_gate(chunks: list) -> None:
    """After two chunks, wait until the gate file exists."""
    while len(chunks) > 2 and not os.path.exists(os.environ["GYMLAB_TEST_GATE"]):
        time.sleep(0.05)


if MODE == "gated":
    from gymlab.backends import ray_backend  # imports no Ray itself

    real_batched, real_advance = algorithms.batched, ray_backend._RaySession.advance
    chunks, ray_chunks = [], []

    def gated_batched(trainer):
        batch = real_batched(trainer)
        run = batch.run_episodes

        def gated_run(carries, n):
            time.sleep(0.3)
            chunks.append(n)
            wait_for_the_gate(chunks)
            return run(carries, n)

        batch.run_episodes = gated_run
        return batch

    def gated_advance(self, carries, n):
        ray_chunks.append(n)
        wait_for_the_gate(ray_chunks)
        return real_advance(self, carries, n)

    algorithms.batched = gated_batched
    ray_backend._RaySession.advance = gated_advance

elif MODE == "die-in-save":
    real_replace = os.replace
    saves = []

    def replace_then_die(src, dst):
        if str(dst).endswith("state.safetensors"):
            saves.append(dst)
            if len(saves) == 2:
                os.kill(os.getpid(), signal.SIGKILL)
        real_replace(src, dst)

    _io.os.replace = replace_then_die

elif MODE == "die-at":
    import importlib

    module_name, function, nth = os.environ["GYMLAB_TEST_DIE_AT"].split(":")
    module = importlib.import_module(module_name)
    real = getattr(module, function)
    calls = []

    def die_on_nth(*args, **kwargs):
        calls.append(1)
        if len(calls) == int(nth):
            os.kill(os.getpid(), signal.SIGKILL)
        return real(*args, **kwargs)

    setattr(module, function, die_on_nth)

if __name__ == "__main__":
    cli.main(sys.argv[1:])
