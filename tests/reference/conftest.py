"""The reference tests import torch (the `test` extra installs it) and the parity helpers beside them."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import torch  # noqa: E402

torch.set_num_threads(1)  # the tests share 2 cores with xdist's other worker
