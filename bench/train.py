"""Training speed of the agents, and learning checks of the presets.

    python bench/train.py speed            # the figures of issue #3 (DQN update, REINFORCE episode)
    python bench/train.py sampling         # DQN step without vs with replacement (issue #9)
    python bench/train.py learn dqn CartPole-v0 tuned --runs 8 --episodes 300 [--set lr=1e-3 ...]

`speed` measures, in one process and interleaved so that noise from other load hits all alike: the
fp32 matmul peak of all cores (numpy sgemm 1024^3 and jnp.dot sharded over the host devices), the
DQN per-update time and GFLOP/s for 1 and 20 runs (lax.map vs vmap within a device), the REINFORCE
per-episode time for 1 and 20 runs (vmap vs lax.map), and each against a plain sequential reference
(a Python loop over jitted single steps / single episodes, no compiled scan or while_loop).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import sys
import time

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

from gymlab import agents  # noqa: E402
from gymlab.agents.core import batch, networks
from gymlab.agents.dqn import loop as dqn  # noqa: E402
from gymlab.configs import presets  # noqa: E402
from gymlab.envs import specs  # noqa: E402


def best_of(fn, reps: int = 3) -> float:
    """Smallest wall time of `reps` calls of fn() (which must block until done)."""
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def matmul_peak() -> dict[str, float]:
    """fp32 GFLOP/s of a 1024^3 matmul: numpy on all cores, and jnp.dot on every host device at once."""
    n = 1024
    a = np.random.default_rng(0).random((n, n), np.float32)
    a @ a
    out = {"numpy sgemm": 2 * n**3 / best_of(lambda: a @ a, 5) / 1e9}
    devices = jax.devices()
    xs = [jax.device_put(jnp.asarray(a), d) for d in devices]
    reps = 8

    @jax.jit
    def chain(x):
        return jax.lax.fori_loop(0, reps, lambda _, y: (y @ x) * (1.0 / n), x)

    jax.block_until_ready([chain(x) for x in xs])
    dt = best_of(lambda: jax.block_until_ready([chain(x) for x in xs]), 3)
    out[f"jnp.dot x{len(devices)} devices"] = len(devices) * reps * 2 * n**3 / dt / 1e9
    return out


def _keys(runs: int) -> jax.Array:
    return jnp.stack([agents.run_key(0, i) for i in range(runs)])


def dqn_speed(runs: int, mode: str, episodes: int = 30, **changes) -> float:
    """Seconds per run-step (one env step + one update) of DQN, study preset (with `changes`), CartPole-v0."""
    return dqn_stepper(runs, mode, episodes, **changes)()


def dqn_stepper(runs: int, mode: str, episodes: int, optimizer=None, warmup: int = 15, **changes):
    """measure() -> seconds per run-step of DQN over `episodes` episodes after `warmup` ones, study preset
    (with `changes` and, if given, another optax `optimizer`), CartPole-v0, from the same state each call."""
    cfg = dataclasses.replace(presets.get_preset("dqn", "CartPole-v0", "study"), **changes)
    trainer = dqn.make_trainer(cfg, "CartPole-v0")
    if optimizer is not None:  # before the first trace; the loop builds its optimizer from carry["hp"]
        trainer.optimizer = optimizer
        trainer.optimizer_for = lambda hp: optimizer
    bt = batch.BatchedTrainer(trainer, batch_mode=mode)
    carries, _ = bt.run_episodes(bt.init(_keys(runs)), warmup)  # past the first updates, and compiled
    before = int(np.asarray(carries["cum_steps"]).sum())

    def measure(clock=time.perf_counter) -> float:
        t = clock()
        after, _ = jax.block_until_ready(bt.run_episodes(carries, episodes))
        return (clock() - t) / (int(np.asarray(after["cum_steps"]).sum()) - before)

    measure()  # compiled
    return measure


def dqn_reference(steps: int = 300) -> float:
    """Seconds per step of a Python loop over a jitted (env step + update) of one run."""
    trainer = dqn.make_trainer(presets.get_preset("dqn", "CartPole-v0", "study"), "CartPole-v0")
    carry, _ = trainer.run_episodes(trainer.init(agents.run_key(0, 0)), 15)

    @jax.jit
    def one_step(carry):
        key, k_act, k_env, k_learn = trainer.step_keys(carry["key"])
        carry, _ = trainer.env_step(dict(carry, key=key), k_act, k_env)
        return trainer.learn(carry, k_learn)[0]

    carry = jax.block_until_ready(one_step(carry))
    t = time.perf_counter()
    for _ in range(steps):
        carry = one_step(carry)
    jax.block_until_ready(carry)
    return (time.perf_counter() - t) / steps


def reinforce_speed(runs: int, mode: str, episodes: int = 200, env_id: str = "CartPole-v0") -> float:
    """Seconds per run-episode of REINFORCE, study preset (fixed-size masked episodes)."""
    trainer = agents.get("reinforce").make_trainer(presets.get_preset("reinforce", env_id, "study"), env_id)
    bt = batch.BatchedTrainer(trainer, batch_mode=mode)
    carries = bt.init(_keys(runs))
    jax.block_until_ready(bt.run_episodes(carries, episodes))
    return best_of(lambda: jax.block_until_ready(bt.run_episodes(carries, episodes)), 2) / (runs * episodes)


def reinforce_reference(episodes: int = 30, env_id: str = "CartPole-v0") -> float:
    """Seconds per episode of a Python loop over steps of one run: a jitted env step + policy per step,
    then a jitted update per episode (no compiled scan)."""
    trainer = agents.get("reinforce").make_trainer(presets.get_preset("reinforce", env_id, "study"), env_id)
    env, params = trainer.env, trainer.env_params
    carry = trainer.init(agents.run_key(0, 0))

    @jax.jit
    def act(policy, obs, state, key):
        k_act, k_env = jax.random.split(key)
        action = jax.random.categorical(k_act, networks.mlp_apply(policy, obs)).astype(jnp.int32)
        nobs, nstate, reward, term, trunc, _ = env.step_env(k_env, state, action, params)
        return action, nobs, nstate, reward, term | trunc

    update = jax.jit(lambda c, traj: trainer.update(c, traj)[0])
    reset = jax.jit(lambda k: env.reset(k, params))

    def episode(carry):
        key, k_reset, k = jax.random.split(carry["key"], 3)
        obs, state = reset(k_reset)
        rows, done = [], False
        while not done:
            k, k_step = jax.random.split(k)
            action, nobs, state, reward, d = act(carry["policy"], obs, state, k_step)
            rows.append((obs, action, reward))
            obs, done = nobs, bool(d)
        pad = trainer.max_steps - len(rows)
        o, a, r = (jnp.stack([row[j] for row in rows]) for j in range(3))
        traj = (jnp.pad(o, ((0, pad), (0, 0))), jnp.pad(a, (0, pad)), jnp.pad(r, (0, pad)),
                jnp.arange(trainer.max_steps) < len(rows))
        return update(dict(carry, key=key), traj), len(rows)

    carry, _ = episode(carry)
    t, total = time.perf_counter(), 0
    for _ in range(episodes):
        carry, length = episode(carry)
        total += length
    return (time.perf_counter() - t) / episodes, total / episodes


def speed() -> None:
    print(f"jax {jax.__version__}, devices: {jax.devices()}")
    cfg = presets.get_preset("dqn", "CartPole-v0", "study")
    flops = dqn.update_flops(cfg, 4, 2)
    print(f"DQN update (study, CartPole-v0, 4-64-64-2, batch 128): {flops / 1e6:.2f} MFLOP of matmuls")
    peaks = matmul_peak()
    d = {}
    for runs in (1, 20):
        for mode in ("map", "vmap"):
            d[runs, mode] = dqn_speed(runs, mode)
    peaks2 = matmul_peak()
    peak = max(max(peaks.values()), max(peaks2.values()))
    for k in peaks:
        print(f"fp32 matmul peak, all cores, {k}: {peaks[k]:.1f} / {peaks2[k]:.1f} GFLOP/s (before / after)")
    ref = dqn_reference()
    print(f"DQN sequential reference (Python loop of jitted steps, 1 run): {ref * 1e6:.1f} us/step")
    for (runs, mode), s in d.items():
        gf = flops / s / 1e9
        print(f"DQN {runs:2d} runs, {mode:4s} within a device: {s * 1e6:7.1f} us per run-step, "
              f"{gf:6.1f} GFLOP/s = {100 * gf / peak:4.1f}% of peak {peak:.0f}; {ref / s:5.1f}x the reference")
    print(f"  -> DQN batch_mode = {dqn.DQNTrainer.batch_mode!r} (20 runs: map {d[20, 'map'] * 1e6:.1f} vs "
          f"vmap {d[20, 'vmap'] * 1e6:.1f} us per run-step)")
    sampling()
    r = {(runs, mode): reinforce_speed(runs, mode) for runs in (1, 20) for mode in ("vmap", "map")}
    ref_ep, ref_len = reinforce_reference()
    print(f"REINFORCE sequential reference (Python loop over steps, 1 run): {ref_ep * 1e3:.2f} ms/episode "
          f"(mean length {ref_len:.0f})")
    for (runs, mode), s in r.items():
        print(f"REINFORCE CartPole-v0 {runs:2d} runs, {mode:4s}: {s * 1e3:6.3f} ms per run-episode "
              f"(200 masked steps); {ref_ep / s:6.1f}x the reference")
    best = min(r[20, "vmap"], r[20, "map"])
    print(f"  -> REINFORCE batch_mode = {agents.get('reinforce').module.ReinforceTrainer.batch_mode!r}; "
          f"20 runs x 1000 episodes ~ {best * 20 * 1000:.1f} s after compilation")
    t = time.perf_counter()
    trainer = agents.get("reinforce").make_trainer(presets.get_preset("reinforce", "CartPole-v0", "study"),
                                                   "CartPole-v0")
    bt = batch.BatchedTrainer(trainer)
    carries = bt.init(_keys(20))
    out = jax.block_until_ready(bt.run_episodes(carries, 1000))
    first = time.perf_counter() - t
    second = best_of(lambda: jax.block_until_ready(bt.run_episodes(carries, 1000)), 1)
    lengths = np.asarray(out[1]["length"])[:, -100:].mean(axis=1)
    print(f"REINFORCE CartPole-v0 20 runs x 1000 episodes: first call {first:.1f} s (compile or disk-cache load "
          f"+ run), again {second:.1f} s; last-100 mean length per run {lengths.min():.1f}..{lengths.max():.1f}")


def optax_amsgrad(cfg) -> optax.GradientTransformation:
    """gymlab 0.1.0's optimizer for the study preset (optax's AMSGrad), the cost reference of issue #9."""
    return optax.chain(optax.clip(cfg.grad_clip_max), optax.scale_by_amsgrad(),
                       optax.add_decayed_weights(cfg.weight_decay), optax.scale(-cfg.lr))


def sampling(runs: int = 20, reps: int = 5, episodes: int = 10) -> None:
    """DQN per-run-step cost of the study preset (torch's AdamW, mini-batches without replacement as the
    tutorial's random.sample) against with replacement, and against gymlab 0.1.0's step (optax's AMSGrad,
    with replacement): best of `reps` interleaved measurements of the same compiled loops. Measured once
    the memory holds > 4 batches (after 60 episodes), and while it holds fewer (after 5: the exact but slower
    shuffle of replay.sample_distinct, the first ~400 steps of a run)."""
    mode = dqn.DQNTrainer.batch_mode
    cfg = presets.get_preset("dqn", "CartPole-v0", "study")
    old = optax_amsgrad(cfg)
    variants = {
        "without replacement": dqn_stepper(runs, mode, episodes, warmup=60, sample_replacement=False),
        "with replacement": dqn_stepper(runs, mode, episodes, warmup=60, sample_replacement=True),
        "0.1.0 (optax AMSGrad, with)": dqn_stepper(runs, mode, episodes, old, warmup=60, sample_replacement=True),
        "without, memory < 4 batches": dqn_stepper(runs, mode, 3, warmup=5, sample_replacement=False),
        "with, memory < 4 batches": dqn_stepper(runs, mode, 3, warmup=5, sample_replacement=True),
    }
    for clock in (time.perf_counter, time.process_time):  # wall, and CPU time (less hit by other load)
        best = dict.fromkeys(variants, float("inf"))
        for _ in range(reps):
            for name, measure in variants.items():
                best[name] = min(best[name], measure(clock))
        ref = best["0.1.0 (optax AMSGrad, with)"]
        print(f"{clock.__name__}:")
        for name, s in best.items():
            print(f"  DQN {runs} runs, {mode}, {name}: {s * 1e6:.1f} us per run-step, {s / ref:.3f}x 0.1.0's")
        print(f"  without / with replacement: {best['without replacement'] / best['with replacement']:.3f}; "
              f"memory < 4 batches: {best['without, memory < 4 batches'] / best['with, memory < 4 batches']:.3f}")


def parse_value(text: str):
    """A --set value: a Python literal when it parses as one, else the string."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def learn(args) -> None:
    cfg = presets.get_preset(args.algo, args.env, args.preset)
    overrides = dict(item.split("=", 1) for item in args.set)
    cfg = dataclasses.replace(cfg, **{k: parse_value(v) for k, v in overrides.items()})
    trainer = agents.get(args.algo).make_trainer(cfg, args.env)
    bt = batch.BatchedTrainer(trainer)
    keys = jnp.stack([agents.run_key(args.seed, i) for i in range(args.runs)])
    t = time.perf_counter()
    _, rec = jax.block_until_ready(bt.run_episodes(bt.init(keys), args.episodes))
    wall = time.perf_counter() - t
    lengths = np.asarray(rec["length"])
    last = lengths[:, -100:].mean(axis=1)
    spec = specs.get_spec(args.env)
    solved = sum(spec.is_solved(x) for x in last)
    window = np.cumsum(lengths, axis=1, dtype=np.float64)
    rolling = (window[:, 99:] - np.pad(window, ((0, 0), (1, 0)))[:, :-100]) / 100  # means of episodes i..i+99
    first = [next((i + 100 for i, x in enumerate(row) if spec.is_solved(x)), None) for row in rolling]
    print(f"{args.algo} {args.env} {args.preset} {overrides or ''} runs={args.runs} episodes={args.episodes} "
          f"seed={args.seed} wall={wall:.0f}s steps/run={np.asarray(rec['cum_steps'])[:, -1].mean():.0f}")
    print(f"  last-100 mean length per run: {np.round(last, 1).tolist()}")
    print(f"  mean {last.mean():.1f}, min {last.min():.1f}, solved {solved}/{args.runs}, "
          f"all finite {bool(np.asarray(rec['finite']).all())}")
    print(f"  reached a 100-episode mean meeting the goal: {sum(f is not None for f in first)}/{args.runs} runs, "
          f"first at episode {first}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd")
    sub.add_parser("speed", help="speed figures of issue #3")
    sub.add_parser("sampling", help="DQN per-step cost without vs with replacement (issue #9)")
    p = sub.add_parser("learn", help="train a preset on a few runs and print last-100 mean lengths")
    p.add_argument("algo")
    p.add_argument("env")
    p.add_argument("preset")
    p.add_argument("--runs", type=int, default=8)
    p.add_argument("--episodes", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", nargs="*", default=[], help="config overrides field=value")
    args = parser.parse_args(argv)
    if args.cmd == "learn":
        learn(args)
    elif args.cmd == "sampling":
        sampling()
    else:
        speed()


if __name__ == "__main__":
    main(sys.argv[1:])
