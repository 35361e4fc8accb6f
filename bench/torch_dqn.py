"""A minimal sequential PyTorch port of the study's DQN (the PyTorch tutorial's loop), for timing.

One run, one step at a time: epsilon-greedy action from the online net, a Gymnasium CartPole step,
the transition into a deque, a uniform mini-batch of 128, SmoothL1 TD loss, clip_grad_value_ 100,
AdamW(amsgrad, lr 1e-4, weight decay 0.01), soft target update tau 0.005 -- the `study` preset.
"""

from __future__ import annotations

import math
import random
import time
from collections import deque


def seconds_per_step(steps: int = 1500, warmup: int = 200, hidden: int = 64, threads: int = 1) -> float:
    """Mean wall seconds per env step (+ update once 128 transitions are held) over `steps` steps."""
    import gymnasium
    import torch
    from torch import nn

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    random.seed(0)
    env = gymnasium.make("CartPole-v0")
    obs_dim, n_act = env.observation_space.shape[0], env.action_space.n
    def make():
        return nn.Sequential(nn.Linear(obs_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(),
                             nn.Linear(hidden, n_act))

    online, target = make(), make()
    target.load_state_dict(online.state_dict())
    opt = torch.optim.AdamW(online.parameters(), lr=1e-4, amsgrad=True, weight_decay=0.01)
    memory = deque(maxlen=10_000)
    obs, _ = env.reset(seed=0)
    t0 = None
    for step in range(warmup + steps):
        if step == warmup:
            t0 = time.perf_counter()
        s = torch.tensor(obs, dtype=torch.float32)
        if random.random() < max(0.05, 0.9 * math.exp(step * math.log(0.999))):
            action = random.randrange(n_act)
        else:
            with torch.no_grad():
                action = int(online(s).argmax())
        obs, reward, term, trunc, _ = env.step(action)
        memory.append((s, action, reward, torch.tensor(obs, dtype=torch.float32), term))
        if term or trunc:
            obs, _ = env.reset()
        if len(memory) >= 128:
            batch = random.choices(memory, k=128)
            bs = torch.stack([b[0] for b in batch])
            ba = torch.tensor([b[1] for b in batch])
            br = torch.tensor([b[2] for b in batch], dtype=torch.float32)
            bn = torch.stack([b[3] for b in batch])
            bt = torch.tensor([b[4] for b in batch], dtype=torch.bool)
            q = online(bs).gather(1, ba[:, None])[:, 0]
            with torch.no_grad():
                y = br + torch.where(bt, 0.0, target(bn).max(1).values)
            loss = nn.functional.smooth_l1_loss(q, y)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_value_(online.parameters(), 100)
            opt.step()
            with torch.no_grad():
                for pt, po in zip(target.parameters(), online.parameters()):
                    pt.mul_(0.995).add_(po, alpha=0.005)
    return (time.perf_counter() - t0) / steps
