"""Which DQN runs of a results folder let their Q-values diverge: per run, whether it solved, and the peak
of its Q estimates against the largest discounted return CartPole can give, 1/(1-gamma) (a reward of 1
every step; with bootstrapping at the time limit the target never stops).

    python examples/q_divergence.py DIR [DIR ...] [--window 25]

A run's Q estimate is its records' value_mean (the mean over an episode of Q(s, a) of the actions taken);
its peak is the highest mean over WINDOW consecutive episodes. docs/tuning.md ("The loss") used it on the
`tuned` DQN CartPole-v0 preset's folders: with the Huber loss, the runs that never solved were runs whose
peak passed the bound.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from gymlab.stats import core as stats
from gymlab.store import results


def peaks(folder: Path, window: int) -> tuple[float, list[tuple[int, bool, float]]]:
    """(1/(1-gamma), [(run, solved, peak Q / that bound)]) of a DQN folder; the ratio is NaN at gamma 1."""
    r = results.load(folder)
    if r.algo != "dqn":
        raise SystemExit(f"{folder}: a {r.algo} folder; value_mean is DQN's Q estimate")
    gamma = float(r.config["agent"]["gamma"])
    bound = math.inf if gamma == 1 else 1 / (1 - gamma)
    solved = stats.episodes_to_solve(r.records, r.env_spec).notna()  # indexed by run
    rows = []
    for run, records in r.records.groupby("run", sort=True):
        q = records.sort_values("episode")["value_mean"].to_numpy(float)
        peak = np.convolve(q, np.ones(window) / window, "valid").max() if q.size >= window else q.mean()
        rows.append((int(run), bool(solved[run]), float(peak / bound) if gamma < 1 else math.nan))
    return bound, rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--window", type=int, default=25, help="episodes averaged before the peak is taken")
    args = parser.parse_args(argv)
    for folder in args.folders:
        bound, rows = peaks(folder, args.window)
        ok = " ".join(f"{p:.2f}" for p in sorted(p for _, s, p in rows if s)) or "-"
        bad = " ".join(f"{p:.2f}" for p in sorted(p for _, s, p in rows if not s)) or "-"
        n_ok = sum(s for _, s, _ in rows)
        print(f"{folder}: 1/(1-gamma) = {bound:.1f}; peak Q / 1/(1-gamma) of the {n_ok} solved runs: {ok}; "
              f"of the {len(rows) - n_ok} unsolved: {bad}")
        for run, s, p in rows:
            print(f"  run {run}: {'solved' if s else 'not solved'}, peak {p:.3f}")


if __name__ == "__main__":
    main()
