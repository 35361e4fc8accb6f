"""The Ray tests: a real local Ray, started by the tests, always inside a private network namespace
that holds only loopback (so Ray binds 127.0.0.1 and nothing leaves the machine). Helpers are in
ray_helpers.py (on sys.path through this file)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent.parent / "experiments"))  # exp_helpers, interrupted_cli
