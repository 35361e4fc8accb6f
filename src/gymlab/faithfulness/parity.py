"""Update parity with the PyTorch reference: the same initial weights and the same 200 mini-batches (DQN)
or episodes (REINFORCE) through gymlab's update and the reference's give the same parameters (within
`TOL`), for both envs' widths, AMSGrad on and off and every clipping mode (DQN), Adam and SGD and the
gamma^t factor on and off (REINFORCE). PPO: 50 iterations on the same random rollouts and minibatch orders
(`ppo_parity`, tests/reference/test_ppo_parity.py; not yet in the faithfulness record's cases). Needs torch
(gymlab[reference]); imported only when it is there.

tests/reference/ asserts every case; the reproduction's faithfulness record (faithfulness.record)
measures them and saves the largest differences.

Why small mini-batches (32, not the study's 128) and short episodes (<= 40 steps): Adam turns one ReLU
pre-activation that rounds to opposite signs in XLA and in torch (a nearly dead unit revived on one side
only) into a weight step of ~lr, and more pre-activations make such a flip likely within 200 updates
(measured with 128: up to 2e-4, episodes of up to 200 steps: 3e-4; with 32 and 40: <= 3e-7 and 2e-6).
The update itself does not depend on the batch size or the episode length.
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import torch

from gymlab.agents.core import networks
from gymlab.agents.dqn import loop as dqn
from gymlab.agents.ppo import loop as ppo
from gymlab.agents.ppo import losses as ppo_losses
from gymlab.agents.reinforce import loop as reinforce
from gymlab.configs.presets import get_preset
from gymlab.reference import dqn as ref_dqn
from gymlab.reference import nets
from gymlab.reference import ppo as ref_ppo
from gymlab.reference import reinforce as ref_reinforce

UPDATES = 200
TOL = 1e-5
BATCH = 32
MAX_LENGTH = 40
# (clipping mode, bound): the study's own clip_grad_value_(.., 100), and bounds small enough that value
# and norm clipping act on most updates.
CLIPS = [("value", 100.0), ("value", 0.02), ("norm", 0.5), ("none", 1.0)]
# measured: 6e-8 through update 39, then one ReLU flip (see above) -> 7.5e-5 at update 49, 4.3e-4 after 200
KNOWN_FLIP = "a jump at one ReLU rounding flip near update 45, not a drift; see docs/faithfulness.md"


@dataclasses.dataclass(frozen=True)
class Case:
    """One parity case: `config` of `algo` on `env_id` (REINFORCE episodes get rewards of `reward`)."""

    algo: str
    env_id: str
    label: str
    config: Any
    reward: float = 1.0
    note: str = ""


def dqn_cases() -> list[Case]:
    """Both envs' widths x AMSGrad on/off x every clipping mode, and Adam and SGD on CartPole."""
    out = []
    for env_id in ("CartPole-v0", "Acrobot-v1"):
        for amsgrad in (True, False):
            for clip, bound in CLIPS:
                config = dataclasses.replace(get_preset("dqn", env_id), amsgrad=amsgrad, grad_clip=clip,
                                             grad_clip_max=bound, batch_size=BATCH)
                flip = (env_id, amsgrad, clip) == ("Acrobot-v1", True, "norm")
                label = f"adamw{' amsgrad' if amsgrad else ''}, clip {clip}" + (f" {bound:g}" if clip != "none" else "")
                out.append(Case("dqn", env_id, label, config, note=KNOWN_FLIP if flip else ""))
    for optimizer in ("adam", "sgd"):
        config = dataclasses.replace(get_preset("dqn", "CartPole-v0"), optimizer=optimizer, lr=1e-3, batch_size=BATCH)
        out.append(Case("dqn", "CartPole-v0", f"{optimizer} lr 0.001, clip value 100", config))
    return out


def reinforce_cases() -> list[Case]:
    """The study preset (Adam) and SGD on both envs; gamma 0.99 with the gamma^t factor on and off, and
    with an entropy bonus."""
    out = []
    for env_id, reward in (("CartPole-v0", 1.0), ("Acrobot-v1", -1.0)):
        study = get_preset("reinforce", env_id)
        out.append(Case("reinforce", env_id, "study preset (adam)", study, reward))
        # a step small enough not to diverge on these sums of squares
        sgd = dataclasses.replace(study, optimizer="sgd", lr_policy=1e-5, lr_value=1e-5)
        out.append(Case("reinforce", env_id, "sgd lr 1e-5", sgd, reward))
    for discount in (True, False):
        config = dataclasses.replace(get_preset("reinforce", "CartPole-v0"), gamma=0.99,
                                     discount_policy_gradient=discount)
        label = f"gamma 0.99, gamma^t factor {'on' if discount else 'off'}"
        out.append(Case("reinforce", "CartPole-v0", label, config))
    # CartPole only: in float32, Acrobot's returns with gamma < 1 part by ~1e-4 over 200 updates with or
    # without the bonus (rounding); tests/reference/test_parity_float64.py holds both envs to 1e-10.
    config = dataclasses.replace(get_preset("reinforce", "CartPole-v0"), gamma=0.99, entropy_coef=0.05)
    out.append(Case("reinforce", "CartPole-v0", "gamma 0.99, entropy bonus 0.05", config))
    return out


def torch_net_like(params: dict) -> nets.MLP:
    """A reference MLP holding exactly gymlab's `params` (its widths and dtype read from them)."""
    first = np.asarray(params["layer_0"]["w"])
    sizes = [first.shape[0]] + [np.asarray(params[f"layer_{i}"]["w"]).shape[1] for i in range(len(params))]
    return nets.load_gymlab(nets.MLP(tuple(sizes)).to(getattr(torch, first.dtype.name)), params)


def as_dtype(tree, dtype):
    """Every floating leaf of `tree` (arrays or numpy scalars) cast to `dtype`; other leaves unchanged."""
    return jax.tree.map(lambda x: x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, tree)


def hp_as(trainer, config, dtype) -> dict:
    """The trainer's numeric hyperparameters of `config` in `dtype` (float64: from the config's own values)."""
    return {k: np.asarray(getattr(config, k, v), dtype) for k, v in trainer.hp_values().items()}


def max_abs_diff(gymlab_params: dict, net) -> float:
    """Largest |gymlab - torch| over every weight and bias."""
    ours = jax.tree.leaves(jax.device_get(gymlab_params))
    theirs = jax.tree.leaves(nets.to_gymlab(net))
    return max(float(np.max(np.abs(np.asarray(a) - b))) for a, b in zip(ours, theirs))


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(1.0, abs(b))


def dqn_batches(rng: np.random.Generator, obs_dim: int, num_actions: int, batch_size: int, dtype=np.float32):
    """Mini-batches of random transitions; the first 5 have 30x the reward scale (large early gradients:
    where torch's AMSGrad and optax's part ways)."""
    for i in range(UPDATES):
        scale = 30.0 if i < 5 else 1.0
        terminated = rng.random(batch_size) < 0.1
        yield {
            "obs": rng.normal(size=(batch_size, obs_dim)).astype(dtype),
            "action": rng.integers(0, num_actions, batch_size).astype(np.int32),
            "reward": (scale * rng.normal(size=batch_size)).astype(dtype),
            "next_obs": rng.normal(size=(batch_size, obs_dim)).astype(dtype),
            "terminated": terminated,
            "truncated": ~terminated & (rng.random(batch_size) < 0.05),
        }


def as_transitions(batch: dict) -> list:
    """The tutorial's Transition list of a batch: next_state None where the episode terminated."""
    out = []
    for i in range(len(batch["action"])):
        state = torch.as_tensor(batch["obs"][i]).unsqueeze(0)
        nxt = None if batch["terminated"][i] else torch.as_tensor(batch["next_obs"][i]).unsqueeze(0)
        action = torch.tensor([[int(batch["action"][i])]], dtype=torch.long)
        out.append(ref_dqn.Transition(state, action, nxt, torch.as_tensor(batch["reward"][i:i + 1])))
    return out


def dqn_parity(config: dqn.Config, env_id: str, seed: int = 0, dtype=np.float32) -> dict[str, float]:
    """Largest parameter differences (online, target) after UPDATES updates of both on the same batches,
    and the largest relative difference of their losses; float64 (`dtype`, under jax.enable_x64) for
    weights, batches and hyperparameters on both sides."""
    trainer = dqn.DQNTrainer(config, env_id)
    online = as_dtype(networks.mlp_init(jax.random.PRNGKey(seed), trainer.sizes), dtype)
    # what update() reads of a carry (a whole trainer.init would also build the replay memory)
    carry = {"online": online, "target": online, "opt_state": trainer.optimizer.init(online),
             "cum_steps": jnp.zeros((), jnp.int32), "hp": hp_as(trainer, config, dtype)}
    agent = ref_dqn.Agent(config, trainer.obs_dim, trainer.num_actions)
    agent.policy_net = torch_net_like(carry["online"])
    agent.target_net = torch_net_like(carry["online"])
    agent.optimizer = ref_dqn.make_optimizer(config, agent.policy_net.parameters())
    update = jax.jit(trainer.update)
    loss_rel = 0.0
    rng = np.random.default_rng(seed)
    for batch in dqn_batches(rng, trainer.obs_dim, trainer.num_actions, config.batch_size, dtype):
        carry, loss = update(carry, jax.tree.map(jnp.asarray, batch))
        ref_loss = agent.optimize_batch(as_transitions(batch))
        agent.soft_update()
        loss_rel = max(loss_rel, _rel(float(loss), ref_loss))
    return {"online": max_abs_diff(carry["online"], agent.policy_net),
            "target": max_abs_diff(carry["target"], agent.target_net), "loss_rel": loss_rel}


def episodes(rng: np.random.Generator, obs_dim: int, num_actions: int, reward: float, max_length: int = MAX_LENGTH,
             dtype=np.float32):
    """Random episodes of random lengths (the first 5 short and with 10x rewards: large early gradients)."""
    for i in range(UPDATES):
        length = int(rng.integers(5, 20)) if i < 5 else int(rng.integers(5, max_length + 1))
        scale = 10.0 if i < 5 else 1.0
        yield (rng.normal(size=(length, obs_dim)).astype(dtype),
               rng.integers(0, num_actions, length).astype(np.int32),
               np.full(length, scale * reward, dtype))


def padded(obs, action, reward, max_steps: int):
    """gymlab's rollout layout: arrays of max_steps steps and the mask of the valid ones."""
    pad = max_steps - len(action)
    return (jnp.asarray(np.pad(obs, ((0, pad), (0, 0)))), jnp.asarray(np.pad(action, (0, pad))),
            jnp.asarray(np.pad(reward, (0, pad))), jnp.asarray(np.arange(max_steps) < len(action)))


def reinforce_parity(config: reinforce.Config, env_id: str, reward: float, seed: int = 0,
                     max_length: int = MAX_LENGTH, dtype=np.float32) -> dict[str, float]:
    """Largest parameter difference of both networks after UPDATES updates on the same episodes of up to
    `max_length` steps, and the largest relative difference of the losses; `dtype` as in dqn_parity."""
    trainer = reinforce.ReinforceTrainer(config, env_id)
    kp, kv = jax.random.split(jax.random.PRNGKey(seed))
    policy = as_dtype(networks.mlp_init(kp, trainer.policy_sizes), dtype)
    value = as_dtype(networks.mlp_init(kv, trainer.value_sizes), dtype)
    carry = {"policy": policy, "value": value, "opt_policy": trainer.opt_policy.init(policy),
             "opt_value": trainer.opt_value.init(value), "finite": jnp.array(True),
             "hp": hp_as(trainer, config, dtype)}
    agent = ref_reinforce.Agent(config, trainer.obs_dim, trainer.num_actions)
    agent.policy, agent.value = torch_net_like(policy), torch_net_like(value)
    agent.opt_policy = type(agent.opt_policy)(agent.policy.parameters(), lr=config.lr_policy)
    agent.opt_value = type(agent.opt_value)(agent.value.parameters(), lr=config.lr_value)
    update = jax.jit(trainer.update)
    loss_rel = 0.0
    rng = np.random.default_rng(seed)
    for obs, action, rew in episodes(rng, trainer.obs_dim, trainer.num_actions, reward, max_length, dtype):
        carry, loss, _ = update(carry, padded(obs, action, rew, trainer.max_steps))
        ref_loss, _ = agent.update(obs, action, rew)
        loss_rel = max(loss_rel, _rel(float(loss), ref_loss))
    return {"policy": max_abs_diff(carry["policy"], agent.policy),
            "value": max_abs_diff(carry["value"], agent.value), "loss_rel": loss_rel}


PPO_UPDATES = 50  # PPO iterations: each update_epochs x num_minibatches Adam steps
# CleanRL's defaults shrunk to 4 envs x 16 steps, 2 epochs of 2 minibatches (fast); the lr anneals to 0
# over 64 iterations, so the annealing acts within the 50 (CleanRL's 500000 steps would move it by 0.6 %).
# A power of two, so i/64 is exact in float32 too (chosen while gymlab's fraction was float32 under x64).
PPO_SMALL = dict(num_envs=4, num_steps=16, update_epochs=2, num_minibatches=2, anneal_timesteps=64 * 64)


def ppo_cases() -> list[Case]:
    """CleanRL's defaults (shrunk) on both envs' shapes, and each option that changes the update."""
    base = ppo.Config(**PPO_SMALL)
    variants = [
        ("CartPole-v1", "CleanRL defaults (shrunk)", {}),
        ("Acrobot-v1", "CleanRL defaults (shrunk)", {}),
        ("CartPole-v1", "clip_vloss off", {"clip_vloss": False}),
        ("CartPole-v1", "norm_adv off", {"norm_adv": False}),
        ("CartPole-v1", "anneal_clip on", {"anneal_clip": True}),
        ("CartPole-v1", "anneal_lr off", {"anneal_lr": False}),
        ("CartPole-v1", "lr annealed to 0 from iteration 33", {"anneal_timesteps": 64 * 32}),
        ("CartPole-v1", "4 epochs x 8 minibatches", {"update_epochs": 4, "num_minibatches": 8}),
    ]
    return [Case("ppo", env_id, label, dataclasses.replace(base, **fields)) for env_id, label, fields in variants]


def ppo_rollout(rng: np.random.Generator, forward, params, config, obs_dim: int, num_actions: int, dtype):
    """A random rollout [T, N] and the next obs's values [N]: random obs, actions, rewards and ends (5 %);
    the logprobs and values those of the current `params` plus noise (N(0, 0.1)), so that ratios start near
    1 and both clippings act on a few samples, as in a real update."""
    T, N = config.num_steps, config.num_envs
    obs = rng.normal(size=(T, N, obs_dim)).astype(dtype)
    action = rng.integers(0, num_actions, (T, N)).astype(np.int32)
    logprob, value, next_value = forward(params, obs, action, rng.normal(size=(N, obs_dim)).astype(dtype))

    def noisy(x):
        return (np.asarray(x) + 0.1 * rng.normal(size=x.shape)).astype(dtype)

    return {"obs": obs, "action": action, "logprob": noisy(logprob), "value": noisy(value),
            "reward": rng.normal(size=(T, N)).astype(dtype), "done": rng.random((T, N)) < 0.05,
            "next_value": np.array(next_value, dtype)}


def _ppo_forward(params, obs, action, next_obs):
    """(ln pi(action | obs), V(obs), V(next_obs)) under `params`."""
    logp = ppo_losses.log_prob(ppo.policy_logits(params, obs), action)
    return logp, ppo.state_value(params, obs), ppo.state_value(params, next_obs)


def ppo_parity(config: ppo.Config, env_id: str, seed: int = 0, dtype=np.float32) -> dict[str, float]:
    """Largest parameter differences (actor, critic) after PPO_UPDATES updates of gymlab's PPOTrainer.update
    and the reference's CleanRL update from the same initial weights on the same random rollouts and
    minibatch orders, the largest relative difference of their mean losses, and the largest difference of
    the reference's GAE loop from gymlab's `gae` on those rollouts. float64 (`dtype`) runs JAX under
    jax.enable_x64, torch in double, the hyperparameters from the config's own values."""
    x64 = np.dtype(dtype) == np.float64
    with jax.enable_x64(True) if x64 else contextlib.nullcontext():
        return _ppo_parity(config, env_id, seed, dtype)


def _ppo_parity(config, env_id, seed, dtype):
    trainer = ppo.PPOTrainer(config, env_id)
    ka, kc = jax.random.split(jax.random.PRNGKey(seed))
    params = as_dtype(trainer.init_params(ka, kc), dtype)
    hp = hp_as(trainer, config, dtype)
    # what update() reads of a carry (trainer.init would also reset the envs)
    carry = {"params": params, "opt_state": trainer.optimizer.init(params), "hp": hp,
             "iteration": jnp.zeros((), jnp.int32), "finite": jnp.array(True)}
    agent = ref_ppo.Agent(config, trainer.obs_dim, trainer.num_actions).to(getattr(torch, np.dtype(dtype).name))
    nets.load_gymlab(agent.actor, params["actor"])
    nets.load_gymlab(agent.critic, params["critic"])
    optimizer = ref_ppo.make_optimizer(agent, config)
    update, forward, gae = jax.jit(trainer.update), jax.jit(_ppo_forward), jax.jit(ppo_losses.gae)
    loss_rel, gae_diff = 0.0, 0.0
    rng = np.random.default_rng(seed)
    for iteration in range(1, PPO_UPDATES + 1):
        roll = ppo_rollout(rng, forward, carry["params"], config, trainer.obs_dim, trainer.num_actions, dtype)
        adv, ret = (np.asarray(x) for x in gae(roll["reward"], roll["value"], roll["done"], roll["next_value"],
                                                hp["gamma"], hp["gae_lambda"]))
        batch = {k: roll[k] for k in ("obs", "action", "logprob", "value", "reward", "done")}
        batch |= {"advantages": adv, "returns": ret}
        perms = np.stack([rng.permutation(config.batch_size) for _ in range(config.update_epochs)]).astype(np.int32)
        carry, stats = update(carry, jax.tree.map(jnp.asarray, batch), jnp.asarray(perms))
        ref_stats = ref_ppo.update(agent, optimizer, batch, perms, config, iteration)
        loss_rel = max(loss_rel, _rel(float(stats["loss"]), ref_stats["loss"]))
        gae_diff = max(gae_diff, _ppo_gae_diff(roll, adv, ret, config))
    return {"actor": max_abs_diff(carry["params"]["actor"], agent.actor),
            "critic": max_abs_diff(carry["params"]["critic"], agent.critic), "loss_rel": loss_rel, "gae": gae_diff}


def _ppo_gae_diff(roll: dict, adv: np.ndarray, ret: np.ndarray, config) -> float:
    """Largest |reference - gymlab| of the advantages and returns of one rollout. CleanRL's dones[t] marks
    an episode starting at step t, gymlab's done[t] one ending after it: dones[t + 1] = done[t]."""
    done = torch.as_tensor(roll["done"]).to(torch.as_tensor(roll["reward"]).dtype)
    dones = torch.cat([torch.zeros_like(done[:1]), done[:-1]])
    ref_adv, ref_ret = ref_ppo.gae(torch.as_tensor(roll["reward"]), torch.as_tensor(roll["value"]), dones,
                                   torch.as_tensor(roll["next_value"]), done[-1], config.gamma, config.gae_lambda)
    return max(float(np.max(np.abs(ref_adv.numpy() - adv))), float(np.max(np.abs(ref_ret.numpy() - ret))))


def measure(case: Case, seed: int = 0) -> dict[str, float]:
    """The differences of one case (dqn_parity's, reinforce_parity's or ppo_parity's)."""
    if case.algo == "dqn":
        return dqn_parity(case.config, case.env_id, seed)
    if case.algo == "ppo":
        return ppo_parity(case.config, case.env_id, seed)
    return reinforce_parity(case.config, case.env_id, case.reward, seed)
