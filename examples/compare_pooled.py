"""Pool the runs of several results folders per side and compare the sides as `gymlab validate` does
(two-sided Mann-Whitney on each run's converged length and on its mean length over all episodes).

    python examples/compare_pooled.py --side gymlab DIR [DIR ...] --side reference DIR [DIR ...]

A DIR is any results folder (`gymlab train --out`, or a side of `gymlab validate --out`: OUT/compiled,
OUT/pytorch). docs/faithfulness.md used it to pool gymlab's seeds 0-3 against the reference's seeds 0-1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import scipy.stats

from gymlab.faithfulness import validate
from gymlab.stats import core as stats
from gymlab.store import results


def per_run(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """(converged length, mean length over all episodes) of every run in `folder`."""
    r = results.load(folder)
    return (np.asarray(stats.summarize(r)["per_run"]["converged_length"], float),
            np.asarray(validate._mean_lengths(r.records), float))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--side", nargs="+", action="append", required=True, metavar=("NAME", "DIR"),
                   help="a side's name and its results folders (give --side at least twice)")
    args = p.parse_args(argv)
    if len(args.side) < 2 or any(len(s) < 2 for s in args.side):
        p.error("give at least two --side NAME DIR [DIR ...]")
    sides = {}
    for name, *folders in args.side:
        parts = [per_run(Path(f)) for f in folders]
        sides[name] = tuple(np.concatenate([part[i] for part in parts]) for i in (0, 1))
        conv, all_eps = sides[name]
        print(f"{name}: {len(conv)} runs, converged {conv.mean():.1f}, all episodes {all_eps.mean():.1f}")
    names = list(sides)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            pc, pa = (scipy.stats.mannwhitneyu(sides[a][k], sides[b][k], alternative="two-sided").pvalue
                      for k in (0, 1))
            print(f"{a} vs {b}: p (converged) = {pc:.3f}, p (all episodes) = {pa:.3f}")


if __name__ == "__main__":
    main()
