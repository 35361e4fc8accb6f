"""REINFORCE with a learned baseline as gymlab's `study` preset defines it, in plain PyTorch.

Per episode: sample actions from Categorical(logits = policy(s)) on gymnasium.make(env_id), then one
update of each network on the whole episode with its own optimizer (`optim.Adam`, or `optim.SGD`):
delta_t = G_t - v(S_t), value loss sum_t delta_t^2 / 2, policy loss -sum_t gamma^t delta_t ln pi(A_t|S_t)
with delta held constant (gamma^t dropped when `discount_policy_gradient` is False) minus
entropy_coef * sum_t H(pi(.|S_t)), both summed and back-propagated once; the same rule as
`gymlab.agents.reinforce.loop` (Sutton & Barto §13.4, episodic).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import torch
import torch.nn.functional as F
from torch import optim

from gymlab.reference import nets


def check_supported(config) -> None:
    """Every option of gymlab's REINFORCE Config has a counterpart here."""


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = R_{t+1} + gamma G_{t+1}, in float32 as gymlab computes it (float64 for float64 rewards)."""
    dtype = np.result_type(np.asarray(rewards).dtype, np.float32)
    g, out, gamma = dtype.type(0.0), np.zeros(len(rewards), dtype), dtype.type(gamma)
    for t in range(len(rewards) - 1, -1, -1):
        g = dtype.type(rewards[t]) + gamma * g
        out[t] = g
    return out


class Agent:
    """The policy and value networks, their optimizers, and the per-episode update."""

    def __init__(self, config, obs_dim: int, num_actions: int):
        self.config = config
        self.policy = nets.MLP((obs_dim, *config.hidden, num_actions))
        self.value = nets.MLP((obs_dim, *config.hidden, 1))
        opt = optim.Adam if config.optimizer == "adam" else optim.SGD
        self.opt_policy = opt(self.policy.parameters(), lr=config.lr_policy)
        self.opt_value = opt(self.value.parameters(), lr=config.lr_value)

    def act(self, obs: np.ndarray) -> int:
        """An action sampled from the policy (torch's global generator)."""
        with torch.no_grad():
            logits = self.policy(torch.as_tensor(obs, dtype=torch.float32))
        return int(torch.distributions.Categorical(logits=logits).sample())

    def update(self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray) -> tuple[float, float]:
        """One step of both networks on one episode (obs [T, d], actions [T], rewards [T]): (loss, mean v)."""
        c = self.config
        dtype = next(self.value.parameters()).dtype  # float32; float64 in the float64 parity tests
        obs_t = torch.as_tensor(np.asarray(obs)).to(dtype)
        returns = torch.as_tensor(discounted_returns(rewards, c.gamma)).to(dtype)
        v = self.value(obs_t)[:, 0]
        delta = returns - v
        log_pi = F.log_softmax(self.policy(obs_t), dim=1)
        log_prob = log_pi.gather(1, torch.as_tensor(actions, dtype=torch.long)[:, None])[:, 0]
        t = torch.arange(len(rewards), dtype=dtype)
        weight = torch.tensor(c.gamma, dtype=dtype) ** t if c.discount_policy_gradient else torch.ones_like(t)
        policy_loss = -(weight * delta.detach() * log_prob).sum()
        if c.entropy_coef:
            policy_loss = policy_loss - c.entropy_coef * -(log_pi.exp() * log_pi).sum(dim=1).sum()
        value_loss = 0.5 * (delta**2).sum()
        loss = policy_loss + value_loss
        self.opt_policy.zero_grad()
        self.opt_value.zero_grad()
        loss.backward()
        self.opt_policy.step()
        self.opt_value.step()
        return loss.item(), float(v.detach().mean())


def train(config, env_id: str, episodes: int, seed: int) -> tuple[dict, dict]:
    """`episodes` episodes of one run on gymnasium.make(env_id), seeded by `seed`: (records, params)."""
    torch.manual_seed(seed)
    env = gymnasium.make(env_id)
    agent = Agent(config, env.observation_space.shape[0], int(env.action_space.n))
    rows = {k: [] for k in ("length", "return", "cum_steps", "loss", "value_mean", "finite")}
    steps, finite = 0, True
    for i_episode in range(episodes):
        obs, _ = env.reset(seed=seed if i_episode == 0 else None)
        states, actions, rewards, done = [], [], [], False
        while not done:
            action = agent.act(obs)
            states.append(obs)
            actions.append(action)
            obs, reward, terminated, truncated, _ = env.step(action)
            rewards.append(reward)
            done = terminated or truncated
        loss, value_mean = agent.update(np.stack(states), np.asarray(actions), np.asarray(rewards, np.float32))
        steps += len(rewards)
        finite = finite and math.isfinite(loss) and nets.all_finite(agent.policy, agent.value)
        for key, value in (("length", len(rewards)), ("return", float(np.sum(rewards))), ("cum_steps", steps),
                           ("loss", loss), ("value_mean", value_mean), ("finite", finite)):
            rows[key].append(value)
    env.close()
    dtypes = {"length": np.int32, "cum_steps": np.int32, "finite": np.bool_}
    records = {k: np.asarray(v, dtypes.get(k, np.float32)) for k, v in rows.items()}
    return records, {"policy": nets.to_gymlab(agent.policy), "value": nets.to_gymlab(agent.value)}
