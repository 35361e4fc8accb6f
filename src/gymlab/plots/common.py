"""What every figure module shares: file-name-safe stems and saving a figure as PNG and PDF."""

from __future__ import annotations

import re
from pathlib import Path

from matplotlib.figure import Figure

DPI = 120


def slug(text: str) -> str:
    """A file-name-safe version of `text`."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "figure"


def save_figure(fig: Figure, stem: Path) -> list[Path]:
    """`fig` saved as stem.png and stem.pdf (folders made); the two paths."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
    fig.savefig(paths[0], dpi=DPI)
    fig.savefig(paths[1])
    return paths
