"""The `gymlab` command line (placeholder until the experiments layer lands)."""

from __future__ import annotations

import gymlab


def main() -> None:
    """Print the version."""
    print(f"gymlab {gymlab.__version__}")
