"""One writer per folder: an OS lock (fcntl.flock) on DIR/.gymlab.lock, held while a process writes DIR.

The kernel releases the lock when the holder exits or crashes (even SIGKILL), so no stale lock survives
a dead process; a second process on the same folder is refused at once instead of racing the first.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from gymlab.errors import ExperimentError

LOCK_NAME = ".gymlab.lock"


@contextlib.contextmanager
def exclusive(folder: Path) -> Iterator[None]:
    """Hold the write lock of `folder` (which must exist) for the block; ExperimentError if another
    process holds it."""
    path = Path(folder) / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise ExperimentError(
            f"{folder} is being written by another gymlab process (pid {holder}); "
            "wait for it to end or choose another --out"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
