"""Environment throughput: gymlab's JAX envs vs Gymnasium's CartPoleVectorEnv and gymnax; Gymnasium API.

    python bench/envs.py [--min-time 0.3] [--repeats 3] [--sizes 1 20 1024 4096]

Steps per second (best of `--repeats`, each measurement at least `--min-time` seconds after a warm-up
call of the compiled program) and their ratios. Random actions drawn up front everywhere (for JAX also
the per-step keys); auto-reset everywhere. JAX: jit(vmap over envs of lax.scan over steps), CartPole-v1
(the time limit of gymnax's and of Gymnasium's vector CartPole). gymnax is skipped if it does not import.
"""

from __future__ import annotations

import argparse
import time
import warnings

from gymlab import _jax_setup

_jax_setup.configure()

import gymnasium  # noqa: E402
import jax  # noqa: E402
import numpy as np  # noqa: E402

import gymlab.envs  # noqa: E402

warnings.filterwarnings("ignore", ".*is out of date", DeprecationWarning)


def best_rate(call, steps_per_call: int, min_time: float, repeats: int) -> float:
    """Best steps/s over `repeats` measurements of repeated `call()`s lasting >= min_time each."""
    call()  # warm-up (compiles JAX programs)
    best = 0.0
    for _ in range(repeats):
        calls, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < min_time or calls == 0:
            call()
            calls += 1
        best = max(best, calls * steps_per_call / elapsed)
    return best


def jax_runner(reset, step, num_actions, params, num_envs, length, sharded=False):
    """A `call()` that advances `num_envs` envs by `length` steps (state carried between calls).

    Actions and per-step keys are inputs drawn up front, as the numpy competitors get their actions.
    `sharded`: the envs split over all host devices (one per core), as gymlab's trainers split runs.
    """

    def one_env(state, actions, keys):
        def body(state, inputs):
            action, key = inputs
            return step(key, state, action, params)[1], None

        return jax.lax.scan(body, state, (actions, keys))[0]

    run = jax.vmap(one_env, in_axes=(0, 1, 1))
    if sharded:
        from jax.sharding import Mesh
        from jax.sharding import PartitionSpec as P

        mesh = Mesh(np.array(jax.devices()), ("envs",))
        run = jax.shard_map(run, mesh=mesh, in_specs=(P("envs"), P(None, "envs"), P(None, "envs")),
                            out_specs=P("envs"), check_vma=False)
    run = jax.jit(run)
    key_reset, key_actions, key_steps = jax.random.split(jax.random.PRNGKey(0), 3)
    states = jax.vmap(lambda k: reset(k, params)[1])(jax.random.split(key_reset, num_envs))
    actions = jax.random.randint(key_actions, (length, num_envs), 0, num_actions)
    keys = jax.random.split(key_steps, length * num_envs).reshape(length, num_envs, -1)
    carry = [states]

    def call():
        carry[0] = run(carry[0], actions, keys)
        jax.block_until_ready(carry[0])

    return call


def gymlab_jax(env_id, num_envs, length, sharded=False):
    env, params = gymlab.envs.make(env_id)
    return jax_runner(env.reset, env.step, env.num_actions, params, num_envs, length, sharded)


def gymnax_jax(env_id, num_envs, length):
    import gymnax

    env, params = gymnax.make(env_id)
    return jax_runner(env.reset, env.step, env.num_actions, params, num_envs, length)


def gymnasium_vector(num_envs, length):
    """CartPoleVectorEnv (numpy), random actions drawn up front."""
    env = gymnasium.make_vec("CartPole-v1", num_envs=num_envs, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(2, size=(length, num_envs))

    def call():
        for a in actions:
            env.step(a)

    return call


def gymnasium_single(env_id, length):
    """One env through gymnasium.make (TimeLimit etc.), reset when an episode ends."""
    env = gymnasium.make(env_id)
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(env.action_space.n, size=length).tolist()

    def call():
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()

    return call


def try_rate(make_call, steps_per_call, args):
    try:
        return best_rate(make_call(), steps_per_call, args.min_time, args.repeats)
    except Exception as e:  # an optional competitor that does not import or run
        print(f"  (skipped: {type(e).__name__}: {e})")
        return float("nan")


def ratio(a, b):
    """"1.23x", or "-" where either rate is missing."""
    return "-" if a != a or b != b else f"{a / b:.2f}x"


def fmt(rate):
    return "        -" if rate != rate else f"{rate / 1e6:8.3f}M"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-time", type=float, default=0.3, help="seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements; the best is kept")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 20, 1024, 4096], help="numbers of envs")
    args = parser.parse_args()
    print(f"jax {jax.__version__} on {jax.devices()[0].platform}, gymnasium {gymnasium.__version__}")

    cores = len(jax.devices())
    print("\nJAX envs, jit+vmap+scan, steps/s (M = million), ratios gymlab / other; gymlab on one device, and")
    print(f"'all': the envs sharded over all {cores} host devices (one per core), as gymlab's trainers run")
    print(f"{'env':12} {'envs':>5} {'gymlab':>9} {'gl all':>9} {'gymnasium':>9} {'gymnax':>9} {'vs gymnasium':>13} "
          f"{'all vs gymnasium':>17} {'vs gymnax':>10}")
    for env_id in ("CartPole-v1", "Acrobot-v1"):
        for n in args.sizes:
            length = max(50, 20_000 // n)
            ours = best_rate(gymlab_jax(env_id, n, length), n * length, args.min_time, args.repeats)
            ours_all = (best_rate(gymlab_jax(env_id, n, length, sharded=True), n * length, args.min_time,
                                  args.repeats) if n % cores == 0 and cores > 1 else float("nan"))
            theirs = float("nan")
            if env_id.startswith("CartPole"):
                theirs = try_rate(lambda: gymnasium_vector(n, length), n * length, args)
            gymnax_rate = try_rate(lambda: gymnax_jax(env_id, n, length), n * length, args)
            print(
                f"{env_id:12} {n:5d} {fmt(ours)} {fmt(ours_all)} {fmt(theirs)} {fmt(gymnax_rate)} "
                f"{ratio(ours, theirs):>13} {ratio(ours_all, theirs):>17} {ratio(ours, gymnax_rate):>10}"
            )

    print("\nGymnasium API, one env at a time via gymnasium.make, steps/s, ratio gymlab / Gymnasium")
    for env_id in ("CartPole-v0", "Acrobot-v1"):
        length = 5000
        ours = best_rate(gymnasium_single(f"gymlab/{env_id}", length), length, args.min_time, args.repeats)
        theirs = best_rate(gymnasium_single(env_id, length), length, args.min_time, args.repeats)
        print(f"{env_id:12} gymlab {ours / 1e3:8.1f}k  gymnasium {theirs / 1e3:8.1f}k  {ours / theirs:6.2f}x")


if __name__ == "__main__":
    main()
