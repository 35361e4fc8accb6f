"""Wall time of `gymlab reproduce` with this tree against an older release, measured in the same run.

    python bench/reproduce.py [--baseline-commit a6d1aeb] [REPRODUCE OPTIONS ...]

The baseline is a commit's `src/` (default: 0.2.1, which re-trained each step-size search's study cell)
from this repository's history (`git archive`); each side runs `gymlab reproduce --out TMP/<side>
--quiet OPTIONS` in a fresh process, the baseline first, then this tree. It prints both wall times and
their ratio, and whether the two reports' study and search tables agree (they should: the same bits).
Options after the known ones go to `gymlab reproduce` (e.g. `--runs 2 --episodes 3 --ablation-runs 1
--no-faithfulness` for a smoke run).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = "import sys; from gymlab.cli import main; sys.argv = ['gymlab'] + sys.argv[1:]; main()"


def reproduce(src: Path, out: Path, options: list[str]) -> float:
    """Seconds of `gymlab reproduce --out OUT --quiet OPTIONS` with the package in `src`."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", CLI, "reproduce", "--out", str(out), "--quiet", *options],
                          env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"reproduce with {src} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return seconds


def tables(report: Path) -> list[str]:
    """The report's table rows, less those of times, machines and versions (the details section's)."""
    rows = [line for line in report.read_text().splitlines() if line.startswith("|")]
    return [r for r in rows if not any(word in r for word in ("wall time", "jax cpu", "gymlab 0.", "torch 2."))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-commit", default="a6d1aeb", help="the older release's commit (0.2.1)")
    args, options = parser.parse_known_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline_commit, "src"],
                                 capture_output=True, check=True)
        (tmp / "baseline").mkdir()
        subprocess.run(["tar", "-x", "-C", str(tmp / "baseline")], input=archive.stdout, check=True)
        old = reproduce(tmp / "baseline" / "src", tmp / "old", options)
        new = reproduce(ROOT / "src", tmp / "new", options)
        same = tables(tmp / "old" / "report.md") == tables(tmp / "new" / "report.md")
    print(f"gymlab reproduce {' '.join(options)}".rstrip())
    print(f"  {args.baseline_commit}: {old:.1f} s")
    print(f"  this tree: {new:.1f} s")
    print(f"  ratio this/baseline: {new / old:.3f}; report tables identical: {same}")


if __name__ == "__main__":
    main()
