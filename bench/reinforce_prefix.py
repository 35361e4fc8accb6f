"""Could REINFORCE's update run on an episode's first K steps only, with the same bits? (It does not.)

    python bench/reinforce_prefix.py [--trials 3] [--longest 60]

A vmap group's update runs over the whole max_steps buffers, padding included, so short episodes pay for
an update of full length. Running it on the buffers' first K steps (K >= the group's longest episode)
adds the same non-zero terms, but XLA groups a reduction's elements by its length, so the floats may
differ. For each env this builds `--trials` groups of 5 episodes cut to random lengths <= `--longest`,
updates them on the whole buffers and on several prefixes K, and prints for each K whether every
parameter, optimizer state, loss and mean value came out bit-identical.
"""

from __future__ import annotations

import argparse
import sys

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from gymlab import agents  # noqa: E402
from gymlab.agents.core import batch
from gymlab.agents.reinforce import loop as reinforce  # noqa: E402
from gymlab.configs import presets  # noqa: E402


def prefixes(max_steps: int, longest: int) -> list[int]:
    """Ks to try: multiples of the rollout chunk, the ones congruent to max_steps mod 32, and max_steps - 1."""
    chunked = range(reinforce.ROLLOUT_CHUNK * -(-longest // reinforce.ROLLOUT_CHUNK), max_steps,
                    4 * reinforce.ROLLOUT_CHUNK)
    aligned = list(range(max_steps - 32 * ((max_steps - longest) // 32), max_steps, 32))[:4]
    return sorted({*chunked, *aligned, max_steps - 1})


def check(env_id: str, trials: int, longest: int, rng: np.random.Generator) -> dict[int, bool]:
    trainer = reinforce.make_trainer(presets.get_preset("reinforce", env_id, "study"), env_id)
    T = trainer.max_steps
    keys = jnp.stack([agents.run_key(0, i) for i in range(batch.VMAP_GROUP)])
    carry = jax.vmap(trainer._init)(keys)
    obs, action, reward, mask = jax.jit(jax.vmap(trainer.rollout))(carry["policy"], keys)
    update = jax.jit(jax.vmap(trainer.update))
    same = {}
    for _ in range(trials):
        cut = np.arange(T)[None] < np.minimum(rng.integers(1, longest + 1, batch.VMAP_GROUP), mask.sum(1))[:, None]
        traj = (jnp.where(cut[..., None], obs, 0.0), jnp.where(cut, action, 0), jnp.where(cut, reward, 0.0),
                jnp.asarray(cut))
        whole = jax.tree.leaves(update(carry, traj))
        for k in prefixes(T, longest):
            part = jax.tree.leaves(update(carry, tuple(x[:, :k] for x in traj)))
            equal = all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(part, whole))
            same[k] = same.get(k, True) and equal
    return same


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--longest", type=int, default=60, help="the longest episode of a group")
    p.add_argument("--envs", nargs="*", default=["CartPole-v0", "Acrobot-v1"])
    args = p.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"REINFORCE update on the first K steps vs the whole buffers, {args.trials} groups of episodes "
          f"<= {args.longest} steps")
    for env_id in args.envs:
        same = check(env_id, args.trials, args.longest, rng)
        shown = ", ".join(f"K={k}: {'same bits' if ok else 'differs'}" for k, ok in same.items())
        print(f"  {env_id}: {shown}")


if __name__ == "__main__":
    main(sys.argv[1:])
