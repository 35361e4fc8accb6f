"""DQN exactly as the PyTorch DQN tutorial ("Reinforcement Learning (DQN) Tutorial") runs it, with
gymlab's DQN Config for its hyperparameters (the study's values: eps 0.9 * 0.999^steps floored at 0.05,
gamma 1, lr 1e-4, memory 10000, batch 128, tau 0.005).

The tutorial's pieces, kept as it writes them: `ReplayMemory` is a deque sampled with `random.sample`
(without replacement); `select_action` draws `random.random()` against epsilon and explores with
`env.action_space.sample()`; after every env step the transition is pushed (next_state None when the
episode terminated; a time-limit truncation keeps its next state, so it bootstraps), then one
`optimize_model` (nothing until the memory holds a batch), then the soft target update through
`state_dict`. The loss is `SmoothL1Loss`, gradients go through `clip_grad_value_`, the optimizer is
`optim.AdamW(lr, amsgrad=True)`. Config options the tutorial has no counterpart for are refused.
"""

from __future__ import annotations

import math
import random
from collections import deque, namedtuple
from itertools import count

import gymnasium
import numpy as np
import torch
from torch import nn, optim

from gymlab.reference import nets

Transition = namedtuple("Transition", ("state", "action", "next_state", "reward"))


class ReplayMemory:
    """The tutorial's memory; `rng` is the run's own `random.Random` (the tutorial's global `random`)."""

    def __init__(self, capacity: int, rng: random.Random):
        self.memory = deque([], maxlen=capacity)
        self.rng = rng

    def push(self, *args):
        self.memory.append(Transition(*args))

    def sample(self, batch_size: int):
        return self.rng.sample(self.memory, batch_size)

    def __len__(self):
        return len(self.memory)


def check_supported(config) -> None:
    """ValueError for the options of gymlab's DQN Config that the tutorial has no counterpart for."""
    unsupported = {
        "double_q": (config.double_q, "the tutorial's target is plain max_a Q'(s', a)"),
        "lr_decay_updates": (config.lr_decay_updates > 0, "the tutorial's learning rate is constant"),
        "loss": (config.loss != "huber", "the tutorial's loss is SmoothL1Loss (loss=huber)"),
        "sample_replacement": (config.sample_replacement, "the tutorial's random.sample draws without replacement"),
    }
    for name, (bad, why) in unsupported.items():
        if bad:
            raise ValueError(f"the PyTorch reference does not support {name}={getattr(config, name)!r}: {why}")


def make_optimizer(config, params) -> optim.Optimizer:
    """torch's optimizer named by the config (the tutorial's: AdamW with amsgrad); weight_decay is
    decoupled for adamw and L2 for adam and sgd, as in torch and in gymlab's make_optimizer."""
    wd = config.weight_decay
    if config.optimizer == "adamw":
        return optim.AdamW(params, lr=config.lr, amsgrad=config.amsgrad, weight_decay=wd)
    if config.optimizer == "adam":
        return optim.Adam(params, lr=config.lr, amsgrad=config.amsgrad, weight_decay=wd)
    return optim.SGD(params, lr=config.lr, weight_decay=wd)


def epsilon(config, steps_done: int) -> float:
    """The exploration rate after `steps_done` actions, as gymlab's Config defines the schedule."""
    if config.eps_schedule == "exponential":
        return max(config.eps_end, config.eps_start * config.eps_decay**steps_done)
    frac = min(steps_done / config.eps_linear_steps, 1.0)
    return config.eps_start + frac * (config.eps_end - config.eps_start)


class Agent:
    """The tutorial's policy_net, target_net, optimizer and optimize_model."""

    def __init__(self, config, obs_dim: int, num_actions: int):
        check_supported(config)
        self.config = config
        sizes = (obs_dim, *config.hidden, num_actions)
        self.policy_net = nets.MLP(sizes)
        self.target_net = nets.MLP(sizes)
        self.target_net.load_state_dict(self.policy_net.state_dict())
        self.optimizer = make_optimizer(config, self.policy_net.parameters())

    def optimize_batch(self, transitions) -> float:
        """The tutorial's optimize_model after `memory.sample`: one step on `transitions`; the loss."""
        c = self.config
        batch = Transition(*zip(*transitions))
        non_final_mask = torch.tensor(tuple(map(lambda s: s is not None, batch.next_state)), dtype=torch.bool)
        state_batch = torch.cat(batch.state)
        action_batch = torch.cat(batch.action)
        reward_batch = torch.cat(batch.reward)
        state_action_values = self.policy_net(state_batch).gather(1, action_batch)
        next_state_values = torch.zeros(len(transitions), dtype=state_action_values.dtype)  # float64 nets too
        with torch.no_grad():
            if non_final_mask.any():  # the tutorial's torch.cat fails on a batch of final states only
                non_final_next_states = torch.cat([s for s in batch.next_state if s is not None])
                next_state_values[non_final_mask] = self.target_net(non_final_next_states).max(1).values
        expected_state_action_values = (next_state_values * c.gamma) + reward_batch
        loss = nn.SmoothL1Loss()(state_action_values, expected_state_action_values.unsqueeze(1))
        self.optimizer.zero_grad()
        loss.backward()
        if c.grad_clip == "value":
            torch.nn.utils.clip_grad_value_(self.policy_net.parameters(), c.grad_clip_max)
        elif c.grad_clip == "norm":
            torch.nn.utils.clip_grad_norm_(self.policy_net.parameters(), c.grad_clip_max)
        self.optimizer.step()
        return loss.item()

    def soft_update(self) -> None:
        """The tutorial's θ′ ← τ θ + (1 − τ) θ′ through state_dict."""
        tau = self.config.tau
        target_net_state_dict = self.target_net.state_dict()
        policy_net_state_dict = self.policy_net.state_dict()
        for key in policy_net_state_dict:
            target_net_state_dict[key] = policy_net_state_dict[key] * tau + target_net_state_dict[key] * (1 - tau)
        self.target_net.load_state_dict(target_net_state_dict)


def train(config, env_id: str, episodes: int, seed: int) -> tuple[dict, dict]:
    """The tutorial's training loop on gymnasium.make(env_id), seeded by `seed`: (records, params)."""
    check_supported(config)
    c = config
    rng = random.Random(seed)
    torch.manual_seed(seed)
    env = gymnasium.make(env_id)
    env.action_space.seed(seed)
    agent = Agent(c, env.observation_space.shape[0], int(env.action_space.n))
    memory = ReplayMemory(c.memory_size, rng)
    learn_from = max(c.batch_size, c.learning_starts)
    rows = {k: [] for k in ("length", "return", "cum_steps", "loss", "value_mean", "finite", "epsilon")}
    steps_done, finite = 0, True
    for i_episode in range(episodes):
        state, _ = env.reset(seed=seed if i_episode == 0 else None)
        state = torch.tensor(state, dtype=torch.float32).unsqueeze(0)
        ep_return, losses, q_sum = 0.0, [], 0.0
        for t in count():
            sample = rng.random()
            eps_threshold = epsilon(c, steps_done)
            steps_done += 1
            with torch.no_grad():  # Q(s) also when exploring, for the value_mean record (no RNG used)
                q = agent.policy_net(state)
            if sample > eps_threshold:
                action = q.max(1).indices.view(1, 1)
            else:
                action = torch.tensor([[env.action_space.sample()]], dtype=torch.long)
            q_sum += float(q[0, action.item()])
            observation, reward, terminated, truncated, _ = env.step(action.item())
            ep_return += float(reward)
            reward = torch.tensor([reward])
            done = terminated or truncated
            stop = terminated or (truncated and not c.bootstrap_on_truncation)
            next_state = None if stop else torch.tensor(observation, dtype=torch.float32).unsqueeze(0)
            memory.push(state, action, next_state, reward)
            state = next_state
            if len(memory) >= learn_from:
                losses.append(agent.optimize_batch(memory.sample(c.batch_size)))
            if steps_done % c.target_update_every == 0:
                agent.soft_update()
            if done:
                break
        finite = finite and all(math.isfinite(x) for x in losses) and nets.all_finite(agent.policy_net)
        for key, value in (("length", t + 1), ("return", ep_return), ("cum_steps", steps_done),
                           ("loss", float(np.mean(losses)) if losses else math.nan),
                           ("value_mean", q_sum / (t + 1)), ("finite", finite), ("epsilon", epsilon(c, steps_done))):
            rows[key].append(value)
    env.close()
    dtypes = {"length": np.int32, "cum_steps": np.int32, "finite": np.bool_}
    records = {k: np.asarray(v, dtypes.get(k, np.float32)) for k, v in rows.items()}
    return records, {"q": nets.to_gymlab(agent.policy_net)}
