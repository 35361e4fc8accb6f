"""PPO for discrete actions as CleanRL's ppo.py runs it, in plain PyTorch, with gymlab's PPO Config for its
hyperparameters (CleanRL's names and defaults).

CleanRL's pieces, kept as it writes them: `Agent` with separate critic and actor MLPs (tanh, `layer_init`:
orthogonal weights of gain sqrt(2), 1.0 for the critic's output and 0.01 for the actor's, zero biases);
`optim.Adam(eps=adam_eps)` whose lr is set to frac * lr before each iteration (frac = 1 - (iteration - 1)
/ num_iterations); a rollout of num_steps steps of a `SyncVectorEnv`, its GAE loop over `dones` (1 where
obs[t] begins an episode), then update_epochs epochs over minibatches of `np.random.shuffle`d indices:
clipped surrogate, (clipped) value loss, entropy bonus, `clip_grad_norm_`, `optimizer.step()`.

Two options are gymlab's loop's, not CleanRL's: `anneal_clip` (clip_coef * frac) and
`bootstrap_on_truncation` (reward + gamma V(final obs) at a truncation that is not a termination, V under
the rollout's parameters). The envs auto-reset in the same step (`AutoresetMode.SAME_STEP`, CleanRL's
Gymnasium 0.29 behaviour, gymlab's too): the next obs is the reset one, infos["final_obs"] the last one.
Episodes are recorded in (step, env) order, each with the statistics of the update that learned from its
rollout, as gymlab's loop records them.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import torch
from torch import nn, optim
from torch.distributions.categorical import Categorical

from gymlab.reference import nets

STATS = ("loss", "entropy", "approx_kl", "clip_frac")


def check_supported(config) -> None:
    """Every option of gymlab's PPO Config has a counterpart here."""


def layer_init(layer: nn.Linear, std: float = math.sqrt(2), bias_const: float = 0.0) -> nn.Linear:
    """CleanRL's layer_init: orthogonal weights of gain `std`, constant biases."""
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class TanhMLP(nn.Module):
    """CleanRL's nn.Sequential of layer_init'ed Linear and Tanh, kept as `layers` so nets.to_gymlab and
    nets.load_gymlab read and write it in gymlab's layout."""

    def __init__(self, sizes: tuple[int, ...], out_std: float):
        super().__init__()
        last = len(sizes) - 2
        self.layers = nn.ModuleList(layer_init(nn.Linear(a, b), out_std if i == last else math.sqrt(2))
                                    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers[:-1]:
            x = torch.tanh(layer(x))
        return self.layers[-1](x)


class Agent(nn.Module):
    """CleanRL's Agent (the critic built first, as CleanRL does, so the init draws in its order)."""

    def __init__(self, config, obs_dim: int, num_actions: int):
        super().__init__()
        self.critic = TanhMLP((obs_dim, *config.hidden, 1), out_std=1.0)
        self.actor = TanhMLP((obs_dim, *config.hidden, num_actions), out_std=0.01)

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(self, x: torch.Tensor, action: torch.Tensor | None = None):
        logits = self.actor(x)
        probs = Categorical(logits=logits)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action), probs.entropy(), self.critic(x)


def make_optimizer(agent: Agent, config) -> optim.Optimizer:
    """CleanRL's optim.Adam(agent.parameters(), lr, eps=adam_eps)."""
    return optim.Adam(agent.parameters(), lr=config.lr, eps=config.adam_eps)


def anneal_fraction(config, iteration: int) -> float:
    """CleanRL's frac = 1 - (iteration - 1) / num_iterations of `iteration` (from 1), floored at 0: gymlab
    trains past anneal_timesteps when the episodes need it, with the lr (and clip) at 0."""
    if not (config.anneal_lr or config.anneal_clip):
        return 1.0
    num_iterations = max(config.anneal_timesteps // config.batch_size, 1)
    return max(1.0 - (iteration - 1.0) / num_iterations, 0.0)


def gae(rewards, values, dones, next_value, next_done, gamma: float, lam: float):
    """CleanRL's GAE loop on [T, N] tensors: (advantages, returns). `dones[t]` is 1 where obs[t] begins an
    episode (the step before ended one), `next_done` the same for the obs after the rollout."""
    advantages = torch.zeros_like(rewards)
    lastgaelam = 0
    num_steps = rewards.shape[0]
    for t in reversed(range(num_steps)):
        if t == num_steps - 1:
            nextnonterminal = 1.0 - next_done
            nextvalues = next_value
        else:
            nextnonterminal = 1.0 - dones[t + 1]
            nextvalues = values[t + 1]
        delta = rewards[t] + gamma * nextvalues * nextnonterminal - values[t]
        advantages[t] = lastgaelam = delta + gamma * lam * nextnonterminal * lastgaelam
    return advantages, advantages + values


def update(agent: Agent, optimizer: optim.Optimizer, batch: dict, perms, config, iteration: int) -> dict[str, float]:
    """CleanRL's update of iteration `iteration` (from 1) on `batch` ({obs, action, logprob, value,
    advantages, returns}, [T, N, ...] tensors or arrays) with epoch e's minibatch order `perms[e]`
    (CleanRL's shuffled b_inds); sets the annealed lr first, as CleanRL does before its rollout. The mean
    of the minibatches' loss, entropy, approx_kl, clip_frac and the rollout's mean value."""
    c = config
    dtype = next(agent.parameters()).dtype  # float32; float64 in the float64 parity tests
    frac = anneal_fraction(c, iteration)
    if c.anneal_lr:
        optimizer.param_groups[0]["lr"] = frac * c.lr
    clip_coef = c.clip_coef * frac if c.anneal_clip else c.clip_coef

    def flat(name, to=dtype):
        x = batch[name]
        x = x if isinstance(x, torch.Tensor) else torch.as_tensor(np.array(x))  # a copy: JAX's are read-only
        return x.reshape(c.batch_size, *x.shape[2:]).to(to)

    b_obs, b_actions, b_logprobs = flat("obs"), flat("action", torch.long), flat("logprob")
    b_values, b_advantages, b_returns = flat("value"), flat("advantages"), flat("returns")
    stats = {k: [] for k in STATS}
    for epoch in range(c.update_epochs):
        b_inds = np.asarray(perms[epoch])
        for start in range(0, c.batch_size, c.minibatch_size):
            mb_inds = torch.as_tensor(b_inds[start:start + c.minibatch_size], dtype=torch.long)
            _, newlogprob, entropy, newvalue = agent.get_action_and_value(b_obs[mb_inds], b_actions[mb_inds])
            logratio = newlogprob - b_logprobs[mb_inds]
            ratio = logratio.exp()
            with torch.no_grad():
                approx_kl = ((ratio - 1) - logratio).mean()
                clip_frac = ((ratio - 1.0).abs() > clip_coef).to(dtype).mean()
            mb_advantages = b_advantages[mb_inds]
            if c.norm_adv:
                mb_advantages = (mb_advantages - mb_advantages.mean()) / (mb_advantages.std() + 1e-8)
            pg_loss1 = -mb_advantages * ratio
            pg_loss2 = -mb_advantages * torch.clamp(ratio, 1 - clip_coef, 1 + clip_coef)
            pg_loss = torch.max(pg_loss1, pg_loss2).mean()
            newvalue = newvalue.view(-1)
            if c.clip_vloss:
                v_loss_unclipped = (newvalue - b_returns[mb_inds]) ** 2
                v_clipped = b_values[mb_inds] + torch.clamp(newvalue - b_values[mb_inds], -clip_coef, clip_coef)
                v_loss_clipped = (v_clipped - b_returns[mb_inds]) ** 2
                v_loss = 0.5 * torch.max(v_loss_unclipped, v_loss_clipped).mean()
            else:
                v_loss = 0.5 * ((newvalue - b_returns[mb_inds]) ** 2).mean()
            entropy_loss = entropy.mean()
            loss = pg_loss - c.ent_coef * entropy_loss + v_loss * c.vf_coef
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(agent.parameters(), c.max_grad_norm)
            optimizer.step()
            for key, value in zip(STATS, (loss, entropy_loss, approx_kl, clip_frac)):
                stats[key].append(value.item())
    return {k: float(np.mean(v)) for k, v in stats.items()} | {"value_mean": float(b_values.mean())}


def make_envs(env_id: str, num_envs: int) -> gymnasium.vector.SyncVectorEnv:
    """num_envs of gymnasium.make(env_id), auto-resetting in the step that ends an episode."""
    return gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make(env_id) for _ in range(num_envs)],
                                          autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)


def train(config, env_id: str, episodes: int, seed: int) -> tuple[dict, dict]:
    """CleanRL's training loop on num_envs of gymnasium.make(env_id), seeded by `seed`, for as many
    iterations as `episodes` episodes need: (records of the first `episodes` to end, params)."""
    check_supported(config)
    c = config
    torch.manual_seed(seed)
    rng = np.random.RandomState(seed)  # CleanRL's np.random.seed(seed) + np.random.shuffle, run-local
    envs = make_envs(env_id, c.num_envs)
    obs_dim, num_actions = envs.single_observation_space.shape[0], int(envs.single_action_space.n)
    agent = Agent(c, obs_dim, num_actions)
    optimizer = make_optimizer(agent, c)
    T, N = c.num_steps, c.num_envs
    next_obs, _ = envs.reset(seed=seed)
    next_obs, next_done = torch.Tensor(next_obs), torch.zeros(N)
    ep_length, ep_return = np.zeros(N, np.int64), np.zeros(N, np.float32)
    rows = {k: [] for k in ("length", "return", "cum_steps", "loss", "value_mean", "finite", *STATS[1:])}
    global_step, iteration, finite = 0, 0, True
    b_inds = np.arange(c.batch_size)
    while len(rows["length"]) < episodes:
        iteration += 1
        obs, actions = torch.zeros((T, N, obs_dim)), torch.zeros((T, N), dtype=torch.long)
        logprobs, rewards, dones, values = (torch.zeros((T, N)) for _ in range(4))
        ended = []  # (length, return, cum_steps) of the episodes this rollout ends, in (step, env) order
        for step in range(T):
            global_step += N
            obs[step] = next_obs
            dones[step] = next_done
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
                values[step] = value.flatten()
            actions[step] = action
            logprobs[step] = logprob
            obs_np, reward, terminations, truncations, infos = envs.step(action.numpy())
            done = np.logical_or(terminations, truncations)
            rewards[step] = torch.tensor(reward, dtype=torch.float32).view(-1)
            cut = truncations & ~terminations
            if c.bootstrap_on_truncation and cut.any():  # SB3: the time limit is not the end of the task
                final = torch.as_tensor(np.stack([infos["final_obs"][i] for i in np.flatnonzero(cut)]),
                                        dtype=torch.float32)
                with torch.no_grad():
                    rewards[step, torch.as_tensor(cut)] += c.gamma * agent.get_value(final)[:, 0]
            ep_length += 1
            ep_return += np.asarray(reward, np.float32)
            for n in np.flatnonzero(done):
                ended.append((int(ep_length[n]), float(ep_return[n]), global_step))
            ep_length[done], ep_return[done] = 0, 0.0
            next_obs, next_done = torch.Tensor(obs_np), torch.Tensor(done)
        with torch.no_grad():
            next_value = agent.get_value(next_obs).reshape(1, -1)
            advantages, returns = gae(rewards, values, dones, next_value, next_done, c.gamma, c.gae_lambda)
        perms = []
        for _ in range(c.update_epochs):  # CleanRL reshuffles the same b_inds every epoch
            rng.shuffle(b_inds)
            perms.append(b_inds.copy())
        batch = {"obs": obs, "action": actions, "logprob": logprobs, "value": values, "advantages": advantages,
                 "returns": returns}
        stats = update(agent, optimizer, batch, perms, c, iteration)
        finite = finite and math.isfinite(stats["loss"]) and nets.all_finite(agent)
        for length, ret, cum_steps in ended:
            for key, value in (("length", length), ("return", ret), ("cum_steps", cum_steps),
                               ("finite", finite), *((k, stats[k]) for k in ("value_mean", *STATS))):
                rows[key].append(value)
    envs.close()
    dtypes = {"length": np.int32, "cum_steps": np.int32, "finite": np.bool_}
    records = {k: np.asarray(v[:episodes], dtypes.get(k, np.float32)) for k, v in rows.items()}
    return records, {"actor": nets.to_gymlab(agent.actor), "critic": nets.to_gymlab(agent.critic)}
