"""Process-wide JAX settings for CPU training; call `set_host_devices()` or `configure()` before the first `import jax`.

Runs are sharded over host devices (one per core): measured faster than XLA's intra-op threading for
the small networks of the study (see PERF-NOTES / bench/train.py). Compiled programs are cached on disk
so a second run of the same experiment does not compile again.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

DEFAULT_CACHE_DIR = Path(os.environ.get("GYMLAB_CACHE_DIR", Path.home() / ".cache" / "gymlab" / "jax"))
_COUNT_FLAG = "--xla_force_host_platform_device_count"
# Thread pools that would otherwise size themselves to the whole machine, not to a worker's share.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def set_host_devices(host_devices: int | None = None) -> None:
    """Expose `host_devices` CPU devices (default: all cores) to JAX when it is imported later; no import.

    An explicit `host_devices` replaces a device count inherited in XLA_FLAGS (a Ray worker inherits
    its driver's); without one an inherited count is kept.
    """
    if "jax" not in sys.modules:
        count = host_devices or os.cpu_count() or 1
        flags = os.environ.get("XLA_FLAGS", "")
        if host_devices is not None:
            flags = re.sub(rf"{_COUNT_FLAG}=\S*", "", flags)
        if _COUNT_FLAG not in flags:
            os.environ["XLA_FLAGS"] = " ".join(f"{flags} {_COUNT_FLAG}={count}".split())


def configure(host_devices: int | None = None, cache_dir: str | os.PathLike | None = None) -> None:
    """`set_host_devices`, then import JAX and enable the persistent compile cache."""
    set_host_devices(host_devices)
    import jax

    cache = Path(cache_dir) if cache_dir is not None else DEFAULT_CACHE_DIR
    if os.environ.get("GYMLAB_NO_COMPILE_CACHE") != "1":
        cache.mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    unroll_threefry()


def unroll_threefry() -> None:
    """Lower JAX's threefry hash on CPU unrolled (as on GPU), one fused kernel per draw.

    JAX's CPU lowering rolls its 5 rounds into a while loop, several small kernels per round: a DQN
    step draws keys and numbers ~5 times, and those loops cost more than all of its other non-update
    work (bench/floor.py). The same integer arithmetic either way, so the bits are unchanged. Private
    JAX API: where it has moved, the rolled lowering stays (slower, same results).
    """
    from functools import partial

    try:
        from jax._src.interpreters import mlir
        from jax._src.random import threefry2x32 as threefry

        rule = mlir.lower_fun(partial(threefry._threefry2x32_lowering, use_rolled_loops=False), multiple_results=True)
        mlir.register_lowering(threefry.threefry2x32_p, rule, platform="cpu")
    except (ImportError, AttributeError):
        pass


def limit_threads(cpus: int) -> None:
    """Size the BLAS/OpenMP thread pools to `cpus` (XLA's own pool follows the CPU affinity)."""
    for var in _THREAD_VARS:
        os.environ[var] = str(cpus)
