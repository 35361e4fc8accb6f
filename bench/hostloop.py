"""Host loop vs compiled: environment steps per second of the same agent on the same env.

    python bench/hostloop.py [--algo reinforce] [--env Acrobot-v1] [--runs 4] [--episodes 20]

Trains `runs` runs for `episodes` episodes on gymlab's compiled ENV (BatchedTrainer) and on
gymnasium:ENV (the host loop), each once to compile and once timed, and prints steps/s and the ratio.
"""

from __future__ import annotations

import argparse
import time

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402
import numpy as np  # noqa: E402

from gymlab import agents  # noqa: E402
from gymlab.agents.host import trainers as hostloop  # noqa: E402
from gymlab.configs import algorithms  # noqa: E402


def steps_per_second(batch, keys, episodes: int) -> tuple[float, float]:
    """(env steps per second of a timed run_episodes after a warm-up one, seconds)."""
    jax.block_until_ready(batch.run_episodes(batch.init(keys), episodes))
    start = time.perf_counter()
    _, rec = jax.block_until_ready(batch.run_episodes(batch.init(keys), episodes))
    seconds = time.perf_counter() - start
    return float(np.asarray(rec["length"]).sum()) / seconds, seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", default="reinforce")
    ap.add_argument("--env", default="Acrobot-v1")
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--episodes", type=int, default=20)
    args = ap.parse_args()
    module = agents.get(args.algo)
    cfg = module.Config(**algorithms.get_preset(args.algo, args.env, None)[1])
    keys = algorithms.run_keys(0, args.runs)
    compiled = algorithms.batched(module.make_trainer(cfg, args.env))
    host = hostloop.make_trainer(cfg, f"gymnasium:{args.env}").batched()
    c_rate, c_s = steps_per_second(compiled, keys, args.episodes)
    h_rate, h_s = steps_per_second(host, keys, args.episodes)
    print(f"{args.algo} {args.env}, {args.runs} runs x {args.episodes} episodes, devices {len(jax.devices())}")
    print(f"compiled : {c_rate:10.0f} env steps/s ({c_s:.2f} s)")
    print(f"host loop: {h_rate:10.0f} env steps/s ({h_s:.2f} s)")
    print(f"compiled / host loop: {c_rate / h_rate:.1f}x")


if __name__ == "__main__":
    main()
