"""DQN run-step against the floor of this machine: the bare update of the same shapes, in one run.

    python bench/floor.py [--runs 20] [--steps 1000] [--reps 5] [--envs CartPole-v0 Acrobot-v1]

The floor is the bare update alone (online forward on s, target forward on s', Huber loss, backward,
AdamW amsgrad, soft update) on a fixed mini-batch, in a `lax.scan`, runs in `lax.map` per device and
`shard_map` over all host devices -- the trainers' sharding. Beside it: gymlab's DQN run-step (the
trainer's own while_loop, per env step), and ablated scans of the same loop body with one piece left
out each, which show where the time above the floor goes. Every variant is timed `--reps` times,
alternating, and the medians are printed (the machine is shared: ratios within one run only).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from jax import lax  # noqa: E402

from gymlab import agents  # noqa: E402
from gymlab.agents.core import batch
from gymlab.agents.core import records as common
from gymlab.agents.dqn import loop as dqn
from gymlab.agents.dqn import replay  # noqa: E402
from gymlab.configs import presets  # noqa: E402

# (name, what is left out): every ablation drops one piece of the full loop body.
ABLATIONS = {
    "full": set(),
    "no records": {"records"},
    "no eps forward": {"eps"},
    "no env": {"env"},
    "no replay write": {"write"},
    "no gather": {"gather"},
    "no cond": {"cond"},
    "params check every step": {"+finite"},  # as before issue 13: all_finite(online) every step
}


def bare_update(tr: dqn.DQNTrainer, nets: dict, batch_: dict, hp: dict) -> tuple[dict, jax.Array]:
    """The floor's step: the trainer's own TD loss, optimizer and soft update on `batch_`, with the
    numeric hyperparameters `hp` traced as the trainer has them (data, not constants)."""
    loss, grads = jax.value_and_grad(tr.td_loss)(nets["online"], nets["target"], batch_, hp)
    updates, opt_state = tr.optimizer_for(hp).update(grads, nets["opt_state"], nets["online"])
    online = jax.tree.map(jnp.add, nets["online"], updates)
    target = jax.tree.map(lambda t, o: hp["tau"] * o + (1.0 - hp["tau"]) * t, nets["target"], online)
    return {"online": online, "target": target, "opt_state": opt_state}, loss


def ablated_body(tr: dqn.DQNTrainer, drop: set[str]):
    """One iteration of the DQN loop (as DQNTrainer._run) with the pieces in `drop` left out."""

    def body(state, _):
        carry, records, done_count = state
        key, k_act, k_env, k_learn = tr.step_keys(carry["key"])
        carry = dict(carry, key=key)
        obs = carry["obs"]
        if "eps" in drop:  # the random action only, no forward on the observation
            action = jax.random.randint(k_act, (), 0, tr.num_actions)
            q_sa = jnp.zeros((), jnp.float32)
        else:
            action, q = tr.act(carry["online"], obs, carry["cum_steps"], k_act, carry["hp"])
            q_sa = q[action]
        if "env" in drop:
            next_obs, env_state, final = obs, carry["env_state"], obs
            reward, terminated = jnp.ones((), jnp.float32), jnp.zeros((), bool)
            truncated = carry["cum_steps"] % 200 == 199  # still some episode ends for the records
        else:
            next_obs, env_state, reward, terminated, truncated, info = tr.env.step(
                k_env, carry["env_state"], action, tr.env_params)
            final = info["final_obs"]
        if "write" in drop:
            carry = dict(carry, cum_steps=carry["cum_steps"] + 1)
        else:
            carry = tr.store(carry, obs, action, reward, final, terminated, truncated)
        carry = dict(carry, env_state=env_state, obs=next_obs.astype(jnp.float32))
        done = jnp.logical_or(terminated, truncated)
        nets = {k: carry[k] for k in ("online", "target", "opt_state")}

        def learn(nets, k):
            if "gather" in drop:
                return bare_update(tr, nets, carry["fixed_batch"], carry["hp"])
            new, loss = tr.learn(dict(carry, **nets), k)
            return {n: new[n] for n in nets}, loss

        if "cond" in drop:
            nets, loss = learn(nets, k_learn)
        else:
            learning = carry["memory"]["size"] >= tr.learn_from
            nets, loss = lax.cond(learning, learn, lambda n, _: (n, jnp.zeros((), jnp.float32)), nets, k_learn)
        carry = dict(carry, **nets)
        if "records" in drop:
            return (carry, records, done_count), None
        carry, row = _record(tr, carry, reward, done, q_sa, loss, "+finite" in drop)
        records = common.write_record(records, done_count, row)  # as the trainer: rewritten until the episode ends
        return (carry, records, done_count + done.astype(jnp.int32)), None

    return body


def _record(tr, carry, reward, done, q_sa, loss, every_step):
    """The running episode sums and the row of DQNTrainer.learn_and_record, given the loss."""
    ep = carry["ep"]
    finite = carry["finite"] & jnp.isfinite(loss)
    if every_step:
        finite = finite & common.all_finite(carry["online"])
    else:
        finite = lax.cond(done, lambda f, p: f & common.all_finite(p), lambda f, _: f, finite, carry["online"])
    ep = {"length": ep["length"] + 1, "return": ep["return"] + reward, "loss_sum": ep["loss_sum"] + loss,
          "loss_count": ep["loss_count"] + 1, "q_sum": ep["q_sum"] + q_sa}
    row = {"length": ep["length"], "return": ep["return"], "cum_steps": carry["cum_steps"],
           "loss": common.safe_mean(ep["loss_sum"], ep["loss_count"]), "value_mean": ep["q_sum"] / ep["length"],
           "finite": finite, "epsilon": tr.epsilon(carry["hp"], carry["cum_steps"])}
    ep = jax.tree.map(lambda x: jnp.where(done, jnp.zeros_like(x), x), ep)
    return dict(carry, ep=ep, finite=finite), row


class Bench:
    """The programs of one env, all on the same warmed-up carries."""

    def __init__(self, env_id: str, runs: int, steps: int):
        self.trainer = tr = dqn.make_trainer(presets.get_preset("dqn", env_id, "study"), env_id)
        self.bt = bt = batch.BatchedTrainer(tr)
        self.steps, self.runs = steps, runs
        keys = jnp.stack([agents.run_key(0, i) for i in range(runs)])
        carries, _ = bt.run_episodes(bt.init(keys), 15)  # memory past the batch size: updates run
        sample = jax.vmap(lambda m, k: replay.memory_sample(m, k, tr.config.batch_size,
                                                           replacement=tr.config.sample_replacement))
        self.carries = dict(carries, fixed_batch=sample(carries["memory"], jax.random.split(keys[0], runs)))
        self.programs = {"gymlab": None, "floor": self._sharded(self._floor)}
        for name, drop in ABLATIONS.items():
            self.programs[name] = self._sharded(self._scan(ablated_body(tr, drop)))

    def _sharded(self, fn):
        return self.bt._sharded(lambda c: self.bt._per_device(fn, c))

    def _floor(self, carry):
        def step(nets, _):
            return bare_update(self.trainer, nets, carry["fixed_batch"], carry["hp"])[0], None

        nets = {k: carry[k] for k in ("online", "target", "opt_state")}
        return lax.scan(step, nets, None, length=self.steps)[0]

    def _scan(self, body):
        def run(carry):
            records = common.empty_records(self.steps, extra=("epsilon",))
            return lax.scan(body, (carry, records, jnp.zeros((), jnp.int32)), None, length=self.steps)[0]

        return run

    def time(self, name: str, clock=time.perf_counter) -> float:
        """Seconds per run-step of one call of program `name`, by `clock`."""
        if name == "gymlab":  # the trainer's own loop; episodes chosen to give about `steps` steps
            before = int(np.asarray(self.carries["cum_steps"]).sum())
            trainer_carries = {k: v for k, v in self.carries.items() if k != "fixed_batch"}
            t = clock()
            after, _ = jax.block_until_ready(self.bt.run_episodes(trainer_carries, self.gymlab_episodes))
            return (clock() - t) / (int(np.asarray(after["cum_steps"]).sum()) - before)
        t = clock()
        jax.block_until_ready(self.programs[name](self.carries))
        return (clock() - t) / (self.runs * self.steps)

    def warm(self) -> None:
        mean_len = float(np.asarray(self.carries["cum_steps"]).mean()) / 15
        self.gymlab_episodes = max(1, round(self.steps / mean_len))
        for name in self.programs:
            self.time(name)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--steps", type=int, default=1000, help="run-steps per run of each timed call")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--envs", nargs="*", default=["CartPole-v0", "Acrobot-v1"])
    p.add_argument("--only", nargs="*", default=None, help="variants to time (default all)")
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                   help="cpu: process CPU time over all cores, less hit by other load than wall time")
    args = p.parse_args(argv)
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    print(f"jax {jax.__version__}, {len(jax.devices())} devices, {args.runs} runs, {args.steps} steps/call, "
          f"median of {args.reps}, {args.clock} time (CPU time: per core, summed over cores)")
    for env_id in args.envs:
        b = Bench(env_id, args.runs, args.steps)
        if args.only:
            b.programs = {k: v for k, v in b.programs.items() if k in args.only or k in ("floor", "gymlab", "full")}
        b.warm()
        times = {name: [] for name in b.programs}
        for _ in range(args.reps):  # alternating, so load from other processes hits all alike
            for name in b.programs:
                times[name].append(b.time(name, clock))
        med = {k: statistics.median(v) for k, v in times.items()}
        floor, full = med["floor"], med["full"]
        sizes = "-".join(map(str, b.trainer.sizes))
        gf = dqn.update_flops(b.trainer.config, b.trainer.obs_dim, b.trainer.num_actions) / floor / 1e9
        print(f"\n{env_id} ({sizes}, batch {b.trainer.config.batch_size}): floor {floor * 1e6:.1f} us/run-step "
              f"({gf:.0f} GFLOP/s)")
        print(f"  gymlab DQN run-step (trainer while_loop): {med['gymlab'] * 1e6:6.1f} us = "
              f"{med['gymlab'] / floor:.3f}x the floor")
        for name in ABLATIONS:
            if name in med:
                verb = "saves" if full > med[name] else "costs"
                saved = "" if name == "full" else f", {verb} {abs(full - med[name]) * 1e6:5.1f} us vs full"
                print(f"  {name:16s} (scan): {med[name] * 1e6:6.1f} us = {med[name] / floor:.3f}x{saved}")


if __name__ == "__main__":
    main(sys.argv[1:])
