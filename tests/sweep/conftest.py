"""Test-wide path setup of the sweep tests: their helpers and tests/experiments' (subprocess CLI)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "experiments"))
sys.path.insert(0, str(Path(__file__).parent))
