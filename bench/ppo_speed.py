"""PPO training speed: gymlab vs rejax 0.1.3 (both compiled JAX) vs a sequential PyTorch port, on the same work.

    python bench/ppo_speed.py                      # 10 runs x 20,480 env steps; ~3 minutes on 2 cores
    python bench/ppo_speed.py --runs 20 --timesteps 102400 [--profile]
    python bench/ppo_speed.py --quick              # tiny, for the smoke test (the numbers mean nothing)

rejax lives in its own venv (REJAX_PYTHON, default /work/rejax-venv/bin/python; without it rejax is skipped):
    python3 -m venv /work/rejax-venv && /work/rejax-venv/bin/pip install jax==0.10.2 flax==0.12.8 \
        optax==0.2.9 rejax==0.1.3 gymnax==0.0.9     # gymnax 1.x's step returns 6 values: rejax 0.1.3 needs 0.0.9

The work: CartPole-v1 (gymlab's own env; rejax: gymnax's), num_envs x num_steps rollouts, update_epochs
epochs of num_minibatches minibatches, actor and critic 4-64-64-{2,1} tanh MLPs, the same number of
PPO iterations (timesteps / (num_envs x num_steps)) in every run, compile excluded: each program is
compiled and called once first, then the best of --reps timed calls (block_until_ready) is reported.
Metric: wall seconds per env step per run, wall / (env steps per run x runs).

- gymlab, fixed iterations: `BatchedTrainer`'s own sharding (shard_map over `jax.devices()`, runs vmapped in
  groups of 5, groups in lax.map) around a `lax.fori_loop` of `PPOTrainer.iterate` (rollout, GAE, update),
  so it does exactly rejax's iterations. It skips the per-episode recording of `run_episodes` (its rows are
  dead code in the loop), so gymlab's normal API `run_episodes(carries, n)` is timed too, divided by the env
  steps it actually did (records' cum_steps).
- rejax: `jax.jit(jax.vmap(algo.train))(keys)` as rejax's README runs it, in a subprocess of a separate venv
  (installing rejax 0.1.3 into gymlab's venv would change its gymnasium version; `--rejax-python`). Its
  evaluation is removed (eval_callback replaced by a constant, skip_initial_evaluation, eval_freq =
  total_timesteps, so `train` is one fori_loop of the iterations). It gets gymlab's XLA_FLAGS (2 host
  devices), but a plain jit of a vmap runs on the default device only, so gymlab is timed on 1 device too.
- torch: `gymlab.reference.ppo.train(config, env_id, episodes, seed)` if that module exists (one run, time
  per env step it did), else CleanRL's ppo.py loop written below (gymnasium SyncVectorEnv, one run).

The networks match in size; the losses match CleanRL's (rejax: separate actor and critic Adam steps, no
lr annealing; gymlab here: anneal_lr off to match). `--profile` also times the rollout alone (rollout + GAE,
no update) of both JAX implementations, so rollout vs update shows where the time goes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_REJAX_PYTHON = os.environ.get("REJAX_PYTHON", "/work/rejax-venv/bin/python")
ENV_ID = "CartPole-v1"


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=10, help="runs vmapped (rejax) / batched (gymlab)")
    p.add_argument("--timesteps", type=int, default=20_480, help="env steps per run of the JAX trainers")
    p.add_argument("--torch-timesteps", type=int, default=8_192, help="env steps of the one torch run (about)")
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--num-steps", type=int, default=128)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--minibatches", type=int, default=4)
    p.add_argument("--reps", type=int, default=3, help="timed calls after the warm-up; the best is reported")
    p.add_argument("--profile", action="store_true", help="also time the rollouts alone (rollout vs update)")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--rejax-python", default=DEFAULT_REJAX_PYTHON, help="a python with rejax 0.1.3 installed")
    p.add_argument("--quick", action="store_true", help="tiny sizes, for the smoke test")
    p.add_argument("--rejax-worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.quick:
        args.runs, args.num_envs, args.num_steps, args.epochs, args.minibatches, args.reps = 2, 2, 8, 1, 2, 1
        args.timesteps = args.torch_timesteps = 2 * args.num_envs * args.num_steps
    batch = args.num_envs * args.num_steps
    args.iterations = max(args.timesteps // batch, 1)
    args.timesteps = args.iterations * batch  # whole iterations: the work both JAX trainers do
    return args


def best_of(fn, reps: int) -> float:
    """Smallest wall time of `reps` calls of fn() (which blocks until done)."""
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


# --- rejax (runs in its own interpreter: no gymlab import on this path) ----------------------------------------

def rejax_worker(args) -> dict:
    """Times rejax's PPO (and, with --profile, its rollouts alone); returns the numbers as a dict."""
    import jax
    import jax.numpy as jnp
    import rejax

    algo = rejax.PPO.create(
        env=ENV_ID, num_envs=args.num_envs, num_steps=args.num_steps, num_epochs=args.epochs,
        num_minibatches=args.minibatches, total_timesteps=args.timesteps, eval_freq=args.timesteps,
        skip_initial_evaluation=True, learning_rate=2.5e-4, max_grad_norm=0.5, gamma=0.99, gae_lambda=0.95,
        clip_eps=0.2, ent_coef=0.01, vf_coef=0.5, agent_kwargs={"activation": "tanh", "hidden_layer_sizes": (64, 64)})
    algo = algo.replace(eval_callback=lambda algo, ts, rng: jnp.zeros(()))  # no evaluation: training only
    keys = jax.random.split(jax.random.PRNGKey(0), args.runs)
    out = {"rejax": _version("rejax"), "jax": jax.__version__, "devices": len(jax.devices()),
           "xla_flags": os.environ.get("XLA_FLAGS", "")}

    def timed(fn):
        t = time.perf_counter()
        compiled = jax.jit(fn).lower(keys).compile()
        compile_s = time.perf_counter() - t
        result = jax.block_until_ready(compiled(keys))  # warm
        out.setdefault("device", str(jax.tree.leaves(result)[0].devices()))
        return compile_s, best_of(lambda: jax.block_until_ready(compiled(keys)), args.reps)

    out["compile_s"], out["train_s"] = timed(jax.vmap(algo.train))
    if args.profile:
        def rollouts(rng):
            ts = algo.init_state(rng)

            def body(_, ts):
                ts, traj = algo.collect_trajectories(ts)
                last_val = jnp.where(ts.last_done, 0, algo.critic.apply(ts.critic_ts.params, ts.last_obs))
                adv, _ = algo.calculate_gae(traj, last_val)
                return ts.replace(rng=jax.random.fold_in(ts.rng, jnp.sum(adv).astype(jnp.int32)))  # keep GAE live
            return jax.lax.fori_loop(0, args.iterations, body, ts)
        out["rollout_s"] = timed(jax.vmap(rollouts))[1]
    return out


def _version(dist: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def run_rejax(args) -> dict | None:
    """The rejax worker in `--rejax-python` with this process's XLA_FLAGS; None (and why) when unavailable."""
    python = args.rejax_python
    if not Path(python).exists():
        try:
            import rejax  # noqa: F401
            python = sys.executable
        except ImportError:
            print(f"rejax: skipped ({args.rejax_python} not found and rejax not importable here)")
            return None
    cmd = [python, __file__, "--rejax-worker", "--runs", str(args.runs), "--timesteps", str(args.timesteps),
           "--num-envs", str(args.num_envs), "--num-steps", str(args.num_steps), "--epochs", str(args.epochs),
           "--minibatches", str(args.minibatches), "--reps", str(args.reps), *(["--profile"] * args.profile)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ), timeout=900)
    if proc.returncode != 0:
        print(f"rejax: failed (rc {proc.returncode}):\n{proc.stderr[-2000:]}")
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


# --- gymlab ------------------------------------------------------------------------------------------------

def gymlab_config(args):
    from gymlab.agents import ppo

    return ppo.Config(num_envs=args.num_envs, num_steps=args.num_steps, update_epochs=args.epochs,
                      num_minibatches=args.minibatches, anneal_lr=False, hidden=(64, 64))


def gymlab_speed(args, devices, profile: bool = False) -> dict:
    """gymlab PPO on `devices`: seconds for `iterations` iterations of every run (and of rollouts alone), and
    of `run_episodes` (normal API) with the env steps it did."""
    import jax
    import jax.numpy as jnp
    import numpy as np
    from jax import lax

    from gymlab import agents
    from gymlab.agents.core import batch

    trainer = agents.get("ppo").make_trainer(gymlab_config(args), ENV_ID)
    bt = batch.BatchedTrainer(trainer, devices=devices)
    keys = jnp.stack([agents.run_key(0, i) for i in range(args.runs)])
    carries, _ = bt._pad(bt.init(keys))  # whole groups of 5 runs per device, as run_episodes pads them
    out = {"devices": len(devices), "programs_runs": int(jax.tree.leaves(carries)[0].shape[0])}

    def timed(per_run, carries=carries):
        program = bt._sharded(lambda c: bt._per_device(per_run, c))
        t = time.perf_counter()
        compiled = program.lower(carries).compile()
        compile_s = time.perf_counter() - t
        jax.block_until_ready(compiled(carries))  # warm
        return compile_s, best_of(lambda: jax.block_until_ready(compiled(carries)), args.reps)

    out["compile_s"], out["train_s"] = timed(
        lambda c: lax.fori_loop(0, args.iterations, lambda _, c: trainer.iterate(c)[0], c))
    if profile:
        def rollouts(c):
            def body(_, c):
                key, k_roll = jax.random.split(c["key"])
                c, traj, _ = trainer.rollout(dict(c, key=key), k_roll)
                adv, _ = trainer.advantages(c, traj)
                return dict(c, key=jax.random.fold_in(c["key"], jnp.sum(adv).astype(jnp.int32)))  # keep GAE live
            return lax.fori_loop(0, args.iterations, body, c)
        out["rollout_s"] = timed(rollouts)[1]

    # The normal API: episodes of about `timesteps` steps in all (CartPole-v1 PPO: ~20 steps early, ~150 by 75k).
    episodes = max(args.timesteps // 60, 2)
    jax.block_until_ready(bt.run_episodes(carries, episodes))  # compiled, warm
    walls, steps = [], []
    for _ in range(args.reps):
        t = time.perf_counter()
        after, _ = jax.block_until_ready(bt.run_episodes(carries, episodes))
        walls.append(time.perf_counter() - t)
        steps.append(int(np.asarray(after["cum_steps"][:args.runs]).sum()))
    best = int(np.argmin(walls))
    # padded runs do work too: scale the real runs' steps up to the program's runs
    out["episodes"], out["episodes_s"] = episodes, walls[best]
    out["episodes_steps"] = steps[best] * out["programs_runs"] / args.runs
    return out


# --- torch -------------------------------------------------------------------------------------------------

def torch_speed(args) -> dict:
    """Seconds per env step of one sequential PyTorch run: gymlab.reference.ppo if it exists, else CleanRL's."""
    import numpy as np
    import torch

    torch.set_num_threads(args.torch_threads)
    try:
        from gymlab.reference import ppo as reference
    except ImportError:
        reference = None
    if reference is not None and hasattr(reference, "train"):
        episodes = max(args.torch_timesteps // 40, 2)
        t = time.perf_counter()
        result = reference.train(gymlab_config(args), ENV_ID, episodes, 0)
        wall = time.perf_counter() - t
        records = next(r for r in (result if isinstance(result, tuple) else (result,))
                       if isinstance(r, dict) and "cum_steps" in r)
        return {"source": f"gymlab.reference.ppo.train ({episodes} episodes)", "wall": wall,
                "steps": int(np.asarray(records["cum_steps"])[-1])}
    wall, steps = cleanrl_torch(args)
    return {"source": "CleanRL ppo.py loop in this bench (gymlab.reference.ppo absent)", "wall": wall,
            "steps": steps}


def cleanrl_torch(args) -> tuple[float, int]:
    """CleanRL's ppo.py (discrete, anneal_lr off as above), one run: (wall seconds, env steps)."""
    import gymnasium as gym
    import numpy as np
    import torch
    from torch import nn
    from torch.distributions.categorical import Categorical

    n_envs, n_steps, batch = args.num_envs, args.num_steps, args.num_envs * args.num_steps
    mb_size, iterations = batch // args.minibatches, max(args.torch_timesteps // batch, 1)
    gamma, lam, clip, ent_coef, vf_coef, max_norm = 0.99, 0.95, 0.2, 0.01, 0.5, 0.5
    torch.manual_seed(0)
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID) for _ in range(n_envs)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)

    def layer(i, o, std=np.sqrt(2)):
        lin = nn.Linear(i, o)
        nn.init.orthogonal_(lin.weight, std)
        nn.init.constant_(lin.bias, 0.0)
        return lin

    obs_dim, n_act = envs.single_observation_space.shape[0], envs.single_action_space.n
    critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0))
    actor = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, n_act, 0.01))
    params = [*actor.parameters(), *critic.parameters()]
    opt = torch.optim.Adam(params, lr=2.5e-4, eps=1e-5)

    def action_and_value(x, action=None):
        dist = Categorical(logits=actor(x))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), critic(x)

    obs_b, act_b, logp_b = torch.zeros((n_steps, n_envs, obs_dim)), torch.zeros((n_steps, n_envs)), \
        torch.zeros((n_steps, n_envs))
    rew_b, done_b, val_b = torch.zeros((n_steps, n_envs)), torch.zeros((n_steps, n_envs)), \
        torch.zeros((n_steps, n_envs))
    t0 = time.perf_counter()
    next_obs = torch.tensor(envs.reset(seed=0)[0], dtype=torch.float32)
    next_done = torch.zeros(n_envs)
    for _ in range(iterations):
        for step in range(n_steps):
            obs_b[step], done_b[step] = next_obs, next_done
            with torch.no_grad():
                action, logprob, _, value = action_and_value(next_obs)
            val_b[step], act_b[step], logp_b[step] = value.flatten(), action, logprob
            next_obs, reward, term, trunc, _ = envs.step(action.numpy())
            rew_b[step] = torch.tensor(reward, dtype=torch.float32)
            next_obs = torch.tensor(next_obs, dtype=torch.float32)
            next_done = torch.tensor(np.logical_or(term, trunc), dtype=torch.float32)
        with torch.no_grad():
            next_value = critic(next_obs).reshape(1, -1)
            adv = torch.zeros_like(rew_b)
            last = 0
            for t in reversed(range(n_steps)):
                nonterminal = 1.0 - (next_done if t == n_steps - 1 else done_b[t + 1])
                nextv = next_value if t == n_steps - 1 else val_b[t + 1]
                delta = rew_b[t] + gamma * nextv * nonterminal - val_b[t]
                adv[t] = last = delta + gamma * lam * nonterminal * last
            ret = adv + val_b
        b_obs, b_logp, b_act = obs_b.reshape(-1, obs_dim), logp_b.reshape(-1), act_b.reshape(-1)
        b_adv, b_ret, b_val = adv.reshape(-1), ret.reshape(-1), val_b.reshape(-1)
        inds = np.arange(batch)
        for _ in range(args.epochs):
            np.random.shuffle(inds)
            for start in range(0, batch, mb_size):
                mb = inds[start:start + mb_size]
                _, newlogp, entropy, newv = action_and_value(b_obs[mb], b_act.long()[mb])
                ratio = (newlogp - b_logp[mb]).exp()
                mb_adv = (b_adv[mb] - b_adv[mb].mean()) / (b_adv[mb].std() + 1e-8)
                pg_loss = torch.max(-mb_adv * ratio, -mb_adv * torch.clamp(ratio, 1 - clip, 1 + clip)).mean()
                newv = newv.view(-1)
                v_clipped = b_val[mb] + torch.clamp(newv - b_val[mb], -clip, clip)
                v_loss = 0.5 * torch.max((newv - b_ret[mb]) ** 2, (v_clipped - b_ret[mb]) ** 2).mean()
                loss = pg_loss - ent_coef * entropy.mean() + v_loss * vf_coef
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(params, max_norm)
                opt.step()
    wall = time.perf_counter() - t0
    envs.close()
    return wall, iterations * batch


# --- main --------------------------------------------------------------------------------------------------

def progress(text: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {text}", file=sys.stderr, flush=True)


def us(x: float) -> str:
    return f"{x * 1e6:8.2f} us"


def main(argv=None):
    args = parse_args(argv)
    if args.rejax_worker:
        print(json.dumps(rejax_worker(args)))
        return

    from gymlab import _jax_setup

    _jax_setup.configure()  # gymlab's normal setup: one host device per core, compile cache
    import jax

    cpus = os.cpu_count()
    print(f"== PPO speed, {ENV_ID}: jax {jax.__version__}, rejax {_rejax_version(args)}, torch {_version('torch')}, "
          f"{cpus} CPUs ({platform.processor() or platform.machine()}), XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")
    print(f"work: {args.runs} runs x {args.iterations} iterations x {args.num_envs} envs x {args.num_steps} steps "
          f"= {args.timesteps} env steps per run; {args.epochs} epochs x {args.minibatches} minibatches of "
          f"{args.num_envs * args.num_steps // args.minibatches}; actor/critic 64x64 tanh; best of {args.reps}, "
          f"compile excluded")

    progress("rejax ...")
    rejax = run_rejax(args)  # first, while this process is idle
    progress("gymlab, all devices ...")
    g2 = gymlab_speed(args, jax.devices(), args.profile)
    progress("gymlab, 1 device ...")
    g1 = gymlab_speed(args, jax.devices()[:1], args.profile)
    progress("rejax again (the machine is shared: the faster of its two processes counts) ...")
    again = run_rejax(args)
    if rejax is not None and again is not None and again["train_s"] < rejax["train_s"]:
        rejax = again
    progress("torch ...")
    steps = args.timesteps
    per = {}  # seconds per env step per run

    print("-- seconds per env step per run (wall / (env steps per run x runs)); compile times for reference")
    for name, g in ((f"gymlab, {g2['devices']} devices (normal setup)", g2), ("gymlab, 1 device", g1)):
        per[name] = g["train_s"] / (steps * g["programs_runs"])
        pad = "" if g["programs_runs"] == args.runs else f", padded to {g['programs_runs']} runs in the program"
        print(f"{name:44s} fixed iterations: {us(per[name])}  ({g['train_s']:.3f} s, compile {g['compile_s']:.1f} s"
              f"{pad})")
        ep = g["episodes_s"] / g["episodes_steps"]
        print(f"{'':44s} run_episodes({g['episodes']}):  {us(ep)}  ({g['episodes_s']:.3f} s, "
              f"{g['episodes_steps'] / g['programs_runs']:.0f} env steps per run: normal API, with recording)")
    if rejax is not None:
        per["rejax"] = rejax["train_s"] / (steps * args.runs)
        print(f"{'rejax, jit(vmap(train)) of all runs':44s} fixed iterations: {us(per['rejax'])}  "
              f"({rejax['train_s']:.3f} s, compile {rejax['compile_s']:.1f} s)")
        print(f"  rejax process: same XLA_FLAGS, {rejax['devices']} devices visible, runs on {rejax['device']} only "
              f"(a plain jit of a vmap is not sharded)")
    torch_res = torch_speed(args)
    per["torch"] = torch_res["wall"] / torch_res["steps"]
    print(f"{'torch, 1 run, sequential':44s} {'':18s}{us(per['torch'])}  ({torch_res['wall']:.2f} s, "
          f"{torch_res['steps']} env steps, {args.torch_threads} thread(s)): {torch_res['source']}")

    print("-- ratios (goal gymlab/rejax <= 1.0)")
    g2n, g1n = f"gymlab, {g2['devices']} devices (normal setup)", "gymlab, 1 device"
    if rejax is not None:
        print(f"gymlab/rejax: {per[g2n] / per['rejax']:.3f} ({g2['devices']} devices vs rejax's 1); "
              f"{per[g1n] / per['rejax']:.3f} (1 device each)")
    print(f"gymlab/torch: {per[g2n] / per['torch']:.4f} ({g2['devices']} devices, {args.runs} runs, vs 1 torch run); "
          f"{per[g1n] / per['torch']:.4f} (1 device)")
    if args.profile:
        print("-- profile: rollout (+ GAE) alone vs the whole iteration, seconds per env step per run")
        rows = [(g2n, g2["rollout_s"] / (steps * g2["programs_runs"]), per[g2n]),
                (g1n, g1["rollout_s"] / (steps * g1["programs_runs"]), per[g1n])]
        if rejax is not None:
            rows.append(("rejax", rejax["rollout_s"] / (steps * args.runs), per["rejax"]))
        for name, roll, whole in rows:
            print(f"{name:44s} rollout {us(roll)}  update (rest) {us(whole - roll)}  whole {us(whole)}")


def _rejax_version(args) -> str:
    if Path(args.rejax_python).exists():
        code = "from importlib import metadata; print(metadata.version('rejax'))"
        proc = subprocess.run([args.rejax_python, "-c", code], capture_output=True, text=True)
        if proc.returncode == 0:
            return f"{proc.stdout.strip()} ({args.rejax_python})"
    return _version("rejax")


if __name__ == "__main__":
    main()
