"""REINFORCE pays for the steps it takes: time per actual env step against full-length episodes.

    python bench/reinforce_steps.py [--env Acrobot-v1] [--runs 20] [--episodes 1000] [--chunk 200] [--reps 3]

Trains `--runs` runs of the study preset in chunks of `--chunk` episodes (episodes shorten as the runs
learn) and times each chunk again from its saved carries, alternating three batchings: gymlab's (runs
regrouped by their previous episode's length before each episode, `ReinforceTrainer.run_device`), 0.2.0's
fixed groups of consecutive runs, and the reference: the same trainer with episodes as a fixed scan over
all max_steps steps (tests/agents/reference_loops.py), whose time per step is that of full-length
episodes. Prints, per chunk and over the whole run, the median time per actual env step and its ratio to
the reference's (target <= 1.25), and per paid step: the runs of a vmap group (batch.VMAP_GROUP) step
until the group's longest episode ends, and every update runs over the whole max_steps buffers.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from gymlab import agents  # noqa: E402
from gymlab.agents.core import batch
from gymlab.agents.reinforce import loop as reinforce  # noqa: E402
from gymlab.configs import presets  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "agents"))
import reference_loops  # noqa: E402


def timed(fn):
    t = time.perf_counter()
    out = jax.block_until_ready(fn())
    return time.perf_counter() - t, out


class FixedGroups(reinforce.ReinforceTrainer):
    """0.2.0's batching: `_run` vmapped over fixed groups of consecutive runs (no regrouping)."""

    run_device = None


def paid_steps(lengths: np.ndarray, devices: int, grouping: str) -> int:
    """Env steps the vmap groups pay for, [runs, episodes] `lengths` of one call: a group steps until its
    longest episode ends. `grouping`: "fixed" (consecutive runs), "regrouped" (each device sorts its runs
    by their previous length, as reinforce.run_device does) or "oracle" (sorted by the lengths to come: the
    least any grouping of whole episodes into vmap groups could pay)."""
    per_device = -(-(-(-len(lengths) // devices)) // batch.VMAP_GROUP) * batch.VMAP_GROUP  # as BatchedTrainer pads
    lengths = np.concatenate([lengths, np.repeat(lengths[-1:], per_device * devices - len(lengths), axis=0)])
    total = 0
    for dev in np.split(lengths, devices):
        previous = np.zeros(len(dev), int)
        for e in range(dev.shape[1]):
            key = {"fixed": np.zeros(len(dev), int), "regrouped": previous, "oracle": dev[:, e]}[grouping]
            order = np.argsort(-key, kind="stable")
            total += int(dev[order, e].reshape(-1, batch.VMAP_GROUP).max(axis=1).sum()) * batch.VMAP_GROUP
            previous = dev[:, e]
    return total


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Acrobot-v1")
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--chunk", type=int, default=200)
    p.add_argument("--ref-episodes", type=int, default=100, help="episodes of each timed reference call")
    p.add_argument("--reps", type=int, default=3)
    args = p.parse_args(argv)
    cfg = presets.get_preset("reinforce", args.env, "study")
    variants = {"regrouped": batch.BatchedTrainer(reinforce.make_trainer(cfg, args.env)),
                "fixed groups": batch.BatchedTrainer(FixedGroups(cfg, args.env))}
    fast = variants["regrouped"]
    ref = batch.BatchedTrainer(reference_loops.ScanReinforceTrainer(cfg, args.env))
    max_steps = fast.trainer.max_steps
    devices = len(fast.devices)
    keys = jnp.stack([agents.run_key(0, i) for i in range(args.runs)])
    carries = [fast.init(keys)]
    steps, paid, oracle = [], {name: [] for name in variants}, []
    for _ in range(args.episodes // args.chunk):  # the run once, keeping the carries at chunk starts
        nxt, rec = fast.run_episodes(carries[-1], args.chunk)
        carries.append(nxt)
        lengths = np.asarray(rec["length"])
        steps.append(int(lengths.sum()))
        for name in variants:
            paid[name].append(paid_steps(lengths, devices, "regrouped" if name == "regrouped" else "fixed"))
        oracle.append(paid_steps(lengths, devices, "oracle"))
    ref_carry = ref.init(keys)
    ref.run_episodes(ref_carry, args.ref_episodes)
    for bt in variants.values():
        bt.run_episodes(carries[0], args.chunk)  # compile
    times = {name: [[] for _ in steps] for name in variants}
    ref_t = []
    for _ in range(args.reps):  # alternating, so that the machine's load falls on all alike
        ref_t.append(timed(lambda: ref.run_episodes(ref_carry, args.ref_episodes))[0])
        for i in range(len(steps)):
            for name, bt in variants.items():
                times[name][i].append(timed(lambda: bt.run_episodes(carries[i], args.chunk))[0])
        ref_t.append(timed(lambda: ref.run_episodes(ref_carry, args.ref_episodes))[0])  # before and after: drift
    full = statistics.median(ref_t) / (args.runs * args.ref_episodes * max_steps)
    print(f"REINFORCE {args.env}, {args.runs} runs, study preset, median of {args.reps}")
    print(f"  full-length reference (fixed scan of {max_steps} steps): {full * 1e6:.2f} us per env step")
    for name in variants:
        print(f"  {name}:")
        for i, n in enumerate(steps):
            t = statistics.median(times[name][i])
            print(f"    episodes {i * args.chunk:5d}-{(i + 1) * args.chunk:5d}: mean length "
                  f"{n / (args.runs * args.chunk):6.1f}, {t / n * 1e6:.2f} us per actual step = {t / n / full:.3f}x "
                  f"full-length; paid/actual steps {paid[name][i] / n:.3f}, "
                  f"per paid step {t / paid[name][i] / full:.3f}x")
        total = sum(statistics.median(t) for t in times[name])
        print(f"    {name}: whole run ({args.episodes} episodes, {sum(steps)} steps): {total:.2f} s, "
              f"{total / sum(steps) * 1e6:.2f} us per actual step = {total / sum(steps) / full:.3f}x full-length "
              f"(paid/actual {sum(paid[name]) / sum(steps):.3f}, per paid step {total / sum(paid[name]) / full:.3f}x)")
    print(f"  paid/actual steps of an oracle grouping (runs sorted by the coming episode's length): "
          f"{sum(oracle) / sum(steps):.3f}")
    print(f"  (the fixed scan would take {full * args.runs * args.episodes * max_steps:.2f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
